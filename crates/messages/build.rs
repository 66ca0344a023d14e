//! Generates the Rust message structs from the .msg files, so the .msg text is the one
//! source of truth for names, types and field order (and for the MCAP `ros2msg` schemas).
//!
//! msg/ is the ament interface package `hypoid_msgs` (msg/package.xml, msg/CMakeLists.txt,
//! its messages in msg/msg/*.msg); msg/deps/<package>/<Type>.msg holds the standard
//! definitions used (std_msgs, geometry_msgs, diagnostic_msgs, rosgraph_msgs,
//! builtin_interfaces), copied from the ROS 2 interfaces they name, for build.rs only
//! (not listed in CMakeLists.txt, no package.xml: colcon and rosidl never see them).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// How a field holds its base type (rosidl's AbstractNestedType kinds).
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Single,
    /// `T[]`
    Unbounded,
    /// `T[N]`
    Array(u64),
    /// `T[<=N]`
    Bounded(u64),
}

struct Field {
    /// Base type: a primitive name or `pkg/Type` (ROS 1 style, as in the .msg file).
    ty: String,
    /// `string<=N` / `wstring<=N`: N.
    string_bound: Option<u64>,
    kind: Kind,
    array: bool,
    name: String,
    /// The .msg comment that documents it: its trailing comment, else the comment lines
    /// just above it.
    doc: String,
    /// Its default value (`float64 w 1`): numeric scalars only. Not part of the type hash.
    default: Option<String>,
}

struct Msg {
    package: String,
    name: String,
    text: String,
    fields: Vec<Field>,
    constants: Vec<(String, String, String)>,
}

/// The comment lines above a field (`pending`) or its trailing comment, as one doc text.
fn field_doc(raw: &str, pending: &mut Vec<String>) -> String {
    let trailing = raw.split_once('#').map(|(_, c)| c.trim().to_string()).filter(|c| !c.is_empty());
    let above = std::mem::take(pending).join(" ");
    trailing.unwrap_or(above)
}

fn parse_bound(what: &str, n: &str, file: &str) -> u64 {
    n.trim().parse().unwrap_or_else(|_| panic!("{file}: bad bound {n:?} in {what:?}"))
}

fn parse(package: &str, name: &str, text: &str) -> Msg {
    let file = format!("{package}/{name}.msg");
    let mut fields = vec![];
    let mut constants = vec![];
    let mut pending: Vec<String> = vec![];
    for raw in text.lines() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            match raw.trim().strip_prefix('#') {
                Some(c) => pending.push(c.trim().to_string()),
                None => pending.clear(),
            }
            continue;
        }
        let doc = field_doc(raw, &mut pending);
        let mut parts = line.split_whitespace();
        let spec = parts.next().unwrap_or_default().to_string();
        let rest: String = parts.collect::<Vec<_>>().join(" ");
        if let Some((n, v)) = rest.split_once('=') {
            let _ = doc;
            constants.push((spec, n.trim().to_string(), v.trim().to_string()));
            continue;
        }
        let mut words = rest.split_whitespace();
        let fname = words.next().unwrap_or_else(|| panic!("{file}: field without a name: {line:?}")).to_string();
        // rosidl keeps a default value out of the hash; the generated Rust Default
        // carries it (numeric scalars only: refuse the rest rather than mislead).
        let default = words.next().map(str::to_string);
        if words.next().is_some() || default.as_ref().is_some_and(|d| d.parse::<f64>().is_err()) {
            panic!("{file}: only numeric default values are supported by build.rs: {line:?}");
        }
        let (base, kind) = match spec.find('[') {
            None => (spec.clone(), Kind::Single),
            Some(i) => {
                let inner =
                    spec[i + 1..].strip_suffix(']').unwrap_or_else(|| panic!("{file}: malformed array type {spec:?}"));
                let kind = if inner.is_empty() {
                    Kind::Unbounded
                } else if let Some(n) = inner.strip_prefix("<=") {
                    Kind::Bounded(parse_bound(&spec, n, &file))
                } else {
                    Kind::Array(parse_bound(&spec, inner, &file))
                };
                (spec[..i].to_string(), kind)
            }
        };
        let (base, string_bound) = match base.split_once("<=") {
            Some((s, n)) if s == "string" || s == "wstring" => (s.to_string(), Some(parse_bound(&spec, n, &file))),
            Some(_) => panic!("{file}: only strings take an upper bound (`string<=N`): {spec:?}"),
            None => (base, None),
        };
        let ty = if base.contains('/') || is_primitive(&base) || base == "wstring" {
            base
        } else {
            format!("{package}/{base}")
        };
        if default.is_some() && (kind != Kind::Single || !is_primitive(&ty) || ty == "string" || ty == "bool") {
            panic!("{file}: only numeric scalar fields take a default value in build.rs: {line:?}");
        }
        fields.push(Field { ty, string_bound, kind, array: kind == Kind::Unbounded, name: fname, doc, default });
    }
    Msg { package: package.into(), name: name.into(), text: text.into(), fields, constants }
}

