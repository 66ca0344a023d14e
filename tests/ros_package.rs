//! The repository root is the ROS 2 package `hypoid_dynamics` (ament_cargo): package.xml
//! valid as format 3 for PyPI catkin_pkg, the folders cargo-ament-build installs to
//! share/, and launch files that check against launch_xml/launch_ros's vocabulary and
//! start the node as launch_ros would (tests/peer/launch_xml.py; no ROS install here).

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn python(script: &str) -> Command {
    let mut c = Command::new(common::python());
    c.arg(common::peer_dir().join(script)).env("PYTHONPYCACHEPREFIX", common::target_dir().join("pycache"));
    c
}

fn strings(v: &Value) -> BTreeSet<String> {
    v.as_array().map(|a| a.iter().filter_map(|x| x.as_str().map(str::to_string)).collect()).unwrap_or_default()
}

#[test]
fn package_xml_is_an_ament_cargo_package_of_this_crate() {
    let out = python("package_xml.py").arg(root()).output().expect("run package_xml.py");
    assert!(out.status.success(), "catkin_pkg rejects package.xml:\n{}", String::from_utf8_lossy(&out.stderr));
    let p: Value = serde_json::from_slice(&out.stdout).expect("package_xml.py prints JSON");
    assert_eq!(p["warnings"], Value::Array(vec![]), "catkin_pkg warnings");
    assert_eq!(p["format"], 3);
    // cargo-ament-build names the package, its ament index entry and lib/<name>/ after
    // the Cargo package: the two names must be one.
    assert_eq!(p["name"], env!("CARGO_PKG_NAME"));
    assert_eq!(p["version"], env!("CARGO_PKG_VERSION"), "package.xml version follows Cargo.toml");
    assert_eq!(strings(&p["licenses"]), BTreeSet::from([env!("CARGO_PKG_LICENSE").to_string()]));
    assert_eq!(p["build_type"], "ament_cargo");
    let exec = strings(&p["exec_depends"]);
    for dep in ["hypoid_msgs", "launch_ros", "launch_xml", "ros2bag"] {
        assert!(exec.contains(dep), "exec_depend {dep} missing: {exec:?}");
    }
}

/// `[package.metadata.ros] install_to_share` names folders that exist, among them the
/// launch files and the config they read.
#[test]
fn the_installed_share_folders_exist() {
    let text = std::fs::read_to_string(root().join("Cargo.toml")).expect("Cargo.toml");
    let line = text
        .lines()
        .skip_while(|l| l.trim() != "[package.metadata.ros]")
        .find(|l| l.trim_start().starts_with("install_to_share"))
        .expect("[package.metadata.ros] install_to_share in Cargo.toml");
    let dirs: BTreeSet<&str> = line.split('"').skip(1).step_by(2).collect();
    assert_eq!(dirs, BTreeSet::from(["launch", "config"]));
    for d in dirs {
        assert!(root().join(d).is_dir(), "{d}/ is installed to share/ but does not exist");
    }
}

fn launch_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join("launch"))
        .expect("launch/")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.to_string_lossy().ends_with(".launch.xml"))
        .collect();
    v.sort();
    v
}

/// What tests/peer/launch_xml.py says of a launch file, with `name:=value` arguments.
fn check_launch(file: &Path, args: &[&str]) -> Value {
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("launch_{}", file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()));
    std::fs::create_dir_all(&tmp).expect("tmp dir");
    let out = python("launch_xml.py")
        .arg(env!("CARGO_PKG_NAME"))
        .arg(root())
        .arg(&tmp)
        .arg(file)
        .args(args)
        .output()
        .expect("run launch_xml.py");
    let v: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("launch_xml.py: {e}\n{}", String::from_utf8_lossy(&out.stderr)));
    assert!(out.status.success() && v["ok"] == true, "{}: {}", file.display(), v["errors"]);
    v
}

/// Start the node as launch_ros would from the argv the launch file gives, let it run,
/// SIGINT it: its exit status and log.
fn run_node(argv: &[String], domain: u32) -> (Option<i32>, String) {
    let args: Vec<&str> = argv.iter().map(String::as_str).collect();
    let node = common::NodeProcess::spawn(domain, &args);
    std::thread::sleep(Duration::from_millis(2000));
    node.stop()
}

