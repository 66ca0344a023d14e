//! Reading and writing ROS 2 MCAP files (the node's recordings, `resim` outputs).
//!
//! Reading is strict by default: the file must start and end with the MCAP magic and
//! every chunk's CRC must match, so a truncated or corrupted file gives a clear error
//! naming the file and how far it was readable, never a panic. `recover` reads leniently
//! up to the first damage (the finished chunks of a recording cut by SIGKILL).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use super::node_params::Compression;
use super::recorder::{TopicSpec, OFFERED_QOS};

/// A recorded message.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    pub topic: String,
    /// `pkg/msg/Type` of the channel's schema ("" if none).
    pub schema_name: String,
    pub log_time: u64,
    pub publish_time: u64,
    /// CDR payload with its encapsulation header.
    pub data: Vec<u8>,
}

/// A bag that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("{path}: cannot read: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: not an MCAP file (no MCAP magic at the start)")]
    NotMcap { path: PathBuf },
    #[error("{path}: truncated or corrupt after {messages} readable messages: {detail}")]
    Corrupt { path: PathBuf, messages: usize, detail: String },
    #[error("{path}: {detail}")]
    Write { path: PathBuf, detail: String },
    #[error("{path}: cannot create: {source}")]
    Create { path: PathBuf, source: std::io::Error },
}

/// Channels and schemas of a bag, by topic.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Channels {
    /// topic → (schema name, schema text, message encoding, metadata)
    pub by_topic: BTreeMap<String, (String, String, String, BTreeMap<String, String>)>,
}

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// Read all messages. `strict`: require the end magic and valid chunk CRCs; otherwise
/// stop quietly at the first damage and return what was readable.
pub fn read(path: &Path, strict: bool) -> ReadResult {
    let buf = std::fs::read(path).map_err(|e| BagError::Io { path: path.into(), source: e })?;
    read_bytes(&buf, path, strict)
}

/// What [`read`] returns: messages, channels, and the damage that stopped a lenient read.
pub type ReadResult = Result<(Vec<BagMessage>, Channels, Option<String>), BagError>;

/// [`read`] on bytes already in memory (`path` only names them in errors). The reading
/// path the fuzz target exercises.
///
/// The mcap crate (0.26) can panic on malformed lengths (an arithmetic overflow in its
/// linear reader, found by `fuzz/fuzz_targets/bag_read.rs`); such a panic is caught here
/// and reported as a corrupt file, so bad input never crashes the tools.
pub fn read_bytes(buf: &[u8], path: &Path, strict: bool) -> ReadResult {
    let prev = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read_unchecked(buf, path, strict)));
    std::panic::set_hook(prev);
    r.unwrap_or_else(|_| {
        Err(BagError::Corrupt {
            path: path.into(),
            messages: 0,
            detail: "malformed record lengths (the MCAP reader gave up)".into(),
        })
    })
}

/// A field of a record body, for the length checks of [`framing_damage`].
#[derive(Clone, Copy)]
enum Field {
    Fixed(usize),
    /// u32 length + bytes (strings and u32-prefixed byte arrays).
    Prefixed,
    /// u32 byte length + (string, string) entries.
    StrMap,
    /// u32 byte length + fixed-size entries.
    Opaque,
}

/// Leading fields of the top-level records that carry lengths (MCAP spec).
fn layout(op: u8) -> &'static [Field] {
    use Field::*;
    match op {
        0x01 => &[Prefixed, Prefixed],                     // Header
        0x03 => &[Fixed(2), Prefixed, Prefixed, Prefixed], // Schema
        0x04 => &[Fixed(4), Prefixed, Prefixed, StrMap],   // Channel
        0x06 => &[Fixed(28), Prefixed],                    // Chunk
        0x07 => &[Fixed(2), Opaque],                       // MessageIndex
        0x08 => &[Fixed(32), Opaque, Fixed(8), Prefixed],  // ChunkIndex
        0x0B => &[Fixed(42), Opaque],                      // Statistics
        0x09 => &[Fixed(16), Prefixed, Prefixed],          // Attachment
        0x0A => &[Fixed(40), Prefixed, Prefixed],          // AttachmentIndex
        0x0C => &[Prefixed, StrMap],                       // Metadata
        0x0D => &[Fixed(16), Prefixed],                    // MetadataIndex
        _ => &[],
    }
}

