//! rosbag2's `metadata.yaml`, version 9 (what Jazzy writes): the file `ros2 bag info`,
//! `ros2 bag play` and PyPI `rosbags` read before they open a split bag.
//!
//! The layout follows rosbag2_storage's `yaml.hpp` on the jazzy branch field for field.
//! From version 9 on, `offered_qos_profiles` is a YAML sequence with the policies as
//! strings (`keep_last`, `reliable`, ...); Jazzy's reader requires a sequence there when
//! the version is 9 (a version-8 style string would make `ros2 bag info` throw), so
//! that is what is written. Compression fields stay empty: chunks are compressed inside
//! the MCAP files, which is rosbag2's "storage" compression and is not declared here.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use hypoid_messages::topics::{Durability, Qos as OfferedQos, Reliability, TopicSpec};

/// The name rosbag2 gives the file inside a bag directory.
pub const FILE_NAME: &str = "metadata.yaml";

/// The metadata version Jazzy writes.
pub const VERSION: u32 = 9;

/// The whole `metadata.yaml` (what [`write()`] writes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetadataFile {
    pub(crate) rosbag2_bagfile_information: BagMetadata,
}

/// `rosbag2_bagfile_information`: the bag as `metadata.yaml` describes it (what [`read`]
/// returns).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BagMetadata {
    pub(crate) version: u32,
    pub(crate) storage_identifier: String,
    /// From the first message's log time to the last's.
    pub duration: Nanoseconds,
    /// Log time of the first message.
    pub starting_time: SinceEpoch,
    /// Messages in all the files.
    pub message_count: u64,
    pub(crate) topics_with_message_count: Vec<TopicInformation>,
    #[serde(default)]
    pub(crate) compression_format: String,
    #[serde(default)]
    pub(crate) compression_mode: String,
    /// The files, relative to the bag directory, in split order.
    pub relative_file_paths: Vec<String>,
    /// The files with their own counts and spans.
    #[serde(default)]
    pub files: Vec<FileInformation>,
    #[serde(default)]
    pub(crate) custom_data: Option<std::collections::BTreeMap<String, String>>,
    #[serde(default)]
    pub(crate) ros_distro: String,
}

/// A duration, as rosbag2 writes it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Nanoseconds {
    /// The duration, in ns.
    pub nanoseconds: u64,
}

/// A time, as rosbag2 writes it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SinceEpoch {
    /// ns since the epoch.
    pub nanoseconds_since_epoch: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct TopicInformation {
    pub topic_metadata: TopicMetadata,
    pub message_count: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct TopicMetadata {
    pub name: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub serialization_format: String,
    /// Version 9: a sequence of profiles; older bags carry a YAML string here, which is
    /// kept as it is when read.
    #[serde(default)]
    pub offered_qos_profiles: serde_norway::Value,
    #[serde(default)]
    pub type_description_hash: String,
}

/// One file of a bag, in `metadata.yaml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileInformation {
    /// File name, relative to the bag directory.
    pub path: String,
    pub(crate) starting_time: SinceEpoch,
    pub(crate) duration: Nanoseconds,
    /// Messages in the file.
    pub message_count: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
struct QosTime {
    sec: u64,
    nsec: u64,
}

/// One offered QoS profile in the version-9 form.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct Qos {
    history: &'static str,
    depth: u32,
    reliability: &'static str,
    durability: &'static str,
    deadline: QosTime,
    lifespan: QosTime,
    liveliness: &'static str,
    liveliness_lease_duration: QosTime,
    avoid_ros_namespace_conventions: bool,
}

/// `offered_qos_profiles` of a topic offered with `offered`, in metadata.yaml's
/// (version 9) spelling, with its enums as names (the MCAP channel metadata spells them
/// as integers: [`OfferedQos::offered_qos_profiles`]).
pub fn offered_qos(offered: OfferedQos) -> serde_norway::Value {
    let zero = || QosTime { sec: 0, nsec: 0 };
    let q = Qos {
        history: "keep_last",
        depth: offered.depth,
        reliability: match offered.reliability {
            Reliability::Reliable => "reliable",
            Reliability::BestEffort => "best_effort",
        },
        durability: match offered.durability {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient_local",
        },
        deadline: zero(),
        lifespan: zero(),
        liveliness: "automatic",
        liveliness_lease_duration: zero(),
        avoid_ros_namespace_conventions: false,
    };
    serde_norway::to_value(vec![q]).unwrap_or(serde_norway::Value::Null)
}

