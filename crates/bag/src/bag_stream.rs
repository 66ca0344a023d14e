//! Reading an MCAP file message by message through a buffered reader, in memory bounded
//! by one chunk (whatever the file's size): `replay`, `resim`, `recover` and `info`'s
//! fallback scan. Nothing here holds the whole file or all its messages.
//!
//! A chunk's messages are handed on only once the whole chunk has been read and its CRC
//! checked, so a damaged or cut chunk gives none (the same rule for strict and lenient
//! reads). Lenient reads stop quietly at the first damage; strict ones return it as an
//! error that names the file and how many messages were readable.

use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::ops::ControlFlow;
use std::path::Path;

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::records::{fields_fit, layout, BagError, BagMessage, Channels};

/// No record (or decompressed chunk) may be longer: it bounds what one read can
/// allocate, whatever a length field claims. The node writes 4 MiB chunks.
pub const RECORD_LIMIT: usize = 64 << 20;

/// A channel as the file declares it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChannelInfo {
    /// Topic name.
    pub topic: String,
    /// `pkg/msg/Type` ("" without a schema).
    pub schema_name: String,
    /// `ros2msg` text.
    pub schema: String,
    pub(crate) encoding: String,
    /// The channel's metadata (`offered_qos_profiles`, `topic_type_hash`).
    pub metadata: BTreeMap<String, String>,
}

/// What a scan hands to its caller, in file order.
pub enum Event<'a> {
    /// A message (of a chunk whose CRC has been checked).
    Message {
        /// The message.
        msg: BagMessage,
        /// Its channel.
        channel: &'a ChannelInfo,
    },
    /// A metadata record.
    Metadata {
        /// The record's name (e.g. [`crate::bag::PARAMS_METADATA`]).
        name: &'a str,
        /// Its key/value pairs.
        values: &'a BTreeMap<String, String>,
    },
}

/// How a scan reads the file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanOptions {
    /// Require the end magic and intact chunks; otherwise stop quietly at the damage.
    pub strict: bool,
    /// Decompress chunks and hand on their messages (off: records and chunk headers only).
    pub messages: bool,
}

/// What a scan found besides the messages.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ScanEnd {
    /// Messages handed on (or, with `messages` off, none).
    pub messages: usize,
    pub(crate) profile: String,
    /// Chunks met.
    pub chunks: usize,
    /// Chunk compressions met ("none" for uncompressed chunks).
    pub compression: Vec<String>,
    pub(crate) channels: Channels,
    /// What stopped a lenient scan early.
    pub damage: Option<String>,
    /// Bytes taken from the file.
    pub bytes_read: u64,
    /// The caller broke off the scan.
    pub stopped: bool,
}

/// Scans the file at `path` (see [`scan_reader`]).
pub fn scan_file(
    path: &Path,
    opts: ScanOptions,
    on: impl FnMut(Event) -> ControlFlow<()>,
) -> Result<ScanEnd, BagError> {
    let f = std::fs::File::open(path).map_err(|e| BagError::Io { path: path.into(), source: e })?;
    scan_reader(std::io::BufReader::with_capacity(1 << 20, f), path, opts, on)
}

/// Scans MCAP bytes from `src` (`path` only names them in errors), handing each message
/// and metadata record to `on`, which may break off.
///
/// The mcap crate (0.26) can panic on malformed lengths (found by
/// `fuzz/fuzz_targets/bag_read.rs`); such a panic is caught here and reported as a
/// corrupt file, so bad input never crashes the tools.
pub fn scan_reader<R: Read>(
    src: R,
    path: &Path,
    opts: ScanOptions,
    mut on: impl FnMut(Event) -> ControlFlow<()>,
) -> Result<ScanEnd, BagError> {
    let prev = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| Scanner::new(path, opts).run(src, &mut on)));
    std::panic::set_hook(prev);
    r.unwrap_or_else(|_| {
        Err(BagError::Corrupt {
            path: path.into(),
            messages: 0,
            detail: "malformed record lengths (the MCAP reader gave up)".into(),
        })
    })
}

struct Scanner<'p> {
    path: &'p Path,
    opts: ScanOptions,
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, ChannelInfo>,
    end: ScanEnd,
}

/// Why a scan ends before the end of the file.
enum Stop {
    Damage(String),
    Io(std::io::Error),
    Caller,
}

impl<'p> Scanner<'p> {
    fn new(path: &'p Path, opts: ScanOptions) -> Self {
        Scanner { path, opts, schemas: HashMap::new(), channels: HashMap::new(), end: ScanEnd::default() }
    }

    fn run<R: Read>(mut self, mut src: R, on: &mut impl FnMut(Event) -> ControlFlow<()>) -> Result<ScanEnd, BagError> {
        let r = self.records(&mut src, on);
        self.end.channels = Channels {
            by_topic: self
                .channels
                .values()
                .map(|c| {
                    (c.topic.clone(), (c.schema_name.clone(), c.schema.clone(), c.encoding.clone(), c.metadata.clone()))
                })
                .collect(),
        };
        match r {
            Ok(()) => Ok(self.end),
            Err(Stop::Caller) => {
                self.end.stopped = true;
                Ok(self.end)
            }
            Err(Stop::Io(e)) => Err(BagError::Io { path: self.path.into(), source: e }),
            Err(Stop::Damage(d)) if d == "bad magic" => Err(BagError::NotMcap { path: self.path.into() }),
            Err(Stop::Damage(d)) if self.opts.strict => {
                Err(BagError::Corrupt { path: self.path.into(), messages: self.end.messages, detail: d })
            }
            Err(Stop::Damage(d)) => {
                self.end.damage = Some(d);
                Ok(self.end)
            }
        }
    }

