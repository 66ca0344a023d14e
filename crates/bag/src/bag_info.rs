//! `info`: what a bag holds, answered from each file's MCAP summary section (the
//! footer, then the statistics, channels and chunk indexes it points to: a few
//! kilobytes, whatever the file's size). A file without a summary (cut short, or
//! written without one) is scanned instead, strictly, chunk by chunk.

use std::collections::BTreeMap;
use std::io::{Read, Seek};
use std::ops::ControlFlow;
use std::path::Path;

use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};

use super::bag::BagError;
use super::bag_stream::{scan_file, ScanOptions, RECORD_LIMIT};

/// Facts about one file, or (with `files`) about a bag directory.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Info {
    /// The file or directory, as given.
    pub path: String,
    /// Size on disk, in bytes (a directory: the sum of its files).
    pub bytes: u64,
    /// The MCAP profile of the Header record (`ros2`; a directory: its first file's).
    pub profile: String,
    /// Chunk compressions met (`zstd`, `lz4`, `none` for uncompressed chunks).
    pub compression: Vec<String>,
    /// Number of chunks.
    pub chunks: usize,
    /// Number of messages.
    pub messages: usize,
    /// Log time of the first message, ns since the epoch (0 without messages).
    pub start_ns: u64,
    /// Log time of the last message, ns since the epoch (0 without messages).
    pub end_ns: u64,
    /// `end_ns − start_ns`, in s.
    pub duration_s: f64,
    /// (topic, type, count, encoding)
    pub topics: Vec<(String, String, usize, String)>,
    /// How the answer was found: `summary` (the MCAP summary section) or `scan` (every
    /// record read, when a file has no usable summary); `summary+scan` for a directory
    /// that needed both.
    pub method: String,
    /// Bytes read from the files to answer.
    pub bytes_read: u64,
    /// A directory's files, each as a single file's info.
    pub files: Vec<Info>,
    /// A directory's `metadata.yaml`: `ok`, `missing`, or `stale: ...` (what differs).
    pub metadata_yaml: Option<String>,
}

/// A reader that counts what it hands out.
struct Counting<R> {
    inner: R,
    n: u64,
}

impl<R: Read> Read for Counting<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let k = self.inner.read(buf)?;
        self.n += k as u64;
        Ok(k)
    }
}

impl<R: Seek> Seek for Counting<R> {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}

/// The profile from the Header record, which follows the magic at the start.
fn profile<R: Read + Seek>(f: &mut R) -> Option<String> {
    f.seek(std::io::SeekFrom::Start(0)).ok()?;
    let mut head = [0u8; 8 + 9 + 4];
    f.read_exact(&mut head).ok()?;
    if head[8] != 0x01 {
        return None;
    }
    let n = u32::from_le_bytes([head[17], head[18], head[19], head[20]]) as usize;
    let mut s = vec![0u8; n.min(4096)];
    f.read_exact(&mut s).ok()?;
    Some(String::from_utf8_lossy(&s).into_owned())
}

/// The summary of an open file: `Ok(None)` when it has none (or is cut short), an
/// error only for I/O.
fn summary<R: Read + Seek>(f: &mut R, size: u64) -> std::io::Result<Option<mcap::Summary>> {
    let opts = SummaryReaderOptions::default().with_file_size(size).with_record_length_limit(RECORD_LIMIT);
    let mut r = SummaryReader::new_with_options(opts);
    while let Some(ev) = r.next_event() {
        match ev {
            Ok(SummaryReadEvent::ReadRequest(n)) => {
                let k = f.read(r.insert(n))?;
                r.notify_read(k);
            }
            Ok(SummaryReadEvent::SeekRequest(to)) => {
                let at = f.seek(to)?;
                r.notify_seeked(at);
            }
            Err(_) => return Ok(None),
        }
    }
    Ok(r.finish())
}