// ------------------------------------------------------------------ REP-2016 type hash
//
// rosidl_generator_type_description (Jazzy) builds, for every interface, a
// type_description_interfaces/msg/TypeDescription: the type's IndividualTypeDescription
// (type_name `pkg/msg/Type`, its *members* in order: constants are not members and are
// not described) plus the IndividualTypeDescriptions of every type it references,
// directly or not, sorted by type_name. calculate_type_hash drops each field's
// default_value and hashes the UTF-8 of
// `json.dumps(d, ensure_ascii=True, indent=None, separators=(', ', ': '), sort_keys=False)`
// with SHA-256: `RIHS01_<hex>`. Keys in insertion order: type_description,
// referenced_type_descriptions; type_name, fields; name, type; type_id, capacity,
// string_capacity, nested_type_name.

/// type_description_interfaces/msg/FieldType id of a .msg base type. A .msg `char` is
/// IDL `uint8` and a .msg `byte` is IDL `octet` (rosidl_adapter's mapping), so they hash
/// as UINT8 (3) and BYTE (16).
fn field_type_id(f: &Field) -> u64 {
    let base = match (f.ty.as_str(), f.string_bound) {
        ("string", Some(_)) => 21, // FIELD_TYPE_BOUNDED_STRING
        ("wstring", Some(_)) => 22,
        ("int8", _) => 2,
        ("uint8" | "char", _) => 3,
        ("int16", _) => 4,
        ("uint16", _) => 5,
        ("int32", _) => 6,
        ("uint32", _) => 7,
        ("int64", _) => 8,
        ("uint64", _) => 9,
        ("float32", _) => 10,
        ("float64", _) => 11,
        ("bool", _) => 15,
        ("byte", _) => 16,
        ("string", _) => 17,
        ("wstring", _) => 18,
        _ => 1, // FIELD_TYPE_NESTED_TYPE
    };
    base + match f.kind {
        Kind::Single => 0,
        Kind::Array(_) => 48,
        Kind::Bounded(_) => 96,
        Kind::Unbounded => 144,
    }
}

/// `pkg/Type` (or `pkg/msg/Type`) to the ROS 2 type name `pkg/msg/Type`.
fn ros2_name(t: &str) -> String {
    let mut parts = t.split('/');
    match (parts.next(), parts.next(), parts.next()) {
        (Some(p), Some(n), None) => format!("{p}/msg/{n}"),
        _ => t.to_string(),
    }
}

/// Python `json.dumps(s, ensure_ascii=True)`.
fn json_str(s: &str, out: &mut String) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '\u{08}' => out.push_str("\\b"),
            '\u{0c}' => out.push_str("\\f"),
            c if c.is_ascii() && (c as u32) >= 0x20 => out.push(c),
            c => {
                let mut buf = [0u16; 2];
                for u in c.encode_utf16(&mut buf) {
                    let _ = write!(out, "\\u{u:04x}");
                }
            }
        }
    }
    out.push('"');
}

