//! REP-2016 on the wire (issue 12): every reader and writer of the node's own topics
//! announces `typehash=RIHS01_<hex>;` in its USER_DATA, as Jazzy's rmw does, with the
//! hash build.rs computed from msg/. Read by a third party: Eclipse Cyclone DDS's C API
//! (Debian's cyclonedds-dev; tests/peer/c/endpoints.c reads the DCPSPublication and
//! DCPSSubscription built-in topics — PyPI cyclonedds crashes on those readers).

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::{Command, Stdio};

use hypoid_messages::{diagnostic_msgs, geometry_msgs, hypoid_msgs, std_msgs, RosMessage};
use serde_json::Value;

fn have_cyclone_c() -> bool {
    Command::new("pkg-config").args(["--exists", "CycloneDDS"]).status().is_ok_and(|s| s.success())
}

/// Build tests/peer/c/endpoints.c against the system's Cyclone DDS, which
/// `bash .ci/setup` installs (Debian's cyclonedds-dev and pkg-config); the test
/// installs nothing itself.
fn endpoints_tool() -> PathBuf {
    assert!(
        have_cyclone_c(),
        "needs Eclipse Cyclone DDS's C library (`pkg-config --exists CycloneDDS` fails): \
         run `bash .ci/setup` first (as root on Debian it installs cyclonedds-dev and pkg-config)"
    );
    let out = common::target_dir().join("cyclone-endpoints");
    let src = common::peer_dir().join("c").join("endpoints.c");
    let flags = Command::new("pkg-config").args(["--cflags", "--libs", "CycloneDDS"]).output().expect("pkg-config");
    let flags = String::from_utf8_lossy(&flags.stdout).to_string();
    let st = Command::new("cc")
        .args(["-O1", "-Wall", "-o"])
        .arg(&out)
        .arg(&src)
        .args(flags.split_whitespace())
        .status()
        .expect("cc");
    assert!(st.success(), "building {}", src.display());
    out
}

#[test]
fn every_endpoint_announces_its_type_hash_to_cyclone() {
    let tool = endpoints_tool();
    let domain = common::free_domain();
    let mut node = Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
        .args(["node", "--ros-args", "-p", "record.enabled:=false"])
        .envs(common::node_env(domain))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("node");
    let out = Command::new(&tool)
        .args([domain.to_string(), "8".into()])
        .envs(common::cyclone_env(domain))
        .output()
        .expect("endpoints");
    let _ = node.kill();
    let _ = node.wait();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // (kind, topic) -> (type, user data)
    let mut seen: BTreeMap<(String, String), (String, Option<String>)> = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let v: Value = serde_json::from_str(line).expect("json line");
        let s = |k: &str| v[k].as_str().unwrap_or_default().to_string();
        seen.insert((s("kind"), s("topic")), (s("type"), v["user_data"].as_str().map(str::to_string)));
    }
    fn want<M: RosMessage>() -> (String, String) {
        (format!("{}::msg::dds_::{}_", M::PACKAGE, M::NAME), format!("typehash={};", M::TYPE_HASH))
    }
    let expected = [
        ("writer", "rt/hypoid_dynamics/mesh_force", want::<hypoid_msgs::MeshForce>()),
        ("writer", "rt/hypoid_dynamics/pinion_bearing_force", want::<geometry_msgs::WrenchStamped>()),
        ("writer", "rt/hypoid_dynamics/gear_bearing_force", want::<geometry_msgs::WrenchStamped>()),
        ("writer", "rt/hypoid_dynamics/transmission_error", want::<hypoid_msgs::TransmissionError>()),
        ("writer", "rt/hypoid_dynamics/waveform", want::<hypoid_msgs::DynamicsWaveform>()),
        ("writer", "rt/diagnostics", want::<diagnostic_msgs::DiagnosticArray>()),
        ("reader", "rt/hypoid_dynamics/cmd/input_speed", want::<std_msgs::Float64>()),
        ("reader", "rt/hypoid_dynamics/cmd/input_torque", want::<std_msgs::Float64>()),
    ];
    for (kind, topic, (ty, ud)) in expected {
        let got = seen.get(&(kind.to_string(), topic.to_string()));
        let Some((gty, gud)) = got else { panic!("Cyclone did not see the {kind} of {topic}: {seen:?}") };
        assert_eq!(gty, &ty, "{topic}");
        assert_eq!(gud.as_deref(), Some(ud.as_str()), "{kind} {topic}: USER_DATA");
        eprintln!("measured: {kind} {topic}: {ud}");
    }
}

#[test]
fn the_hash_is_well_formed() {
    let h = hypoid_msgs::MeshForce::TYPE_HASH;
    assert!(h.starts_with("RIHS01_") && h.len() == 71 && h[7..].chars().all(|c| c.is_ascii_hexdigit()), "{h}");
}
