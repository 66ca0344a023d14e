//! Reading and writing ROS 2 MCAP files (the node's recordings, `resim` outputs).
//!
//! Reading is strict by default: the file must start and end with the MCAP magic and
//! every chunk's CRC must match, so a truncated or corrupted file gives a clear error
//! naming the file and how far it was readable, never a panic. `recover` reads leniently
//! up to the first damage (the finished chunks of a recording cut by SIGKILL). All
//! reading goes through [`super::bag_stream`], a chunk at a time; [`read`] collects the
//! messages for the tests and small files, the tools never do.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use super::bag_stream::{scan_file, scan_reader, Event, ScanOptions};
pub use crate::records::{BagError, BagMessage, Channels};
use crate::Compression;
use hypoid_messages::topics::TopicSpec;

/// Read all messages into memory: for tests and small files only (the tools stream,
/// see [`super::bag_stream`]). `strict`: require the end magic and intact chunks;
/// otherwise stop quietly at the first damage and return what was readable.
pub fn read(path: &Path, strict: bool) -> ReadResult {
    let f = File::open(path).map_err(|e| BagError::Io { path: path.into(), source: e })?;
    collect(std::io::BufReader::new(f), path, strict)
}

/// What [`read`] returns: messages, channels, and the damage that stopped a lenient read.
pub type ReadResult = Result<(Vec<BagMessage>, Channels, Option<String>), BagError>;

/// [`read`] on bytes already in memory (`path` only names them in errors). The reading
/// path the fuzz target exercises: the same streaming reader the tools use.
pub fn read_bytes(buf: &[u8], path: &Path, strict: bool) -> ReadResult {
    collect(buf, path, strict)
}

fn collect<R: std::io::Read>(src: R, path: &Path, strict: bool) -> ReadResult {
    let mut out = vec![];
    let opts = ScanOptions { strict, messages: true };
    let end = scan_reader(src, path, opts, |e| {
        if let Event::Message { msg, .. } = e {
            out.push(msg);
        }
        std::ops::ControlFlow::Continue(())
    })?;
    Ok((out, end.channels, end.damage))
}

/// Name of the metadata record that carries the parameters a recording was made with:
/// key `params` holds them as one JSON object (`hypoid_config::map_to_json`), key
/// `version` the hypoid_dynamics version. `resim` runs with them by default, so a
/// recording says what drove it.
pub const PARAMS_METADATA: &str = "hypoid_dynamics";

/// The metadata records of an MCAP file, by name (the first of each name), read up to
/// the first damage. Chunks are skipped, not decompressed. A file that is not MCAP is
/// an error.
pub fn read_metadata(path: &Path) -> Result<BTreeMap<String, BTreeMap<String, String>>, BagError> {
    let mut out = BTreeMap::new();
    let opts = ScanOptions { strict: false, messages: false };
    scan_file(path, opts, |e| {
        if let Event::Metadata { name, values } = e {
            out.entry(name.to_string()).or_insert_with(|| values.clone());
        }
        std::ops::ControlFlow::Continue(())
    })?;
    Ok(out)
}

/// The first metadata record named `name` in the file, if any; the scan stops there.
pub fn find_metadata(path: &Path, name: &str) -> Result<Option<BTreeMap<String, String>>, BagError> {
    let mut found = None;
    let opts = ScanOptions { strict: false, messages: false };
    scan_file(path, opts, |e| match e {
        Event::Metadata { name: n, values } if n == name => {
            found = Some(values.clone());
            std::ops::ControlFlow::Break(())
        }
        _ => std::ops::ControlFlow::Continue(()),
    })?;
    Ok(found)
}

/// A synchronous ROS 2 MCAP writer (profile `ros2`, `ros2msg` schemas, `cdr`).
pub struct BagWriter {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    channels: Vec<u16>,
    /// Length of the file after the last successful [`Self::flush`]: every chunk up to
    /// there is complete on disk ([`Self::abandon`] keeps exactly that).
    committed: u64,
    /// The topics declared and what was written on them, for the `rosbag2` record.
    topics: Vec<TopicSpec>,
    stats: crate::metadata_yaml::FileStats,
}