/// One IndividualTypeDescription, default values excluded.
fn individual_json(m: &Msg, out: &mut String) {
    out.push_str("{\"type_name\": ");
    json_str(&ros2_name(&format!("{}/{}", m.package, m.name)), out);
    out.push_str(", \"fields\": [");
    if m.fields.is_empty() {
        // rosidl_parser gives an empty message this one member.
        out.push_str("{\"name\": \"structure_needs_at_least_one_member\", \"type\": {\"type_id\": 3, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"\"}}");
    }
    for (i, f) in m.fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let capacity = match f.kind {
            Kind::Array(n) | Kind::Bounded(n) => n,
            _ => 0,
        };
        let nested = if field_type_id(f) % 48 == 1 { ros2_name(&f.ty) } else { String::new() };
        out.push_str("{\"name\": ");
        json_str(&f.name, out);
        let _ = write!(
            out,
            ", \"type\": {{\"type_id\": {}, \"capacity\": {capacity}, \"string_capacity\": {}, \"nested_type_name\": ",
            field_type_id(f),
            f.string_bound.unwrap_or(0)
        );
        json_str(&nested, out);
        out.push_str("}}");
    }
    out.push_str("]}");
}

/// The hashed representation of a full TypeDescription and its `RIHS01_` hash.
fn type_hash(all: &BTreeMap<String, Msg>, key: &str, deps: &[String]) -> (String, String) {
    use sha2::{Digest, Sha256};
    let mut refs: Vec<&Msg> = deps.iter().filter_map(|d| all.get(d)).collect();
    refs.sort_by_key(|m| ros2_name(&format!("{}/{}", m.package, m.name)));
    let mut json = String::from("{\"type_description\": ");
    individual_json(&all[key], &mut json);
    json.push_str(", \"referenced_type_descriptions\": [");
    for (i, m) in refs.iter().enumerate() {
        if i > 0 {
            json.push_str(", ");
        }
        individual_json(m, &mut json);
    }
    json.push_str("]}");
    let mut hash = String::from("RIHS01_");
    for b in Sha256::digest(json.as_bytes()) {
        let _ = write!(hash, "{b:02x}");
    }
    (json, hash)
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
    // msg/ is the ament package at the workspace root (colcon finds it there).
    let root = Path::new("../../msg");
    println!("cargo:rerun-if-changed=../../msg");
    let mut all = BTreeMap::new();
    let mut load = |package: &str, dir: &Path| {
        let mut entries: Vec<_> = std::fs::read_dir(dir).map(|d| d.flatten().collect()).unwrap_or_default();
        entries.sort_by_key(|e| e.path());
        for e in entries {
            let p = e.path();
            if p.extension().and_then(|x| x.to_str()) == Some("msg") {
                let name = p.file_stem().and_then(|s| s.to_str()).unwrap_or_default().to_string();
                let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display()));
                all.insert(format!("{package}/{name}"), parse(package, &name, &text));
            }
        }
    };
    load("hypoid_msgs", &root.join("msg"));
    let mut pkgs: Vec<_> = std::fs::read_dir(root.join("deps")).map(|d| d.flatten().collect()).unwrap_or_default();
    pkgs.sort_by_key(|e| e.path());
    for p in pkgs {
        let name = p.file_name().to_string_lossy().to_string();
        load(&name, &p.path());
    }
    for m in all.values() {
        for f in &m.fields {
            if !is_primitive(&f.ty) && f.ty != "wstring" && !all.contains_key(&f.ty) {
                panic!("{}/{}.msg: field {} has type {}, which has no .msg file here", m.package, m.name, f.name, f.ty);
            }
            if f.kind != Kind::Single && f.kind != Kind::Unbounded || f.string_bound.is_some() || f.ty == "wstring" {
                panic!(
                    "{}/{}.msg: field {}: fixed arrays, bounded sequences, bounded strings and wstring are hashed \
                     but build.rs generates no Rust type for them yet",
                    m.package, m.name, f.name
                );
            }
        }
    }
    let mut by_pkg: BTreeMap<String, Vec<&Msg>> = BTreeMap::new();
    for m in all.values() {
        by_pkg.entry(m.package.clone()).or_default().push(m);
    }
    let mut out = String::new();
    for (pkg, msgs) in &by_pkg {
        let _ = writeln!(
            out,
            "/// The `{pkg}` message types.\npub mod {pkg} {{\n    use serde::{{Deserialize, Serialize}};"
        );
        for m in msgs {
            let key = format!("{}/{}", m.package, m.name);
            let _ = writeln!(out, "    /// `{key}`, generated from its .msg file.");
            let defaults = m.fields.iter().any(|f| f.default.is_some());
            let derive = if defaults { "Debug, Clone, PartialEq" } else { "Debug, Clone, Default, PartialEq" };
            let _ = writeln!(out, "    #[derive({derive}, Serialize, Deserialize)]");
            let _ = writeln!(out, "    pub struct {} {{", m.name);
            for f in &m.fields {
                let t = rust_type(&f.ty);
                let t = if f.array { format!("Vec<{t}>") } else { t };
                // The .msg text is plain text: escape what rustdoc would read as HTML or links.
                let doc = if f.doc.is_empty() {
                    format!("`{}` ({}).", f.name, f.ty)
                } else {
                    f.doc.replace('<', "\\<").replace('[', "\\[").replace(']', "\\]")
                };
                let _ = writeln!(out, "        /// {doc}\n        pub {}: {t},", f.name);
            }
            let _ = writeln!(out, "    }}");
            if defaults {
                let init: Vec<String> = m
                    .fields
                    .iter()
                    .map(|f| match &f.default {
                        Some(v) => format!("{}: {v}_{}", f.name, rust_type(&f.ty)),
                        None => format!("{}: Default::default()", f.name),
                    })
                    .collect();
                let _ = writeln!(
                    out,
                    "    impl Default for {name} {{\n        /// The .msg file's default values.\n        fn default() -> Self {{\n            {name} {{ {init} }}\n        }}\n    }}",
                    name = m.name,
                    init = init.join(", ")
                );
            }
            let _ = writeln!(out, "    impl {} {{", m.name);
            for (ty, n, v) in &m.constants {
                let _ = writeln!(
                    out,
                    "        /// The .msg constant `{n}`.\n        pub const {n}: {} = {v};",
                    rust_type(ty)
                );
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
            let (description, hash) = type_hash(&all, &key, &d);
            let fields: Vec<String> = m
                .fields
                .iter()
                .map(|f| format!("({:?}, {:?})", f.name, if f.array { format!("{}[]", f.ty) } else { f.ty.clone() }))
                .collect();
            let _ = writeln!(
                out,
                "    #[cfg(feature = \"dds\")]\n    impl ros2_client::Message for {name} {{}}\n    impl crate::RosMessage for {name} {{\n        const PACKAGE: &'static str = {pkg:?};\n        const NAME: &'static str = {name:?};\n        const DEFINITION: &'static str = {text:?};\n        const SCHEMA: &'static str = {schema:?};\n        const FIELDS: &'static [(&'static str, &'static str)] = &[{fields}];\n        const TYPE_DESCRIPTION: &'static str = {description:?};\n        const TYPE_HASH: &'static str = {hash:?};\n    }}",
                name = m.name,
                pkg = m.package,
                text = m.text,
                schema = schema,
                fields = fields.join(", "),
            );
        }
        let _ = writeln!(out, "}}");
    }
    let dest = Path::new(&std::env::var("OUT_DIR").unwrap_or_else(|_| ".".into())).join("msgs.rs");
    if let Err(e) = std::fs::write(&dest, out) {
        println!("cargo:warning=cannot write {}: {e}", dest.display());
    }
}