/// The summary path, or `None` when the file has no usable summary (no statistics).
fn from_summary(path: &Path, size: u64) -> Result<Option<Info>, BagError> {
    let io = |e| BagError::Io { path: path.into(), source: e };
    let f = std::fs::File::open(path).map_err(io)?;
    let mut f = std::io::BufReader::with_capacity(16 << 10, Counting { inner: f, n: 0 });
    // The mcap crate can panic on malformed lengths: a panic means "no usable summary".
    let prev = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let s = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| summary(&mut f, size)));
    std::panic::set_hook(prev);
    let Some(s) = s.unwrap_or(Ok(None)).map_err(io)? else { return Ok(None) };
    let Some(stats) = s.stats.clone() else { return Ok(None) };
    let profile = profile(&mut f).unwrap_or_default();
    let mut compression = vec![];
    for c in &s.chunk_indexes {
        let c = if c.compression.is_empty() { "none".to_string() } else { c.compression.clone() };
        if !compression.contains(&c) {
            compression.push(c);
        }
    }
    let mut topics: BTreeMap<String, (String, usize, String)> = BTreeMap::new();
    for (id, ch) in &s.channels {
        let n = stats.channel_message_counts.get(id).copied().unwrap_or(0) as usize;
        let e = topics.entry(ch.topic.clone()).or_insert_with(|| {
            (ch.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(), 0, ch.message_encoding.clone())
        });
        e.1 += n;
    }
    let (start, end) =
        if stats.message_count == 0 { (0, 0) } else { (stats.message_start_time, stats.message_end_time) };
    Ok(Some(Info {
        path: path.display().to_string(),
        bytes: size,
        profile,
        compression,
        chunks: s.chunk_indexes.len().max(stats.chunk_count as usize),
        messages: stats.message_count as usize,
        start_ns: start,
        end_ns: end,
        duration_s: end.saturating_sub(start) as f64 * 1e-9,
        topics: topics.into_iter().map(|(t, (ty, n, enc))| (t, ty, n, enc)).collect(),
        method: "summary".into(),
        bytes_read: f.get_ref().n,
        files: vec![],
        metadata_yaml: None,
    }))
}

/// Every record read, strictly (a damaged file is an error).
fn from_scan(path: &Path, size: u64) -> Result<Info, BagError> {
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let (mut start, mut end) = (u64::MAX, 0u64);
    let e = scan_file(path, ScanOptions { strict: true, messages: true }, |ev| {
        if let super::bag_stream::Event::Message { msg, .. } = ev {
            *counts.entry(msg.topic).or_default() += 1;
            start = start.min(msg.log_time);
            end = end.max(msg.log_time);
        }
        ControlFlow::Continue(())
    })?;
    if e.messages == 0 {
        start = 0;
    }
    let topics = e
        .channels
        .by_topic
        .iter()
        .map(|(t, (ty, _, enc, _))| (t.clone(), ty.clone(), counts.get(t).copied().unwrap_or(0), enc.clone()))
        .collect();
    Ok(Info {
        path: path.display().to_string(),
        bytes: size,
        profile: e.profile,
        compression: e.compression,
        chunks: e.chunks,
        messages: e.messages,
        start_ns: start,
        end_ns: end,
        duration_s: end.saturating_sub(start) as f64 * 1e-9,
        topics,
        method: "scan".into(),
        bytes_read: e.bytes_read,
        files: vec![],
        metadata_yaml: None,
    })
}

/// Facts about one MCAP file: from its summary, else by a strict scan.
pub fn file_info(path: &Path) -> Result<Info, BagError> {
    let size = std::fs::metadata(path).map_err(|e| BagError::Io { path: path.into(), source: e })?.len();
    let mut magic = [0u8; 8];
    let starts_right =
        std::fs::File::open(path).and_then(|mut f| f.read_exact(&mut magic)).is_ok_and(|_| &magic == b"\x89MCAP0\r\n");
    if !starts_right {
        return Err(BagError::NotMcap { path: path.into() });
    }
    match from_summary(path, size)? {
        Some(i) => Ok(i),
        None => from_scan(path, size),
    }
}

/// Facts about a bag directory or a single file. A directory's totals add up its
/// files; its `metadata.yaml` is compared with what the files hold.
pub fn info(path: &Path) -> Result<Info, BagError> {
    let bag = super::bag_dir::files(path)?;
    if !bag.is_dir {
        return file_info(path);
    }
    let mut files = vec![];
    for f in &bag.files {
        files.push(file_info(f)?);
    }
    let mut topics: BTreeMap<String, (String, usize, String)> = BTreeMap::new();
    let mut compression: Vec<String> = vec![];
    for f in &files {
        for (t, ty, n, enc) in &f.topics {
            topics.entry(t.clone()).or_insert_with(|| (ty.clone(), 0, enc.clone())).1 += n;
        }
        for c in &f.compression {
            if !compression.contains(c) {
                compression.push(c.clone());
            }
        }
    }
    let with = |f: &&Info| f.messages > 0;
    let start = files.iter().filter(with).map(|f| f.start_ns).min().unwrap_or(0);
    let end = files.iter().filter(with).map(|f| f.end_ns).max().unwrap_or(0);
    let mut methods: Vec<&str> = files.iter().map(|f| f.method.as_str()).collect();
    methods.sort();
    methods.dedup();
    let mut i = Info {
        path: path.display().to_string(),
        bytes: files.iter().map(|f| f.bytes).sum(),
        profile: files.first().map(|f| f.profile.clone()).unwrap_or_default(),
        compression,
        chunks: files.iter().map(|f| f.chunks).sum(),
        messages: files.iter().map(|f| f.messages).sum(),
        start_ns: start,
        end_ns: end,
        duration_s: end.saturating_sub(start) as f64 * 1e-9,
        topics: topics.into_iter().map(|(t, (ty, n, enc))| (t, ty, n, enc)).collect(),
        method: methods.join("+"),
        bytes_read: files.iter().map(|f| f.bytes_read).sum(),
        files: vec![],
        metadata_yaml: None,
    };
    i.metadata_yaml = Some(metadata_state(path, &files));
    i.files = files;
    Ok(i)
}