/// Message counts and log-time span of one file of a bag, topic by topic.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FileStats {
    /// File name inside the bag directory.
    pub path: String,
    /// Per topic, in [`BagStats::topics`] order (shorter when later topics were added).
    pub counts: Vec<u64>,
    /// (first, last) log time, ns since the epoch.
    pub span: Option<(u64, u64)>,
}

impl FileStats {
    /// Counts `n` messages of topic number `topic` logged at `log_time` (ns since the
    /// epoch), widening the span to it.
    pub fn add(&mut self, topic: usize, log_time: u64, n: u64) {
        if self.counts.len() <= topic {
            self.counts.resize(topic + 1, 0);
        }
        self.counts[topic] += n;
        self.span = Some(match self.span {
            None => (log_time, log_time),
            Some((a, b)) => (a.min(log_time), b.max(log_time)),
        });
    }

    /// Adds what `other` counted (the same topic numbering).
    pub fn merge(&mut self, other: &FileStats) {
        if self.counts.len() < other.counts.len() {
            self.counts.resize(other.counts.len(), 0);
        }
        for (mine, theirs) in self.counts.iter_mut().zip(&other.counts) {
            *mine += theirs;
        }
        if let Some((a, b)) = other.span {
            self.span = Some(self.span.map_or((a, b), |(x, y)| (x.min(a), y.max(b))));
        }
    }

    /// Messages counted, over all topics.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }
}

/// What a bag directory's `metadata.yaml` is made from: its topics and its files.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BagStats {
    /// The topics, numbered in this order ([`FileStats::counts`]).
    pub topics: Vec<TopicSpec>,
    /// The bag's files, in split order.
    pub files: Vec<FileStats>,
}

impl BagStats {
    /// The index of `topic` by name, adding it if new.
    pub fn topic_index(&mut self, spec: &TopicSpec) -> usize {
        match self.topics.iter().position(|t| t.topic == spec.topic) {
            Some(i) => i,
            None => {
                self.topics.push(spec.clone());
                self.topics.len() - 1
            }
        }
    }

    /// The `metadata.yaml` of these topics and files (version 9, storage `mcap`).
    pub fn metadata(&self) -> MetadataFile {
        let span = self
            .files
            .iter()
            .filter_map(|f| f.span)
            .fold(None, |acc: Option<(u64, u64)>, (a, b)| Some(acc.map_or((a, b), |(x, y)| (x.min(a), y.max(b)))));
        let (start, end) = span.unwrap_or((0, 0));
        let topics = self
            .topics
            .iter()
            .enumerate()
            .map(|(i, t)| TopicInformation {
                topic_metadata: TopicMetadata {
                    name: t.topic.clone(),
                    type_name: t.schema_name.clone(),
                    serialization_format: "cdr".into(),
                    offered_qos_profiles: offered_qos(t.qos),
                    type_description_hash: t.type_hash.clone(),
                },
                message_count: self.files.iter().map(|f| f.counts.get(i).copied().unwrap_or(0)).sum(),
            })
            .collect();
        let files = self
            .files
            .iter()
            .map(|f| {
                let (a, b) = f.span.unwrap_or((0, 0));
                FileInformation {
                    path: f.path.clone(),
                    starting_time: SinceEpoch { nanoseconds_since_epoch: a },
                    duration: Nanoseconds { nanoseconds: b - a },
                    message_count: f.total(),
                }
            })
            .collect();
        MetadataFile {
            rosbag2_bagfile_information: BagMetadata {
                version: VERSION,
                storage_identifier: "mcap".into(),
                duration: Nanoseconds { nanoseconds: end - start },
                starting_time: SinceEpoch { nanoseconds_since_epoch: start },
                message_count: self.files.iter().map(FileStats::total).sum(),
                topics_with_message_count: topics,
                compression_format: String::new(),
                compression_mode: String::new(),
                relative_file_paths: self.files.iter().map(|f| f.path.clone()).collect(),
                files,
                custom_data: None,
                ros_distro: "jazzy".into(),
            },
        }
    }
}

/// A `metadata.yaml` that cannot be read or written; names the file and the reason.
#[derive(Debug, thiserror::Error)]
pub enum MetadataError {
    /// The file (or its temporary file) could not be read, written or renamed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The YAML could not be parsed as (or serialized to) rosbag2 metadata.
    #[error("{path}: not rosbag2 metadata: {detail}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// serde_norway's error.
        detail: String,
    },
}

