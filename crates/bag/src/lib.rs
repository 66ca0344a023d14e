//! rosbag2 bag directories on the mcap crate alone (no DDS): MCAP writing
//! ([`bag::BagWriter`]), strict and lenient streaming reading ([`bag_stream`]),
//! `metadata.yaml` version 9 ([`metadata_yaml`]), the bag directory layout
//! ([`bag_dir`]) and `info` summaries ([`bag_info`]).
//!
//! Payloads are CDR with the 4-byte encapsulation header ([`bag::decode`] reads one);
//! topics are declared by [`hypoid_messages::topics::TopicSpec`]s, which carry the
//! schema, type hash and QoS that rosbag2 records.
//!
//! ```
//! use hypoid_bag::bag::{decode, read, BagWriter};
//! use hypoid_bag::Compression;
//! use hypoid_messages::std_msgs::Float64;
//! use hypoid_messages::topics::TopicSpec;
//!
//! let dir = std::env::temp_dir().join(format!("hypoid_bag_doc_{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let file = dir.join("speed.mcap");
//! let topics = [TopicSpec::of::<Float64>("/hypoid_dynamics/cmd/input_speed")];
//! let mut w = BagWriter::create(&file, Compression::DEFAULT, &topics)?;
//! for k in 0..10u32 {
//!     let mut payload = vec![0, 1, 0, 0]; // CDR, little endian
//!     payload.extend(cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&Float64 { data: 100.0 + k as f64 })?);
//!     let t_ns = 1_000_000 * k as u64; // 1 ms apart
//!     w.write(0, k, t_ns, t_ns, &payload)?;
//! }
//! w.finish()?;
//!
//! let (messages, channels, damage) = read(&file, true)?; // strict: the whole file intact
//! let last: Float64 = decode(&messages[9].data)?;
//! println!(
//!     "{} messages on {:?}, last {} rad/s",
//!     messages.len(),
//!     channels.by_topic.keys().collect::<Vec<_>>(),
//!     last.data
//! );
//! assert_eq!((messages.len(), last.data, damage), (10, 109.0, None));
//!
//! let info = hypoid_bag::bag_info::info(&file)?; // from the MCAP summary section
//! println!("{} bytes, {} chunk(s), {:.3} s, topics {:?}", info.bytes, info.chunks, info.duration_s, info.topics);
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

pub mod bag;
pub mod bag_dir;
pub mod bag_info;
pub mod bag_stream;
mod compression;
pub mod metadata_yaml;
mod records;

pub use compression::Compression;