/// Name of the metadata record rosbag2 (Jazzy) writes into every MCAP file it closes.
pub const ROSBAG2_METADATA: &str = "rosbag2";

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
    /// Creates (or truncates) `path` and declares `topics` on it (indices for
    /// [`Self::write`] in their order).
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
        let options = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("hypoid_dynamics ", env!("CARGO_PKG_VERSION")))
            .chunk_size(Some(4 * 1024 * 1024))
            .compression_threads(0);
        // zstd's negative (fast) levels go through `zstd_level`, which vendor/mcap adds
        // (PATCHES.md, zstd-level): the published crate takes only u32 levels.
        let options = match compression {
            Compression::Zstd(level) => options.compression(Some(mcap::Compression::Zstd)).zstd_level(level),
            Compression::Lz4(level) => options.compression(Some(mcap::Compression::Lz4)).compression_level(level),
            Compression::None => options.compression(None),
        };
        let writer = options.create(BufWriter::new(file)).map_err(|e| werr(error_chain(&e)))?;
        let mut w = BagWriter {
            path: path.into(),
            writer,
            channels: vec![],
            committed: 0,
            topics: vec![],
            stats: crate::metadata_yaml::FileStats::default(),
        };
        for t in topics {
            w.add_topic(t)?;
        }
        Ok(w)
    }

    /// Declares one more topic; its index for [`Self::write`] is the number declared before.
    pub fn add_topic(&mut self, t: &TopicSpec) -> Result<usize, BagError> {
        let werr = |e: mcap::McapError| BagError::Write { path: self.path.clone(), detail: error_chain(&e) };
        let mut meta = BTreeMap::new();
        meta.insert("offered_qos_profiles".to_string(), t.qos.offered_qos_profiles());
        if !t.type_hash.is_empty() {
            meta.insert("topic_type_hash".to_string(), t.type_hash.clone());
        }
        let sid = self.writer.add_schema(&t.schema_name, "ros2msg", t.schema.as_bytes()).map_err(werr)?;
        let id = self.writer.add_channel(sid, &t.topic, "cdr", &meta).map_err(werr)?;
        self.channels.push(id);
        self.topics.push(t.clone());
        Ok(self.channels.len() - 1)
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
            .map_err(|e| BagError::Write { path: self.path.clone(), detail: error_chain(&e) })?;
        self.stats.add(topic, log_time, 1);
        Ok(())
    }

    /// The `rosbag2` metadata record Jazzy's MCAP storage plugin writes at close:
    /// `serialized_metadata` (this file's bag metadata, version 9: topics with their QoS
    /// and type hashes, counts, start and duration) and `ROS_DISTRO`. rosbag2 reads the
    /// version from it to parse the channels' `offered_qos_profiles` (names from 9 on).
    fn rosbag2_record(&self) -> BTreeMap<String, String> {
        let name = self.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let file = crate::metadata_yaml::FileStats { path: name, ..self.stats.clone() };
        let bag = crate::metadata_yaml::BagStats { topics: self.topics.clone(), files: vec![file] };
        let yaml = serde_norway::to_string(&bag.metadata()).unwrap_or_default();
        BTreeMap::from([("serialized_metadata".to_string(), yaml), ("ROS_DISTRO".to_string(), "jazzy".to_string())])
    }

    /// A metadata record (name → key/value map), e.g. [`PARAMS_METADATA`].
    pub fn write_metadata(&mut self, name: &str, values: BTreeMap<String, String>) -> Result<(), BagError> {
        let m = mcap::records::Metadata { name: name.into(), metadata: values };
        self.writer.write_metadata(&m).map_err(|e| BagError::Write { path: self.path.clone(), detail: error_chain(&e) })
    }

    /// Finish the current chunk and flush it to the file.
    pub fn flush(&mut self) -> Result<(), BagError> {
        self.writer.flush().map_err(|e| BagError::Write { path: self.path.clone(), detail: error_chain(&e) })?;
        self.committed = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(self.committed);
        Ok(())
    }

    /// Close a file whose write or finish failed (a full disk): cut it back to its last
    /// complete chunk ([`Self::flush`]) and end it there with a Data End record, a footer
    /// without summary and the closing magic (MCAP spec: a summary is optional; readers
    /// then read the data section linearly). The bytes of the broken chunk are freed
    /// first, so the 50 bytes this adds fit even on a disk that was full. Returns the
    /// new length of the file.
    pub fn abandon(self) -> Result<u64, BagError> {
        let BagWriter { path, writer, committed, .. } = self;
        // The writer's own finish (in its drop) fails or writes a torn summary: cut after it.
        drop(writer);
        let werr = |e: std::io::Error| BagError::Write { path: path.clone(), detail: e.to_string() };
        let mut f = std::fs::OpenOptions::new().write(true).open(&path).map_err(werr)?;
        f.set_len(committed).map_err(werr)?;
        use std::io::{Seek, Write};
        f.seek(std::io::SeekFrom::End(0)).map_err(werr)?;
        let mut tail = Vec::with_capacity(50);
        // Data End (op 0x0F): data_section_crc 0 = not computed.
        tail.push(0x0F);
        tail.extend_from_slice(&4u64.to_le_bytes());
        tail.extend_from_slice(&0u32.to_le_bytes());
        // Footer (op 0x02): summary_start 0, summary_offset_start 0 (no summary), crc 0.
        tail.push(0x02);
        tail.extend_from_slice(&20u64.to_le_bytes());
        tail.extend_from_slice(&[0u8; 20]);
        tail.extend_from_slice(b"\x89MCAP0\r\n");
        f.write_all(&tail).map_err(werr)?;
        f.sync_all().map_err(werr)?;
        Ok(committed + tail.len() as u64)
    }

    /// Write the summary and indexes and close.
    /// On failure (a full disk) the file is cut back to its last complete chunk and
    /// closed there ([`Self::abandon`]), so it stays a readable MCAP file.
    pub fn finish(mut self) -> Result<(), BagError> {
        let record = mcap::records::Metadata { name: ROSBAG2_METADATA.into(), metadata: self.rosbag2_record() };
        let finished = self.writer.write_metadata(&record).and_then(|_| self.writer.finish().map(|_| ()));
        match finished {
            Ok(_) => Ok(()),
            Err(e) => {
                let err = BagError::Write { path: self.path.clone(), detail: error_chain(&e) };
                let _ = self.abandon();
                Err(err)
            }
        }
    }
}

