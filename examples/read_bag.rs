//! Read one of the recordings in bags/ with hypoid_bag (no DDS, no ROS 2 install) and
//! print what it holds: messages per topic, the parameters it was recorded with, and
//! the first and last mesh force message decoded.
//!
//! Shows: `hypoid_bag::bag_stream::scan_file` (streaming, one chunk in memory at a
//! time), `hypoid_bag::bag::decode` of a CDR payload into a `hypoid_messages` type, and
//! `hypoid_bag::bag::find_metadata` for the `hypoid_dynamics` metadata record.
//!
//! Run: `cargo run --release --example read_bag [-- path/to/file.mcap]`
//! (default: bags/sweep_1350_1550Hz_113Nm.mcap)
//!
//! Output (this build; the sample bags were made by the commands in docs/recording.md
//! with today's parameters, so the static load at 113 N·m is today's 4301 N):
//!
//! ```text
//! bags/sweep_1350_1550Hz_113Nm.mcap: 12753 messages in 3 chunks (zstd)
//!     2501  /hypoid_dynamics/cmd/input_speed  [std_msgs/msg/Float64]
//!        1  /hypoid_dynamics/cmd/input_torque  [std_msgs/msg/Float64]
//!     2500  /hypoid_dynamics/gear_bearing_force  [geometry_msgs/msg/WrenchStamped]
//!     2500  /hypoid_dynamics/mesh_force  [hypoid_msgs/msg/MeshForce]
//!     2500  /hypoid_dynamics/pinion_bearing_force  [geometry_msgs/msg/WrenchStamped]
//!     2500  /hypoid_dynamics/transmission_error  [hypoid_msgs/msg/TransmissionError]
//!      250  /hypoid_dynamics/waveform  [hypoid_msgs/msg/DynamicsWaveform]
//!        1  /tf_static  [tf2_msgs/msg/TFMessage]
//! recorded by hypoid_dynamics 0.3.0 with model "nlti", sample_rate_hz 25600.0
//! first mesh_force at 0.001 s: 5680.0 N (static 4301.2 N), mesh 1350.0 Hz, 113.0 N·m
//! last mesh_force at 2.500 s: 150.8 N (static 4301.2 N), mesh 1550.0 Hz, 113.0 N·m
//! ```

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::PathBuf;

use hypoid_bag::bag::{decode, find_metadata, PARAMS_METADATA};
use hypoid_bag::bag_stream::{scan_file, Event, ScanOptions};
use hypoid_messages::hypoid_msgs::MeshForce;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/sweep_1350_1550Hz_113Nm.mcap"));
    let mut counts: BTreeMap<String, (String, usize)> = BTreeMap::new();
    let (mut first, mut last): (Option<MeshForce>, Option<MeshForce>) = (None, None);
    let end = scan_file(&path, ScanOptions { strict: true, messages: true }, |e| {
        if let Event::Message { msg, channel } = e {
            counts.entry(msg.topic.clone()).or_insert_with(|| (channel.schema_name.clone(), 0)).1 += 1;
            if msg.schema_name == "hypoid_msgs/msg/MeshForce" {
                if let Ok(m) = decode::<MeshForce>(&msg.data) {
                    first.get_or_insert_with(|| m.clone());
                    last = Some(m);
                }
            }
        }
        ControlFlow::Continue(())
    })?;
    let shown = path.strip_prefix(env!("CARGO_MANIFEST_DIR")).unwrap_or(&path);
    println!(
        "{}: {} messages in {} chunks ({})",
        shown.display(),
        end.messages,
        end.chunks,
        end.compression.join(", ")
    );
    for (topic, (ty, n)) in &counts {
        println!("{n:>8}  {topic}  [{ty}]");
    }
    if let Some(meta) = find_metadata(&path, PARAMS_METADATA)? {
        let params = hypoid_config::map_from_json(meta.get("params").map_or("{}", |s| s.as_str()), "bag")?;
        let get = |k: &str| params.get(k).and_then(|v| serde_json::to_string(v).ok()).unwrap_or_else(|| "-".into());
        println!(
            "recorded by hypoid_dynamics {} with model {}, sample_rate_hz {}",
            meta.get("version").map_or("?", |s| s.as_str()),
            get("model"),
            get("sample_rate_hz")
        );
    }
    for (what, m) in [("first", first), ("last", last)] {
        if let Some(m) = m {
            println!(
                "{what} mesh_force at {:.3} s: {:.1} N (static {:.1} N), mesh {:.1} Hz, {:.1} N·m",
                m.header.stamp.as_secs(),
                m.force,
                m.static_force,
                m.mesh_frequency,
                m.pinion_torque
            );
        }
    }
    Ok(())
}
