//! REP-2011/REP-2016 type hashes (`RIHS01_…`) computed by build.rs from the .msg files.
//!
//! The expected values of the standard types are not ours: each is the hash rosidl
//! generated for that type, copied from a public repository named beside it, and the
//! whole set is checked again at run time against an independent implementation
//! (PyPI `rosbags`, its ROS 2 Jazzy type store).

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use hypoid_messages::{
    builtin_interfaces, diagnostic_msgs, geometry_msgs, hypoid_msgs, rosgraph_msgs, std_msgs, RosMessage,
};
use serde_json::Value;

/// (ROS 2 type name, our hash, the published hash, where it is published).
///
/// The published values are rosidl_generator_c's output (`*__description.c`:
/// `<type>__get_type_hash` returns the 32 bytes; `*__struct.h` of Iron and later has them
/// as `<type>__TYPE_HASH`), i.e. the hash rosidl_generator_type_description writes into
/// the installed `share/<pkg>/msg/<Type>.json`. The most complete public set of these
/// files found (search of public code, 2025) is a micro-ROS build for Kilted; the RIHS01
/// algorithm is the same in Jazzy and Kilted (RIHS version 01, unchanged
/// type_description_interfaces) and none of these .msg files changed its fields between
/// the two, so the hashes are the same; `jazzy_store_agrees` below checks that against
/// rosbags' Jazzy store.
fn published() -> Vec<(&'static str, &'static str, &'static str, String)> {
    const HPM: &str = "hpmicro/hpm_sdk middleware/microros/kilted/include/";
    vec![
        (
            "std_msgs/msg/Float64",
            std_msgs::Float64::TYPE_HASH,
            // 0x70, 0x5b, 0xa9, 0xc3, … 0x90, 0x18, 0x2a
            "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a",
            "std_msgs/std_msgs/msg/detail/float64__description.c",
        ),
        (
            "std_msgs/msg/Header",
            std_msgs::Header::TYPE_HASH,
            "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
            "std_msgs/std_msgs/msg/detail/header__description.c (also its EXPECTED_HASH in wrench_stamped__description.c)",
        ),
        (
            "builtin_interfaces/msg/Time",
            builtin_interfaces::Time::TYPE_HASH,
            "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
            "builtin_interfaces/builtin_interfaces/msg/detail/time__description.c (and every EXPECTED_HASH of Time)",
        ),
        (
            "geometry_msgs/msg/WrenchStamped",
            geometry_msgs::WrenchStamped::TYPE_HASH,
            "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
            "geometry_msgs/geometry_msgs/msg/detail/wrench_stamped__description.c",
        ),
        (
            "geometry_msgs/msg/Wrench",
            geometry_msgs::Wrench::TYPE_HASH,
            "RIHS01_018e8519d57c16adbe97c9fe1460ef21fec7e31bc541de3d653a35895677ce52",
            "geometry_msgs/geometry_msgs/msg/detail/wrench_stamped__description.c (Wrench EXPECTED_HASH)",
        ),
        (
            "geometry_msgs/msg/Vector3",
            geometry_msgs::Vector3::TYPE_HASH,
            "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d",
            "geometry_msgs/geometry_msgs/msg/detail/wrench_stamped__description.c (Vector3 EXPECTED_HASH)",
        ),
        (
            "diagnostic_msgs/msg/DiagnosticArray",
            diagnostic_msgs::DiagnosticArray::TYPE_HASH,
            "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
            "diagnostic_msgs/diagnostic_msgs/msg/detail/diagnostic_array__description.c",
        ),
        (
            "diagnostic_msgs/msg/DiagnosticStatus",
            diagnostic_msgs::DiagnosticStatus::TYPE_HASH,
            "RIHS01_b0e3e692ea2d54a8af2f4ef1930e81556a2db55216b771f8a7d2724ed47bf0e4",
            "diagnostic_msgs/diagnostic_msgs/msg/detail/diagnostic_array__description.c (DiagnosticStatus EXPECTED_HASH)",
        ),
        (
            "diagnostic_msgs/msg/KeyValue",
            diagnostic_msgs::KeyValue::TYPE_HASH,
            "RIHS01_d68081eaa540288c5440753baecef0c4e16e81a5f78ad68902ded5100413bb42",
            "diagnostic_msgs/diagnostic_msgs/msg/detail/diagnostic_array__description.c (KeyValue EXPECTED_HASH)",
        ),
    ]
    .into_iter()
    .map(|(t, ours, want, path)| (t, ours, want, format!("{HPM}{path}")))
    .chain([(
        "rosgraph_msgs/msg/Clock",
        rosgraph_msgs::Clock::TYPE_HASH,
        // 0x69, 0x2f, 0x7a, 0x66, … 0xc5, 0x85, 0x64; not in the hpm_sdk build (no rosgraph_msgs there)
        "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
        "micro-ROS/micro_ros_arduino src/rosgraph_msgs/msg/detail/clock__struct.h \
         (rosgraph_msgs__msg__Clock__TYPE_HASH, in the versions of that file generated for Iron or later; \
         the Humble ones carry no hash)"
            .to_string(),
    )])
    .collect()
}