/// `ok`, `missing`, or `stale: ...`: whether `metadata.yaml` names these files with
/// these counts.
fn metadata_state(dir: &Path, files: &[Info]) -> String {
    let m = match super::metadata_yaml::read(dir) {
        Ok(Some(m)) => m,
        Ok(None) => return "missing".into(),
        Err(e) => return format!("unreadable: {e}"),
    };
    let name = |p: &str| Path::new(p).file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let listed: Vec<String> = m.relative_file_paths.iter().map(|p| name(p)).collect();
    let found: Vec<String> = files.iter().map(|f| name(&f.path)).collect();
    let mut why = vec![];
    if listed != found {
        why.push(format!("lists files {listed:?}, the directory holds {found:?}"));
    }
    let total: usize = files.iter().map(|f| f.messages).sum();
    if m.message_count as usize != total {
        why.push(format!("says {} messages, the files hold {total}", m.message_count));
    }
    if why.is_empty() {
        "ok".into()
    } else {
        format!("stale: {}", why.join("; "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("hypoid_info_{name}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("dir");
        d
    }

    /// A complete MCAP file of `n` Float64 messages on one topic, with or without a
    /// summary section.
    fn write(path: &Path, n: u64, summary: bool) {
        let f = std::io::BufWriter::new(std::fs::File::create(path).expect("create"));
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .emit_summary_records(summary)
            .emit_statistics(summary)
            .emit_chunk_indexes(summary)
            .emit_summary_offsets(summary)
            .create(f)
            .expect("writer");
        let sid = w.add_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data").expect("schema");
        let ch = w.add_channel(sid, "/x", "cdr", &BTreeMap::new()).expect("channel");
        for k in 0..n {
            let h =
                mcap::records::MessageHeader { channel_id: ch, sequence: k as u32, log_time: 10 + k, publish_time: 0 };
            w.write_to_known_channel(&h, &[0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]).expect("message");
        }
        w.finish().expect("finish");
    }

    #[test]
    fn the_summary_answers_and_a_file_without_one_is_scanned() {
        let d = scratch("paths");
        let (with, without) = (d.join("with.mcap"), d.join("without.mcap"));
        write(&with, 5, true);
        write(&without, 5, false);
        for (p, method) in [(&with, "summary"), (&without, "scan")] {
            let i = file_info(p).expect("info");
            assert_eq!(i.method, method, "{}", p.display());
            assert_eq!(i.messages, 5);
            assert_eq!((i.start_ns, i.end_ns), (10, 14));
            assert_eq!(i.topics, vec![("/x".to_string(), "std_msgs/msg/Float64".to_string(), 5, "cdr".to_string())]);
            assert_eq!(i.profile, "ros2");
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_directory_adds_up_its_files_and_checks_metadata_yaml() {
        let d = scratch("dir").join("b");
        std::fs::create_dir_all(&d).expect("dir");
        write(&d.join("b_0.mcap"), 3, true);
        write(&d.join("b_1.mcap"), 4, true);
        let i = info(&d).expect("info");
        assert_eq!(i.messages, 7);
        assert_eq!(i.files.len(), 2);
        assert_eq!(i.metadata_yaml.as_deref(), Some("missing"));
        let spec = hypoid_messages::topics::TopicSpec {
            topic: "/x".into(),
            schema_name: "std_msgs/msg/Float64".into(),
            schema: String::new(),
            type_hash: String::new(),
            qos: hypoid_messages::topics::Qos::RELIABLE,
        };
        let mut stats = crate::metadata_yaml::BagStats { topics: vec![spec], files: vec![] };
        for (name, n) in [("b_0.mcap", 3), ("b_1.mcap", 4)] {
            let mut f = crate::metadata_yaml::FileStats { path: name.into(), ..Default::default() };
            f.add(0, 10, n);
            stats.files.push(f);
        }
        crate::metadata_yaml::write(&d, &stats.metadata()).expect("write");
        assert_eq!(info(&d).expect("info").metadata_yaml.as_deref(), Some("ok"));
        // What a SIGKILL leaves: the last file's messages not in metadata.yaml.
        stats.files[1].counts[0] = 1;
        crate::metadata_yaml::write(&d, &stats.metadata()).expect("write");
        let m = info(&d).expect("info").metadata_yaml.unwrap_or_default();
        assert!(m.starts_with("stale") && m.contains("says 4 messages, the files hold 7"), "{m}");
        let _ = std::fs::remove_dir_all(d.parent().expect("parent"));
    }
}