/// Writes `dir/metadata.yaml` atomically: a reader (or a crash) sees the old file or
/// the new one, never half of one.
pub fn write(dir: &Path, m: &MetadataFile) -> Result<(), MetadataError> {
    let path = dir.join(FILE_NAME);
    let tmp = dir.join(format!(".{FILE_NAME}.tmp"));
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| MetadataError::Io { path: p, source }
    };
    let text =
        serde_norway::to_string(m).map_err(|e| MetadataError::Parse { path: path.clone(), detail: e.to_string() })?;
    let written = (|| {
        let mut f = std::fs::File::create(&tmp).map_err(io(&tmp))?;
        f.write_all(text.as_bytes()).map_err(io(&tmp))?;
        // Durable before it replaces the old one: a power cut must not leave an empty file.
        f.sync_all().map_err(io(&tmp))?;
        drop(f);
        std::fs::rename(&tmp, &path).map_err(io(&path))
    })();
    if written.is_err() {
        // A full disk: the old metadata.yaml stays as it was, and no temporary is left.
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// Reads `dir/metadata.yaml`; `Ok(None)` when there is none.
pub fn read(dir: &Path) -> Result<Option<BagMetadata>, MetadataError> {
    let path = dir.join(FILE_NAME);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(MetadataError::Io { path, source }),
    };
    let m: MetadataFile = serde_norway::from_str(&text)
        .map_err(|e| MetadataError::Parse { path: path.clone(), detail: e.to_string() })?;
    Ok(Some(m.rosbag2_bagfile_information))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats() -> BagStats {
        let topics = hypoid_messages::topics::topic_table(|n| n.replace("~/", "/n/"), &[], OfferedQos::BEST_EFFORT);
        let mut s = BagStats { topics, files: vec![] };
        let mut f0 = FileStats { path: "b_0.mcap".into(), ..Default::default() };
        f0.add(0, 1_000, 1);
        f0.add(4, 3_000, 2);
        let mut f1 = FileStats { path: "b_1.mcap".into(), ..Default::default() };
        f1.add(0, 5_000, 1);
        s.files = vec![f0, f1];
        s
    }

    #[test]
    fn totals_and_spans_add_up_over_files() {
        let m = stats().metadata().rosbag2_bagfile_information;
        assert_eq!(m.message_count, 4);
        assert_eq!(m.starting_time.nanoseconds_since_epoch, 1_000);
        assert_eq!(m.duration.nanoseconds, 4_000);
        assert_eq!(m.relative_file_paths, ["b_0.mcap", "b_1.mcap"]);
        assert_eq!(m.files[0].message_count, 3);
        assert_eq!(m.files[0].duration.nanoseconds, 2_000);
        assert_eq!(m.files[1].starting_time.nanoseconds_since_epoch, 5_000);
        assert_eq!(m.topics_with_message_count[0].message_count, 2);
        assert_eq!(m.topics_with_message_count[4].message_count, 2);
        assert_eq!(m.topics_with_message_count[1].message_count, 0);
    }

    #[test]
    fn the_yaml_has_jazzys_version_9_shape() {
        let text = serde_norway::to_string(&stats().metadata()).expect("yaml");
        let v: serde_norway::Value = serde_norway::from_str(&text).expect("parse");
        let b = &v["rosbag2_bagfile_information"];
        assert_eq!(b["version"].as_u64(), Some(9));
        assert_eq!(b["storage_identifier"].as_str(), Some("mcap"));
        assert_eq!(b["ros_distro"].as_str(), Some("jazzy"));
        assert!(b["custom_data"].is_null());
        let t = &b["topics_with_message_count"][0]["topic_metadata"];
        assert_eq!(t["serialization_format"].as_str(), Some("cdr"));
        assert!(t["type_description_hash"].as_str().is_some_and(|h| h.starts_with("RIHS01_")));
        let q = &t["offered_qos_profiles"][0];
        assert_eq!(q["history"].as_str(), Some("keep_last"));
        // The first topic is a scalar one, offered best effort in stats(); the waveform reliable.
        assert_eq!(q["reliability"].as_str(), Some("best_effort"));
        let w = &b["topics_with_message_count"][4]["topic_metadata"]["offered_qos_profiles"][0];
        assert_eq!(w["reliability"].as_str(), Some("reliable"));
        assert_eq!(q["durability"].as_str(), Some("volatile"));
        assert_eq!(q["depth"].as_u64(), Some(1000));
        assert_eq!(q["deadline"]["nsec"].as_u64(), Some(0));
    }

    #[test]
    fn written_atomically_and_read_back() {
        let dir = std::env::temp_dir().join(format!("hypoid_meta_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        assert!(read(&dir).expect("read").is_none());
        let m = stats().metadata();
        write(&dir, &m).expect("write");
        write(&dir, &m).expect("rewrite over the old one");
        assert_eq!(read(&dir).expect("read"), Some(m.rosbag2_bagfile_information));
        assert!(!dir.join(".metadata.yaml.tmp").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