fn u32_at(b: &[u8], i: usize) -> Option<usize> {
    b.get(i..i + 4).map(|x| u32::from_le_bytes([x[0], x[1], x[2], x[3]]) as usize)
}

/// True when every length in `fields` fits inside `body`.
fn fields_fit(body: &[u8], fields: &[Field]) -> bool {
    let mut at = 0usize;
    for f in fields {
        match f {
            Field::Fixed(n) => at += n,
            Field::Prefixed => match u32_at(body, at) {
                Some(n) if at + 4 + n <= body.len() => at += 4 + n,
                _ => return false,
            },
            Field::Opaque => match u32_at(body, at) {
                Some(n) if at + 4 + n <= body.len() => at += 4 + n,
                _ => return false,
            },
            Field::StrMap => {
                let Some(n) = u32_at(body, at) else { return false };
                let end = at + 4 + n;
                if end > body.len() {
                    return false;
                }
                let mut p = at + 4;
                while p < end {
                    for _ in 0..2 {
                        match u32_at(body, p) {
                            Some(k) if p + 4 + k <= end => p += 4 + k,
                            _ => return false,
                        }
                    }
                }
                at = end;
            }
        }
        if at > body.len() {
            return false;
        }
    }
    true
}

/// Walk the top-level record framing (opcode, u64 length) and the length fields of the
/// records that carry them, before the mcap crate sees the file: that reader reserves
/// memory from length fields it has not bounded (e.g. 2.9 GB for a 43-byte file, found
/// by the fuzz target). Records inside compressed chunks are not checked here. Returns
/// the offset of the first record that does not fit, if any.
fn framing_damage(buf: &[u8]) -> Option<usize> {
    let mut at = MAGIC.len();
    while at + 9 <= buf.len() {
        let op = buf[at];
        let len = u64::from_le_bytes(buf[at + 1..at + 9].try_into().ok()?);
        let body = at + 9;
        if len > (buf.len() - body) as u64 {
            return Some(at);
        }
        let end = body + len as usize;
        if !fields_fit(&buf[body..end], layout(op)) {
            return Some(at);
        }
        if op == 0x02 {
            // Footer: the end magic follows.
            return None;
        }
        at = end;
    }
    None
}

fn read_unchecked(buf: &[u8], path: &Path, strict: bool) -> ReadResult {
    if buf.len() < MAGIC.len() || &buf[..MAGIC.len()] != MAGIC {
        return Err(BagError::NotMcap { path: path.into() });
    }
    if let Some(at) = framing_damage(buf) {
        if strict || at == MAGIC.len() {
            return Err(BagError::Corrupt {
                path: path.into(),
                messages: 0,
                detail: format!("record at byte {at} is longer than the file"),
            });
        }
        // Lenient: read the intact prefix only.
        return read_unchecked_prefix(&buf[..at], path);
    }
    let opts = if strict {
        mcap::read::Options::ValidateChunkCrcs.into()
    } else {
        mcap::read::Options::IgnoreEndMagic | mcap::read::Options::ValidateChunkCrcs
    };
    let stream = mcap::MessageStream::new_with_options(buf, opts).map_err(|e| BagError::Corrupt {
        path: path.into(),
        messages: 0,
        detail: e.to_string(),
    })?;
    let mut out = vec![];
    let mut channels = Channels::default();
    let mut damage = None;
    for m in stream {
        match m {
            Ok(m) => {
                let ch = &m.channel;
                let schema_name = ch.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
                channels.by_topic.entry(ch.topic.clone()).or_insert_with(|| {
                    let text =
                        ch.schema.as_ref().map(|s| String::from_utf8_lossy(&s.data).into_owned()).unwrap_or_default();
                    (schema_name.clone(), text, ch.message_encoding.clone(), ch.metadata.clone())
                });
                out.push(BagMessage {
                    topic: ch.topic.clone(),
                    schema_name,
                    log_time: m.log_time,
                    publish_time: m.publish_time,
                    data: m.data.into_owned(),
                });
            }
            Err(e) => {
                if strict {
                    return Err(BagError::Corrupt { path: path.into(), messages: out.len(), detail: e.to_string() });
                }
                damage = Some(e.to_string());
                break;
            }
        }
    }
    Ok((out, channels, damage))
}

