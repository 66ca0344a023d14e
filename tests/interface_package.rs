//! msg/ is the ament interface package hypoid_msgs (issue 12): package.xml valid as format
//! 3 for PyPI catkin_pkg, and CMakeLists.txt's rosidl_generate_interfaces listing exactly
//! the .msg files in msg/msg/ and, as DEPENDENCIES, exactly the packages they use.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn package_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("msg")
}

/// The package's .msg files, as CMake names them (`msg/X.msg`).
fn msg_files() -> BTreeSet<String> {
    let dir = package_dir().join("msg");
    std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".msg"))
        .map(|n| format!("msg/{n}"))
        .collect()
}

/// The packages other than hypoid_msgs whose types the .msg files name (`pkg/Type`).
fn used_packages() -> BTreeSet<String> {
    let mut used = BTreeSet::new();
    for f in msg_files() {
        let path = package_dir().join(&f);
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        for line in text.lines() {
            let line = line.split('#').next().unwrap_or("").trim();
            let ty = line.split_whitespace().next().unwrap_or("");
            if let Some((pkg, _)) = ty.split_once('/') {
                if pkg != "hypoid_msgs" {
                    used.insert(pkg.to_string());
                }
            }
        }
    }
    used
}

/// CMake source with comments removed.
fn cmake() -> String {
    let path = package_dir().join("CMakeLists.txt");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines().map(|l| l.split('#').next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

/// The arguments of the one `name(...)` call in `src` (whitespace-separated, quotes removed).
fn call_args(src: &str, name: &str) -> Vec<String> {
    let calls: Vec<&str> = src.match_indices(&format!("{name}(")).map(|(i, _)| &src[i + name.len() + 1..]).collect();
    assert_eq!(calls.len(), 1, "CMakeLists.txt must call {name}() once");
    let body = calls[0].split(')').next().unwrap_or("");
    body.split_whitespace().map(|a| a.trim_matches('"').to_string()).collect()
}

#[test]
fn rosidl_generate_interfaces_lists_every_msg_and_its_dependencies() {
    let src = cmake();
    assert!(src.contains("project(hypoid_msgs)"), "project name");
    let args = call_args(&src, "rosidl_generate_interfaces");
    assert_eq!(args.first().map(String::as_str), Some("${PROJECT_NAME}"));
    let split = args.iter().position(|a| a == "DEPENDENCIES").unwrap_or(args.len());
    let listed: BTreeSet<String> = args[1..split].iter().cloned().collect();
    assert_eq!(listed.len(), split - 1, "a .msg listed twice: {args:?}");
    assert_eq!(listed, msg_files(), "rosidl_generate_interfaces() must list exactly the files in msg/msg/");
    let deps: BTreeSet<String> = args[(split + 1).min(args.len())..].iter().cloned().collect();
    let used = used_packages();
    assert!(!used.is_empty(), "the .msg files use std_msgs/Header");
    assert_eq!(deps, used, "DEPENDENCIES must be the packages the .msg files use");
    let found: BTreeSet<String> = src
        .match_indices("find_package(")
        .filter_map(|(i, _)| src[i + 13..].split_whitespace().next().map(str::to_string))
        .collect();
    for d in used.iter().map(String::as_str).chain(["ament_cmake", "rosidl_default_generators"]) {
        assert!(found.contains(d), "find_package({d} REQUIRED) missing: {found:?}");
    }
    assert!(src.contains("ament_package()"), "ament_package() call");
}

#[test]
fn package_xml_is_valid_format_3_for_catkin_pkg() {
    let out = Command::new(common::python())
        .arg(common::peer_dir().join("package_xml.py"))
        .arg(package_dir())
        .env("PYTHONPYCACHEPREFIX", common::target_dir().join("pycache"))
        .output()
        .expect("run package_xml.py");
    assert!(out.status.success(), "catkin_pkg rejects msg/package.xml:\n{}", String::from_utf8_lossy(&out.stderr));
    let p: Value = serde_json::from_slice(&out.stdout).expect("package_xml.py prints JSON");
    let names = |k: &str| -> BTreeSet<String> {
        p[k].as_array().map(|a| a.iter().filter_map(|v| v.as_str().map(str::to_string)).collect()).unwrap_or_default()
    };
    let set = |v: &[&str]| -> BTreeSet<String> { v.iter().map(|s| s.to_string()).collect() };
    assert_eq!(p["warnings"], Value::Array(vec![]), "catkin_pkg warnings");
    assert_eq!(p["format"], 3);
    assert_eq!(p["name"], "hypoid_msgs");
    assert_eq!(p["version"], env!("CARGO_PKG_VERSION"), "package.xml version follows Cargo.toml");
    assert_eq!(names("licenses"), set(&[env!("CARGO_PKG_LICENSE")]), "license as in Cargo.toml");
    assert_eq!(p["build_type"], "ament_cmake");
    assert_eq!(names("buildtool_depends"), set(&["ament_cmake", "rosidl_default_generators"]));
    assert_eq!(names("member_of_groups"), set(&["rosidl_interface_packages"]));
    let used = used_packages();
    assert_eq!(names("build_depends"), used, "<depend> on exactly the packages the .msg files use");
    assert_eq!(names("build_export_depends"), used);
    let mut exec = used.clone();
    exec.insert("rosidl_default_runtime".to_string());
    assert_eq!(names("exec_depends"), exec);
}
