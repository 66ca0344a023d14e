//! Generates the Rust message structs from the .msg files, so the .msg text is the one
//! source of truth for names, types and field order (and for the MCAP `ros2msg` schemas).
//!
//! msg/*.msg is the `hypoid_msgs` package; msg/deps/<package>/<Type>.msg holds the
//! standard definitions used (std_msgs, geometry_msgs, diagnostic_msgs, rosgraph_msgs,
//! builtin_interfaces), copied from the ROS 2 interfaces they name.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

struct Field {
    ty: String,
    array: bool,
    name: String,
}

struct Msg {
    package: String,
    name: String,
    text: String,
    fields: Vec<Field>,
    constants: Vec<(String, String, String)>,
}

fn parse(package: &str, name: &str, text: &str) -> Msg {
    let mut fields = vec![];
    let mut constants = vec![];
    for raw in text.lines() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        let ty = parts.next().unwrap_or_default().to_string();
        let rest: String = parts.collect::<Vec<_>>().join(" ");
        if let Some((n, v)) = rest.split_once('=') {
            constants.push((ty, n.trim().to_string(), v.trim().to_string()));
            continue;
        }
        let (ty, array) = match ty.strip_suffix("[]") {
            Some(t) => (t.to_string(), true),
            None => (ty, false),
        };
        let ty = if ty.contains('/') || is_primitive(&ty) { ty } else { format!("{package}/{ty}") };
        fields.push(Field { ty, array, name: rest });
    }
    Msg { package: package.into(), name: name.into(), text: text.into(), fields, constants }
}

fn is_primitive(t: &str) -> bool {
    rust_primitive(t).is_some()
}

fn rust_primitive(t: &str) -> Option<&'static str> {
    Some(match t {
        "bool" => "bool",
        "byte" | "uint8" | "char" => "u8",
        "int8" => "i8",
        "uint16" => "u16",
        "int16" => "i16",
        "uint32" => "u32",
        "int32" => "i32",
        "uint64" => "u64",
        "int64" => "i64",
        "float32" => "f32",
        "float64" => "f64",
        "string" => "String",
        _ => return None,
    })
}

fn rust_type(t: &str) -> String {
    match rust_primitive(t) {
        Some(p) => p.to_string(),
        None => {
            let (pkg, name) = t.split_once('/').unwrap_or(("", t));
            format!("super::{pkg}::{name}")
        }
    }
}

fn deps(all: &BTreeMap<String, Msg>, key: &str, out: &mut Vec<String>) {
    if let Some(m) = all.get(key) {
        for f in &m.fields {
            if !is_primitive(&f.ty) && !out.contains(&f.ty) {
                out.push(f.ty.clone());
                deps(all, &f.ty, out);
            }
        }
    }
}

fn main() {
    let root = Path::new("msg");
    println!("cargo:rerun-if-changed=msg");
    let mut all = BTreeMap::new();
    let mut load = |package: &str, dir: &Path| {
        let mut entries: Vec<_> = std::fs::read_dir(dir).map(|d| d.flatten().collect()).unwrap_or_default();
        entries.sort_by_key(|e| e.path());
        for e in entries {
            let p = e.path();
            if p.extension().and_then(|x| x.to_str()) == Some("msg") {
                let name = p.file_stem().and_then(|s| s.to_str()).unwrap_or_default().to_string();
                let text = std::fs::read_to_string(&p).unwrap_or_default();
                all.insert(format!("{package}/{name}"), parse(package, &name, &text));
            }
        }
    };
    load("hypoid_msgs", root);
    let mut pkgs: Vec<_> = std::fs::read_dir(root.join("deps")).map(|d| d.flatten().collect()).unwrap_or_default();
    pkgs.sort_by_key(|e| e.path());
    for p in pkgs {
        let name = p.file_name().to_string_lossy().to_string();
        load(&name, &p.path());
    }
    let mut by_pkg: BTreeMap<String, Vec<&Msg>> = BTreeMap::new();
    for m in all.values() {
        by_pkg.entry(m.package.clone()).or_default().push(m);
    }
    let mut out = String::new();
    for (pkg, msgs) in &by_pkg {
        let _ = writeln!(out, "pub mod {pkg} {{\n    use serde::{{Deserialize, Serialize}};");
        for m in msgs {
            let key = format!("{}/{}", m.package, m.name);
            let _ = writeln!(out, "    /// `{key}`, generated from its .msg file.");
            let _ = writeln!(out, "    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]");
            let _ = writeln!(out, "    pub struct {} {{", m.name);
            for f in &m.fields {
                let t = rust_type(&f.ty);
                let t = if f.array { format!("Vec<{t}>") } else { t };
                let _ = writeln!(out, "        pub {}: {t},", f.name);
            }
            let _ = writeln!(out, "    }}");
            let _ = writeln!(out, "    impl {} {{", m.name);
            for (ty, n, v) in &m.constants {
                let _ = writeln!(out, "        pub const {n}: {} = {v};", rust_type(ty));
            }
            let _ = writeln!(out, "    }}");
            let mut d = vec![];
            deps(&all, &key, &mut d);
            let mut schema = m.text.clone();
            for dep in &d {
                if let Some(dm) = all.get(dep) {
                    let _ = write!(schema, "\n{}\nMSG: {}\n{}", "=".repeat(80), dep, dm.text);
                }
            }
            let fields: Vec<String> = m
                .fields
                .iter()
                .map(|f| format!("({:?}, {:?})", f.name, if f.array { format!("{}[]", f.ty) } else { f.ty.clone() }))
                .collect();
            let _ = writeln!(
                out,
                "    impl ros2_client::Message for {name} {{}}\n    impl crate::ros::msgs::RosMessage for {name} {{\n        const PACKAGE: &'static str = {pkg:?};\n        const NAME: &'static str = {name:?};\n        const DEFINITION: &'static str = {text:?};\n        const SCHEMA: &'static str = {schema:?};\n        const FIELDS: &'static [(&'static str, &'static str)] = &[{fields}];\n    }}",
                name = m.name,
                pkg = m.package,
                text = m.text,
                schema = schema,
                fields = fields.join(", ")
            );
        }
        let _ = writeln!(out, "}}");
    }
    let dest = Path::new(&std::env::var("OUT_DIR").unwrap_or_else(|_| ".".into())).join("msgs.rs");
    if let Err(e) = std::fs::write(&dest, out) {
        println!("cargo:warning=cannot write {}: {e}", dest.display());
    }
}