fn read_unchecked_prefix(buf: &[u8], path: &Path) -> ReadResult {
    let (m, c, _) = read_unchecked(buf, path, false)?;
    Ok((m, c, Some("truncated record".into())))
}

/// Summary facts for `info`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Info {
    pub path: String,
    pub bytes: u64,
    pub profile: String,
    pub compression: Vec<String>,
    pub chunks: usize,
    pub messages: usize,
    pub start_ns: u64,
    pub end_ns: u64,
    pub duration_s: f64,
    /// (topic, type, count, encoding)
    pub topics: Vec<(String, String, usize, String)>,
}

/// Facts about a bag (strictly read: a damaged bag is an error).
pub fn info(path: &Path) -> Result<Info, BagError> {
    let (msgs, channels, _) = read(path, true)?;
    let buf = std::fs::read(path).map_err(|e| BagError::Io { path: path.into(), source: e })?;
    let mut compression = vec![];
    let mut chunks = 0;
    let mut profile = String::new();
    for rec in mcap::read::LinearReader::new(&buf).map_err(|e| BagError::Corrupt {
        path: path.into(),
        messages: 0,
        detail: e.to_string(),
    })? {
        match rec {
            Ok(mcap::records::Record::Header(h)) => profile = h.profile.clone(),
            Ok(mcap::records::Record::Chunk { header, .. }) => {
                chunks += 1;
                let c = if header.compression.is_empty() { "none".to_string() } else { header.compression.clone() };
                if !compression.contains(&c) {
                    compression.push(c);
                }
            }
            Ok(_) => {}
            Err(e) => return Err(BagError::Corrupt { path: path.into(), messages: msgs.len(), detail: e.to_string() }),
        }
    }
    let start = msgs.iter().map(|m| m.log_time).min().unwrap_or(0);
    let end = msgs.iter().map(|m| m.log_time).max().unwrap_or(0);
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for m in &msgs {
        *counts.entry(m.topic.as_str()).or_default() += 1;
    }
    // Channels that carried no message are listed too (from the summary).
    let mut channels = channels;
    let prev = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let summary = std::panic::catch_unwind(|| mcap::Summary::read(&buf).ok().flatten()).ok().flatten();
    std::panic::set_hook(prev);
    if let Some(summary) = summary {
        for ch in summary.channels.values() {
            channels.by_topic.entry(ch.topic.clone()).or_insert_with(|| {
                let name = ch.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
                (name, String::new(), ch.message_encoding.clone(), ch.metadata.clone())
            });
        }
    }
    let topics = channels
        .by_topic
        .iter()
        .map(|(t, (ty, _, enc, _))| (t.clone(), ty.clone(), counts.get(t.as_str()).copied().unwrap_or(0), enc.clone()))
        .collect();
    Ok(Info {
        path: path.display().to_string(),
        bytes: buf.len() as u64,
        profile,
        compression,
        chunks,
        messages: msgs.len(),
        start_ns: start,
        end_ns: end,
        duration_s: end.saturating_sub(start) as f64 * 1e-9,
        topics,
    })
}

/// Name of the metadata record that carries the parameters a recording was made with:
/// key `params` holds them as one JSON object ([`crate::config::map_to_json`]), key
/// `version` the hypoid_dynamics version. `resim` runs with them by default, so a
/// recording says what drove it.
pub const PARAMS_METADATA: &str = "hypoid_dynamics";