/// Every launch file checks, names this package's executable, and the node starts from
/// the command line launch_ros would give it, with the launch arguments honoured.
#[test]
fn the_launch_files_start_the_node_as_launch_ros_would() {
    let files = launch_files();
    let names: Vec<String> =
        files.iter().filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned())).collect();
    assert_eq!(names, ["hypoid_dynamics.launch.xml", "replay_sim_time.launch.xml"]);
    let cases: [(&str, &[&str], &[&str]); 2] = [
        (
            "hypoid_dynamics.launch.xml",
            &["namespace:=/bench", "model:=nltv", "log_level:=info"],
            &["node /bench/hypoid_dynamics on ROS_DOMAIN_ID", "model nltv"],
        ),
        ("replay_sim_time.launch.xml", &["bag:=/nonexistent/bag"], &["use_sim_time: no /clock received"]),
    ];
    for (name, args, expect) in cases {
        let v = check_launch(&root().join("launch").join(name), args);
        let nodes = v["nodes"].as_array().cloned().unwrap_or_default();
        assert_eq!(nodes.len(), 1, "{name}: one node");
        assert_eq!(nodes[0]["pkg"], env!("CARGO_PKG_NAME"), "{name}");
        let exe =
            Path::new(env!("CARGO_BIN_EXE_hypoid_dynamics")).file_name().map(|n| n.to_string_lossy().into_owned());
        assert_eq!(nodes[0]["exec"].as_str(), exe.as_deref(), "{name}: the executable cargo-ament-build installs");
        let argv: Vec<String> = nodes[0]["argv"]
            .as_array()
            .map(|a| a.iter().filter_map(|x| x.as_str().map(str::to_string)).collect())
            .unwrap_or_default();
        let (code, log) = run_node(&argv, common::free_domain());
        assert_eq!(code, Some(0), "{name}: {argv:?}\n{log}");
        for e in expect {
            assert!(log.contains(e), "{name}: `{e}` not in the node's log:\n{log}");
        }
    }
}

/// A file with a typo in a tag, an attribute or a `$(var)` fails the check, naming it.
#[test]
fn the_launch_check_refuses_what_launch_would_refuse() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("launch_bad");
    std::fs::create_dir_all(&dir).expect("tmp");
    for (bad, needle) in [
        ("<launch><nod pkg=\"hypoid_dynamics\" exec=\"hypoid_dynamics\"/></launch>", "<nod>: unknown tag"),
        ("<launch><node pkg=\"hypoid_dynamics\" exe=\"hypoid_dynamics\"/></launch>", "unknown attributes ['exe']"),
        ("<launch><node pkg=\"hypoid_dynamics\" exec=\"hypoid_dynamics\" name=\"$(var nme)\"/></launch>", "$(var nme)"),
        ("<launch><arg name=\"bag\"/></launch>", "arg `bag` has no default"),
    ] {
        let f = dir.join("bad.launch.xml");
        std::fs::write(&f, bad).expect("write");
        let out =
            python("launch_xml.py").arg(env!("CARGO_PKG_NAME")).arg(root()).arg(&dir).arg(&f).output().expect("run");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(!out.status.success() && text.contains(needle), "{bad}: {text}");
    }
}

/// config/foxglove_layout.json (installed with config/) plots and shows only what the
/// node publishes: every topic it names is in the node's topic table (or is /rosout),
/// and its 3D panel follows one of the node's frames.
#[test]
fn the_foxglove_layout_names_the_nodes_topics_and_frames() {
    let text = std::fs::read_to_string(root().join("config/foxglove_layout.json")).expect("layout");
    let v: Value = serde_json::from_str(&text).expect("the layout is JSON");
    let table = hypoid_messages::topics::topic_table(
        |n| n.replace("~/", "/hypoid_dynamics/"),
        &[],
        hypoid_messages::topics::Qos::RELIABLE,
    );
    let topics: BTreeSet<String> = table.iter().map(|t| t.topic.clone()).chain(["/rosout".to_string()]).collect();
    let mut named = vec![];
    fn walk(v: &Value, key: &str, out: &mut Vec<(String, String)>) {
        match v {
            Value::Object(m) => m.iter().for_each(|(k, x)| {
                if k.starts_with('/') {
                    out.push(("topic".into(), k.clone()));
                }
                walk(x, k, out)
            }),
            Value::Array(a) => a.iter().for_each(|x| walk(x, key, out)),
            Value::String(s) if key == "value" || key == "topicToRender" => out.push(("topic".into(), s.clone())),
            Value::String(s) if key == "followTf" => out.push(("frame".into(), s.clone())),
            _ => {}
        }
    }
    walk(&v, "", &mut named);
    assert!(named.len() >= 8, "{named:?}");
    let frames = hypoid_node::frames::Frames::new("/hypoid_dynamics", None);
    for (kind, name) in named {
        if kind == "frame" {
            assert!([&frames.gear_set, &frames.mesh, &frames.pinion_bearing].contains(&&name), "frame {name}");
        } else {
            let topic = name.split('.').next().unwrap_or("");
            assert!(topics.contains(topic), "the layout names {topic}, which the node does not publish");
        }
    }
    for panel in ["Plot!meshforce", "3D!gearset", "DiagnosticSummary!diag", "RosOut!log"] {
        assert!(v["configById"].get(panel).is_some(), "{panel}");
    }
}
