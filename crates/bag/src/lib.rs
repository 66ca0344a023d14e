//! rosbag2 bag directories on the mcap crate alone (no DDS): MCAP writing
//! ([`bag::BagWriter`]), strict and lenient streaming reading ([`bag_stream`]),
//! `metadata.yaml` version 9 ([`metadata_yaml`]), the bag directory layout
//! ([`bag_dir`]) and `info` summaries ([`bag_info`]).

pub mod bag;
pub mod bag_dir;
pub mod bag_info;
pub mod bag_stream;
mod compression;
pub mod metadata_yaml;

pub use compression::Compression;