    fn records<R: Read>(&mut self, src: &mut R, on: &mut impl FnMut(Event) -> ControlFlow<()>) -> Result<(), Stop> {
        let options = LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_skip_end_magic(!self.opts.strict)
            .with_record_length_limit(RECORD_LIMIT);
        let mut reader = LinearReader::new_with_options(options);
        let mut first = true;
        let mut seen_record = false;
        while let Some(ev) = reader.next_event() {
            let ev = ev.map_err(|e| match e {
                // At the start it means "not MCAP"; after records, a damaged end.
                mcap::McapError::BadMagic if !seen_record => Stop::Damage("bad magic".into()),
                mcap::McapError::BadMagic => Stop::Damage("no MCAP magic after the footer".into()),
                mcap::McapError::UnexpectedEof => Stop::Damage(format!(
                    "the file ends inside a record after {} bytes (cut short: not closed by the recorder)",
                    self.end.bytes_read
                )),
                // The mcap writer puts u64::MAX in a chunk's length until the chunk is done.
                mcap::McapError::RecordTooLarge { len: u64::MAX, .. } => Stop::Damage(format!(
                    "a chunk still being written when the file was cut, at byte {} (not closed by the recorder)",
                    self.end.bytes_read
                )),
                e => Stop::Damage(format!("{e} (near byte {})", self.end.bytes_read)),
            })?;
            match ev {
                LinearReadEvent::ReadRequest(n) => {
                    let buf = reader.insert(n);
                    let k = read_some(src, buf).map_err(Stop::Io)?;
                    if first && k < 8 && self.end.bytes_read == 0 {
                        // Too short for the magic: not an MCAP file at all.
                        return Err(Stop::Damage("bad magic".into()));
                    }
                    first = false;
                    self.end.bytes_read += k as u64;
                    reader.notify_read(k);
                }
                LinearReadEvent::Record { opcode, data } => {
                    seen_record = true;
                    if !fields_fit(data, layout(opcode)) {
                        return Err(Stop::Damage(format!(
                            "a record's length fields run past its end (near byte {})",
                            self.end.bytes_read
                        )));
                    }
                    let rec = mcap::parse_record(opcode, data)
                        .map_err(|e| Stop::Damage(format!("{e} (near byte {})", self.end.bytes_read)))?;
                    self.record(rec, on)?;
                }
            }
        }
        Ok(())
    }

    fn record(&mut self, rec: Record, on: &mut impl FnMut(Event) -> ControlFlow<()>) -> Result<(), Stop> {
        match rec {
            Record::Header(h) => self.end.profile = h.profile,
            Record::Chunk { header, data } => {
                self.end.chunks += 1;
                let c = if header.compression.is_empty() { "none".to_string() } else { header.compression.clone() };
                if !self.end.compression.contains(&c) {
                    self.end.compression.push(c);
                }
                if self.opts.messages {
                    self.chunk(header, &data, on)?;
                }
            }
            Record::Message { header, data } => {
                if self.opts.messages {
                    self.message(header, data.into_owned(), on)?;
                }
            }
            Record::Metadata(m) => {
                if on(Event::Metadata { name: &m.name, values: &m.metadata }).is_break() {
                    return Err(Stop::Caller);
                }
            }
            other => self.declaration(other),
        }
        Ok(())
    }

    /// Schemas and channels, wherever they appear.
    fn declaration(&mut self, rec: Record) {
        match rec {
            Record::Schema { header, data } => {
                self.schemas.insert(header.id, (header.name, String::from_utf8_lossy(&data).into_owned()));
            }
            Record::Channel(c) => {
                let (schema_name, schema) = self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
                self.channels.entry(c.id).or_insert(ChannelInfo {
                    topic: c.topic,
                    schema_name,
                    schema,
                    encoding: c.message_encoding,
                    metadata: c.metadata,
                });
            }
            _ => {}
        }
    }

    fn chunk(
        &mut self,
        header: mcap::records::ChunkHeader,
        data: &[u8],
        on: &mut impl FnMut(Event) -> ControlFlow<()>,
    ) -> Result<(), Stop> {
        if header.uncompressed_size > RECORD_LIMIT as u64 {
            return Err(Stop::Damage(format!(
                "a chunk of {} bytes uncompressed (more than the {} this reader allows)",
                header.uncompressed_size, RECORD_LIMIT
            )));
        }
        let near = self.end.bytes_read;
        let damage = |e: mcap::McapError| Stop::Damage(format!("{e} (in the chunk ending near byte {near})"));
        // The chunk's messages wait until its CRC has been checked at its end.
        let mut held = vec![];
        for rec in mcap::read::ChunkReader::new(header, data).map_err(damage)? {
            match rec.map_err(damage)? {
                Record::Message { header, data } => held.push((header, data.into_owned())),
                other => self.declaration(other),
            }
        }
        for (h, d) in held {
            self.message(h, d, on)?;
        }
        Ok(())
    }

    fn message(
        &mut self,
        header: mcap::records::MessageHeader,
        data: Vec<u8>,
        on: &mut impl FnMut(Event) -> ControlFlow<()>,
    ) -> Result<(), Stop> {
        let Some(channel) = self.channels.get(&header.channel_id) else {
            return Err(Stop::Damage(format!("a message on channel {} that was never declared", header.channel_id)));
        };
        let msg = BagMessage {
            topic: channel.topic.clone(),
            schema_name: channel.schema_name.clone(),
            log_time: header.log_time,
            publish_time: header.publish_time,
            data,
        };
        self.end.messages += 1;
        if on(Event::Message { msg, channel }).is_break() {
            return Err(Stop::Caller);
        }
        Ok(())
    }
}

/// One `read` that retries when interrupted by a signal (replay runs with handlers).
fn read_some<R: Read>(src: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match src.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            r => return r,
        }
    }
}