#[test]
fn standard_types_match_published_hashes() {
    let mut wrong = vec![];
    for (name, ours, want, source) in published() {
        if ours != want {
            wrong.push(format!("{name}: computed {ours}, published {want} in {source}"));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// The folder of hypoid_msgs' .msg files (msg/ is the package).
fn hypoid_msg_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("msg").join("msg")
}

fn ours() -> BTreeMap<&'static str, &'static str> {
    let mut m: BTreeMap<&str, &str> = published().into_iter().map(|(t, ours, _, _)| (t, ours)).collect();
    m.insert("hypoid_msgs/msg/MeshForce", hypoid_msgs::MeshForce::TYPE_HASH);
    m.insert("hypoid_msgs/msg/TransmissionError", hypoid_msgs::TransmissionError::TYPE_HASH);
    m.insert("hypoid_msgs/msg/DynamicsWaveform", hypoid_msgs::DynamicsWaveform::TYPE_HASH);
    m.insert("hypoid_msgs/msg/SensorWaveform", hypoid_msgs::SensorWaveform::TYPE_HASH);
    m.insert("hypoid_msgs/msg/SensorLevels", hypoid_msgs::SensorLevels::TYPE_HASH);
    // /tf_static's types (not in published(): checked against rosbags' Jazzy store only).
    m.insert("tf2_msgs/msg/TFMessage", hypoid_messages::tf2_msgs::TFMessage::TYPE_HASH);
    m.insert("geometry_msgs/msg/TransformStamped", hypoid_messages::geometry_msgs::TransformStamped::TYPE_HASH);
    m.insert("geometry_msgs/msg/Transform", hypoid_messages::geometry_msgs::Transform::TYPE_HASH);
    m.insert("geometry_msgs/msg/Quaternion", hypoid_messages::geometry_msgs::Quaternion::TYPE_HASH);
    m
}

/// rosbags (PyPI, its own REP-2016 code) hashes the standard types from its ROS 2 Jazzy
/// store and our types from our .msg files; all must agree with build.rs. Prints
/// the hypoid_msgs hashes (`--nocapture`).
#[test]
fn jazzy_store_agrees() {
    let out = Command::new(common::python())
        .arg(common::peer_dir().join("type_hash.py"))
        .arg(hypoid_msg_dir())
        .env("PYTHONPYCACHEPREFIX", common::target_dir().join("pycache"))
        .output()
        .expect("run type_hash.py");
    assert!(out.status.success(), "type_hash.py failed: {}", String::from_utf8_lossy(&out.stderr));
    let theirs: BTreeMap<String, String> = serde_json::from_slice(&out.stdout).expect("type_hash.py prints JSON");
    let ours = ours();
    let names: Vec<&str> = theirs.keys().map(String::as_str).collect();
    assert_eq!(names, ours.keys().copied().collect::<Vec<_>>(), "types hashed by rosbags");
    for (name, hash) in &ours {
        assert_eq!(theirs[*name], *hash, "{name}: rosbags (Jazzy store) vs build.rs");
        if name.starts_with("hypoid_msgs/") {
            println!("{name} {hash}");
        }
    }
}

fn description(json: &str) -> Value {
    serde_json::from_str(json).unwrap_or_else(|e| panic!("TYPE_DESCRIPTION is not JSON ({e}): {json}"))
}

fn field_type_ids(v: &Value) -> Vec<(String, u64)> {
    v["fields"]
        .as_array()
        .map(|fs| {
            fs.iter()
                .map(|f| (f["name"].as_str().unwrap_or("?").to_string(), f["type"]["type_id"].as_u64().unwrap_or(999)))
                .collect()
        })
        .unwrap_or_default()
}

/// The hashed text is rosidl's: Python json.dumps separators, keys in rosidl's order,
/// no default_value, constants not described, referenced types sorted by name.
#[test]
fn description_is_rosidl_canonical_form() {
    // The form of ros2-client 0.12.1's published std_msgs/msg/String text
    // (zenoh_backend/type_description.rs), with Float64's one field.
    assert_eq!(
        std_msgs::Float64::TYPE_DESCRIPTION,
        "{\"type_description\": {\"type_name\": \"std_msgs/msg/Float64\", \"fields\": [{\"name\": \"data\", \
         \"type\": {\"type_id\": 11, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"\"}}]}, \
         \"referenced_type_descriptions\": []}"
    );
    let mf = description(hypoid_msgs::MeshForce::TYPE_DESCRIPTION);
    assert_eq!(mf["type_description"]["type_name"], "hypoid_msgs/msg/MeshForce");
    let refs: Vec<&str> = mf["referenced_type_descriptions"]
        .as_array()
        .map(|a| a.iter().filter_map(|r| r["type_name"].as_str()).collect())
        .unwrap_or_default();
    assert_eq!(refs, ["builtin_interfaces/msg/Time", "std_msgs/msg/Header"]);
    let ids = field_type_ids(&mf["type_description"]);
    assert_eq!(ids.first(), Some(&("header".to_string(), 1)));
    assert!(ids.contains(&("contact".to_string(), 3)), "uint8 is FIELD_TYPE_UINT8: {ids:?}");
    assert_eq!(ids.len(), hypoid_msgs::MeshForce::FIELDS.len(), "constants are no fields: {ids:?}");
    for t in [hypoid_msgs::MeshForce::TYPE_DESCRIPTION, diagnostic_msgs::DiagnosticArray::TYPE_DESCRIPTION] {
        assert!(!t.contains("DRIVE_SIDE") && !t.contains("STALE"), "constants are not hashed: {t}");
        assert!(!t.contains("default_value"), "default values are not hashed: {t}");
    }
    let wf = description(hypoid_msgs::DynamicsWaveform::TYPE_DESCRIPTION);
    let ids = field_type_ids(&wf["type_description"]);
    assert!(ids.contains(&("mesh_force".to_string(), 11 + 144)), "float64[]: {ids:?}");
    assert!(ids.contains(&("contact".to_string(), 3 + 144)), "uint8[]: {ids:?}");
    let da = description(diagnostic_msgs::DiagnosticArray::TYPE_DESCRIPTION);
    let status = da["referenced_type_descriptions"]
        .as_array()
        .and_then(|a| a.iter().find(|r| r["type_name"] == "diagnostic_msgs/msg/DiagnosticStatus"))
        .expect("DiagnosticStatus referenced");
    assert_eq!(field_type_ids(status)[0], ("level".to_string(), 16), "a .msg byte is IDL octet, FIELD_TYPE_BYTE");
    let st = &da["type_description"]["fields"][1]["type"];
    assert_eq!(
        (st["type_id"].as_u64(), st["nested_type_name"].as_str()),
        (Some(145), Some("diagnostic_msgs/msg/DiagnosticStatus"))
    );
}

/// docs/node.md's RIHS01 table lists every type on the node's topics with its hash, and
/// no other.
#[test]
fn the_docs_hash_table_is_the_topic_tables() {
    use hypoid_messages::topics::{topic_table, Qos};
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/node.md")).expect("docs");
    let docs: BTreeMap<String, String> = text
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with("| ") && l.contains("`RIHS01_"))
        .filter_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            Some((cells.get(1)?.to_string(), cells.get(2)?.trim_matches('`').to_string()))
        })
        .collect();
    let node: BTreeMap<String, String> = topic_table(|n| n.to_string(), &["s".into()], Qos::RELIABLE)
        .into_iter()
        .map(|t| (t.schema_name, t.type_hash))
        .collect();
    assert_eq!(docs, node, "docs/node.md's RIHS01 table vs the node's topic types");
}