/// Why a CDR payload does not decode as the message type asked for.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Fewer than the 4 bytes of the encapsulation header.
    #[error("payload shorter than the CDR encapsulation header")]
    Short,
    /// The header's encapsulation kind is neither plain CDR big-endian (0) nor
    /// little-endian (1).
    #[error("unsupported CDR encapsulation kind {0}")]
    Encapsulation(u8),
    /// The CDR deserializer's error, as its text (so that the error stays `Clone` and
    /// `PartialEq`, and the cdr-encoding crate's type out of this crate's API).
    #[error("{0}")]
    Cdr(String),
}

/// Decode a CDR payload (with its 4-byte encapsulation header) as a message.
pub fn decode<M: serde::de::DeserializeOwned>(data: &[u8]) -> Result<M, DecodeError> {
    if data.len() < 4 {
        return Err(DecodeError::Short);
    }
    let r = match data[1] {
        1 => cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(&data[4..]),
        0 => cdr_encoding::from_bytes::<M, byteorder::BigEndian>(&data[4..]),
        k => return Err(DecodeError::Encapsulation(k)),
    };
    r.map(|(m, _)| m).map_err(|e| DecodeError::Cdr(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The decoder's errors keep the texts they had as `String`s.
    #[test]
    fn decode_errors_keep_their_texts() {
        use hypoid_messages::std_msgs::Float64;
        let short = decode::<Float64>(&[0, 1]).err();
        assert_eq!(short, Some(DecodeError::Short));
        assert_eq!(short.map(|e| e.to_string()).as_deref(), Some("payload shorter than the CDR encapsulation header"));
        let kind = decode::<Float64>(&[0, 7, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]).err();
        assert_eq!(kind, Some(DecodeError::Encapsulation(7)));
        assert_eq!(kind.map(|e| e.to_string()).as_deref(), Some("unsupported CDR encapsulation kind 7"));
        // A payload too short for the float64: the deserializer's own error.
        assert!(matches!(decode::<Float64>(&[0, 1, 0, 0, 1, 2]), Err(DecodeError::Cdr(_))));
        let ok: Float64 = decode(&[0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0xf0, 0x3f]).expect("1.0");
        assert_eq!(ok.data, 1.0);
    }

    /// A file whose writing failed is cut back to its last complete chunk and closed
    /// there: a strict read (which checks the footer and its magic) gets exactly the
    /// messages flushed before, none of the broken chunk's.
    #[test]
    fn an_abandoned_file_is_a_valid_mcap_of_its_complete_chunks() {
        let dir = std::env::temp_dir().join(format!("hypoid_bag_abandon_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("a.mcap");
        let topic = TopicSpec::of::<hypoid_messages::std_msgs::Float64>("/x");
        let mut w = BagWriter::create_new(&path, Compression::None, std::slice::from_ref(&topic)).expect("writer");
        let payload = |v: f64| {
            let mut p = vec![0, 1, 0, 0];
            p.extend_from_slice(&v.to_le_bytes());
            p
        };
        for k in 0..10u32 {
            w.write(0, k, k as u64, k as u64, &payload(k as f64)).expect("write");
        }
        w.flush().expect("flush");
        // These stay in the open chunk, as when the disk filled during the next write.
        for k in 10..20u32 {
            w.write(0, k, k as u64, k as u64, &payload(k as f64)).expect("write");
        }
        let len = w.abandon().expect("abandon");
        assert_eq!(std::fs::metadata(&path).map(|m| m.len()).ok(), Some(len));
        let (msgs, _, damage) = read(&path, true).expect("a strict read of the abandoned file");
        assert!(damage.is_none(), "{damage:?}");
        let values: Vec<f64> = msgs
            .iter()
            .filter_map(|m| decode::<hypoid_messages::std_msgs::Float64>(&m.data).ok())
            .map(|f| f.data)
            .collect();
        assert_eq!(values, (0..10).map(f64::from).collect::<Vec<_>>());
        // Without the closing records the same bytes are a torn file to a strict read.
        let f = std::fs::OpenOptions::new().write(true).open(&path).expect("open");
        f.set_len(len - 50).expect("cut");
        let torn = read(&path, true);
        assert!(torn.as_ref().map(|r| r.2.is_some()).unwrap_or(true), "a torn file read as whole");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The same messages (float64 waveforms, as the node records them) written at each
    /// compression: every file reads back to the same messages, and the level reaches
    /// the compressor: zstd 1 gives a smaller file than −5 (they would be the same if
    /// `zstd_level` were dropped on the way: vendor/mcap PATCHES.md, zstd-level) and than
    /// no compression. (On this tone-plus-noise data −5 and lz4 save almost nothing: the
    /// low mantissa bits of float64 samples are as good as random.)
    #[test]
    fn compression_levels_reach_the_compressor_and_read_back() {
        let dir = std::env::temp_dir().join(format!("hypoid_bag_levels_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let topic = TopicSpec {
            topic: "/w".into(),
            schema_name: "std_msgs/msg/Float64MultiArray".into(),
            schema: "float64[] data".into(),
            type_hash: String::new(),
            qos: hypoid_messages::topics::Qos::RELIABLE,
        };
        let payload = |k: usize| -> Vec<u8> {
            let mut b = vec![0, 1, 0, 0];
            b.extend_from_slice(&256u32.to_le_bytes());
            for i in 0..256 {
                let t = (k * 256 + i) as f64 / 25600.0;
                let x = 1000.0 + 200.0 * (std::f64::consts::TAU * 333.3 * t).sin() + 3.0 * (7100.0 * t).cos();
                b.extend_from_slice(&x.to_le_bytes());
            }
            b
        };
        let mut sizes = vec![];
        for (name, c) in [
            ("zstd1", Compression::Zstd(1)),
            ("zstdm5", Compression::Zstd(-5)),
            ("lz4", Compression::Lz4(0)),
            ("none", Compression::None),
        ] {
            let path = dir.join(format!("{name}.mcap"));
            let mut w = BagWriter::create_new(&path, c, std::slice::from_ref(&topic)).expect("writer");
            for k in 0..400 {
                w.write(0, k as u32, k as u64 * 10_000_000, k as u64 * 10_000_000, &payload(k)).expect("write");
            }
            w.finish().expect("finish");
            let (msgs, _, damage) = read(&path, true).expect("read");
            assert_eq!(damage, None);
            assert_eq!(msgs.len(), 400, "{name}");
            assert!(msgs.iter().enumerate().all(|(k, m)| m.data == payload(k)), "{name}: payloads differ");
            sizes.push(std::fs::metadata(&path).expect("size").len());
        }
        let _ = std::fs::remove_dir_all(&dir);
        let [z1, zm5, lz4, none] = sizes[..] else { unreachable!("four files") };
        assert!(
            z1 < zm5 && z1 < none && lz4 <= none + 1024,
            "sizes zstd 1 {z1}, zstd -5 {zm5}, lz4 {lz4}, none {none}"
        );
    }
}