/// The metadata records of an MCAP file, by name (the first of each name). Reads the
/// records linearly up to the first damage; a file that is not MCAP is an error.
pub fn read_metadata(path: &Path) -> Result<BTreeMap<String, BTreeMap<String, String>>, BagError> {
    let buf = std::fs::read(path).map_err(|e| BagError::Io { path: path.into(), source: e })?;
    if buf.len() < MAGIC.len() || &buf[..MAGIC.len()] != MAGIC {
        return Err(BagError::NotMcap { path: path.into() });
    }
    let end = framing_damage(&buf).unwrap_or(buf.len());
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let mut out = BTreeMap::new();
    if let Ok(records) = mcap::read::LinearReader::new_with_options(&buf[..end], opts) {
        for r in records {
            match r {
                Ok(mcap::records::Record::Metadata(m)) => {
                    out.entry(m.name).or_insert(m.metadata);
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
    }
    Ok(out)
}

/// A synchronous ROS 2 MCAP writer (profile `ros2`, `ros2msg` schemas, `cdr`).
pub struct BagWriter {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    channels: Vec<u16>,
}

/// An error with its causes: the mcap crate's I/O error says only "I/O error from
/// writing", the OS text ("No space left on device") is in its source.
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cur = c.source();
    }
    s
}

impl BagWriter {
    pub fn create(path: &Path, compression: Compression, topics: &[TopicSpec]) -> Result<BagWriter, BagError> {
        let file = File::create(path).map_err(|e| BagError::Create { path: path.into(), source: e })?;
        Self::on_file(file, path, compression, topics)
    }

    /// Create `path` only if nothing is there: a recording never overwrites a file.
    pub fn create_new(path: &Path, compression: Compression, topics: &[TopicSpec]) -> Result<BagWriter, BagError> {
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|e| BagError::Create { path: path.into(), source: e })?;
        Self::on_file(file, path, compression, topics)
    }

    fn on_file(file: File, path: &Path, compression: Compression, topics: &[TopicSpec]) -> Result<BagWriter, BagError> {
        let werr = |d: String| BagError::Write { path: path.into(), detail: d };
        let compression = match compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        };
        let mut writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("hypoid_dynamics ", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            .chunk_size(Some(4 * 1024 * 1024))
            .create(BufWriter::new(file))
            .map_err(|e| werr(error_chain(&e)))?;
        let mut channels = vec![];
        for t in topics {
            let mut meta = BTreeMap::new();
            meta.insert("offered_qos_profiles".to_string(), OFFERED_QOS.to_string());
            if !t.type_hash.is_empty() {
                meta.insert("topic_type_hash".to_string(), t.type_hash.clone());
            }
            let sid =
                writer.add_schema(&t.schema_name, "ros2msg", t.schema.as_bytes()).map_err(|e| werr(error_chain(&e)))?;
            channels.push(writer.add_channel(sid, &t.topic, "cdr", &meta).map_err(|e| werr(error_chain(&e)))?);
        }
        Ok(BagWriter { path: path.into(), writer, channels })
    }

    /// Write a message on topic `topic` (index into the writer's topic list).
    pub fn write(
        &mut self,
        topic: usize,
        seq: u32,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let Some(&channel_id) = self.channels.get(topic) else {
            return Err(BagError::Write { path: self.path.clone(), detail: format!("no topic #{topic}") });
        };
        let header = mcap::records::MessageHeader { channel_id, sequence: seq, log_time, publish_time };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| BagError::Write { path: self.path.clone(), detail: error_chain(&e) })
    }

    /// A metadata record (name → key/value map), e.g. [`PARAMS_METADATA`].
    pub fn write_metadata(&mut self, name: &str, values: BTreeMap<String, String>) -> Result<(), BagError> {
        let m = mcap::records::Metadata { name: name.into(), metadata: values };
        self.writer.write_metadata(&m).map_err(|e| BagError::Write { path: self.path.clone(), detail: error_chain(&e) })
    }

    /// Finish the current chunk and flush it to the file.
    pub fn flush(&mut self) -> Result<(), BagError> {
        self.writer.flush().map_err(|e| BagError::Write { path: self.path.clone(), detail: error_chain(&e) })
    }

    /// Write the summary and indexes and close.
    pub fn finish(mut self) -> Result<(), BagError> {
        self.writer
            .finish()
            .map(|_| ())
            .map_err(|e| BagError::Write { path: self.path.clone(), detail: error_chain(&e) })
    }
}

/// Decode a CDR payload (with its 4-byte encapsulation header) as a message.
pub fn decode<M: serde::de::DeserializeOwned>(data: &[u8]) -> Result<M, String> {
    if data.len() < 4 {
        return Err("payload shorter than the CDR encapsulation header".into());
    }
    let r = match data[1] {
        1 => cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(&data[4..]),
        0 => cdr_encoding::from_bytes::<M, byteorder::BigEndian>(&data[4..]),
        k => return Err(format!("unsupported CDR encapsulation kind {k}")),
    };
    r.map(|(m, _)| m).map_err(|e| e.to_string())
}
