//! Parameters: ROS 2 params YAML → a flat map of typed values (nested keys joined with
//! dots, as ROS 2 does) → validated typed structs. Every error names the key.
//!
//! The built-in default is `params/cheng_lim_2003.yaml`, embedded in the binary.
//!
//! This crate is the only one between the files and the domain crates: it turns the map
//! into [`hypoid_model::params::ModelParams`] ([`model_params`], reading the mesh table
//! file of `mesh.tables` with [`mesh_file`]), [`hypoid_tca::TcaParams`]
//! ([`tca_params`]), [`hypoid_sensors::SensorSpec`]s ([`sensor_specs`], reading FRF
//! files), the model kind and the solver settings, so that none of those crates reads a
//! file. [`load_map`] is the built-in map with a params file merged over it
//! ([`merge_into`]); [`Reader`] reads single keys.
//!
//! The paper's gear set from the built-in parameters, simulated for 0.05 s:
//!
//! ```
//! use hypoid_model::dynamics::GearPair;
//! use hypoid_model::simulator::{SimConfig, Simulator};
//!
//! let map = hypoid_config::default_map(); // the built-in params file, flattened
//! let params = hypoid_config::model_params(&map)?;
//! let pair = GearPair::new(&params)?;
//! let cfg = SimConfig {
//!     kind: hypoid_config::model_kind(&map)?, // `model: nlti`
//!     torque: 113.0,                          // N·m
//!     speed: 1800.0 * std::f64::consts::TAU / 60.0,
//!     sample_rate: 25_600.0,
//!     control: hypoid_config::step_control(&map)?, // `solver.*`
//! };
//! let mut sim = Simulator::new(pair, cfg)?;
//! let mut force = vec![];
//! sim.advance(0.05, |s| force.push(s.mesh_force))?;
//! let mean = force.iter().sum::<f64>() / force.len() as f64;
//! let rms = (force.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / force.len() as f64).sqrt();
//! println!("{} samples: mesh force mean {mean:.1} N, RMS about the mean {rms:.2} N", force.len());
//! // The mean is the static load W0 = T/λ1 (≈ 4301 N); the RMS is the dynamic part.
//! assert!(rms > 0.0 && (mean - sim.sample_now().static_force).abs() < 0.01 * mean);
//!
//! // A params file's text merged over the defaults, as `--params` does.
//! let given = hypoid_config::parse_params_yaml(
//!     "/**:\n  ros__parameters:\n    mesh:\n      backlash: 2.0e-4\n",
//!     "inline.yaml",
//!     "hypoid_dynamics",
//! )?;
//! let mut map = map;
//! hypoid_config::merge_into(&mut map, given)?;
//! assert_eq!(hypoid_config::model_params(&map)?.mesh.backlash, 2.0e-4);
//! assert!(hypoid_config::Reader::new(&map).positive("no.such.key").is_err());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

pub mod mesh_file;

use std::collections::BTreeMap;

use hypoid_model::dynamics::ModelKind;
use hypoid_model::geometry::GearBlank;
use hypoid_model::integrator::StepControl;
use hypoid_model::lte::MAX_HARMONICS;
use hypoid_model::mesh_table::MeshTables;
use hypoid_model::params::{
    ContactPathParams, DampingParams, LteSeries, MeshLevel, MeshParams, ModelParams, SystemParams,
};

/// The built-in default parameter file.
pub const DEFAULT_PARAMS_YAML: &str = include_str!("../../../params/cheng_lim_2003.yaml");

/// A ROS 2 parameter value.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum ParamValue {
    /// `bool`.
    Bool(bool),
    /// `integer` (64-bit).
    Integer(i64),
    /// `double`.
    Double(f64),
    /// `string`.
    String(String),
    /// `bool_array`.
    BoolArray(Vec<bool>),
    /// `integer_array`.
    IntegerArray(Vec<i64>),
    /// `double_array`.
    DoubleArray(Vec<f64>),
    /// `string_array`.
    StringArray(Vec<String>),
}

impl ParamValue {
    /// The type's name in errors: "double", "integer array", ...
    pub(crate) fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Integer(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::String(_) => "string",
            ParamValue::BoolArray(_) => "bool array",
            ParamValue::IntegerArray(_) => "integer array",
            ParamValue::DoubleArray(_) => "double array",
            ParamValue::StringArray(_) => "string array",
        }
    }
}

/// Flat parameter map, keys like `mesh.levels.t113.stiffness`.
pub type ParamMap = BTreeMap<String, ParamValue>;

/// A parameter map as one JSON object (what recordings carry, see `ros::bag`).
pub fn map_to_json(map: &ParamMap) -> String {
    serde_json::to_string(map).unwrap_or_else(|_| "{}".into())
}

/// The JSON object of [`map_to_json`] back as a map. A value takes the type of the
/// same key in the built-in defaults where there is one (so 1000 stays a double where
/// a double is expected, and an empty array keeps its element type).
pub fn map_from_json(text: &str, source_name: &str) -> Result<ParamMap, ConfigError> {
    let bad = |m: String| ConfigError::Layout { source_name: source_name.into(), message: m };
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| bad(format!("not JSON: {e}")))?;
    let obj = v.as_object().ok_or_else(|| bad("not a JSON object".into()))?;
    let defaults = default_map();
    let mut out = ParamMap::new();
    for (k, v) in obj {
        // An empty array in the defaults (`sensors.names: []`) says nothing of its
        // element type: the value's own decides.
        let template = defaults.get(k).filter(|t| !is_empty_array(t));
        let err = || bad(format!("`{k}`: {v} is not a parameter value"));
        let f = |x: &serde_json::Value| x.as_f64();
        let pv = match (v, template) {
            (serde_json::Value::Array(a), _) if a.is_empty() && defaults.get(k).is_some_and(is_empty_array) => {
                defaults.get(k).cloned().unwrap_or(ParamValue::DoubleArray(vec![]))
            }
            (serde_json::Value::Bool(b), _) => ParamValue::Bool(*b),
            (serde_json::Value::String(s), _) => ParamValue::String(s.clone()),
            (serde_json::Value::Number(n), Some(ParamValue::Double(_))) => {
                ParamValue::Double(n.as_f64().ok_or_else(err)?)
            }
            (serde_json::Value::Number(n), _) => match n.as_i64() {
                Some(i) if !n.is_f64() => ParamValue::Integer(i),
                _ => ParamValue::Double(n.as_f64().ok_or_else(err)?),
            },
            (serde_json::Value::Array(a), t) => {
                let all = |p: fn(&serde_json::Value) -> bool| a.iter().all(p);
                match t {
                    Some(ParamValue::DoubleArray(_)) => {
                        ParamValue::DoubleArray(a.iter().map(f).collect::<Option<_>>().ok_or_else(err)?)
                    }
                    Some(ParamValue::IntegerArray(_)) => {
                        ParamValue::IntegerArray(a.iter().map(|x| x.as_i64()).collect::<Option<_>>().ok_or_else(err)?)
                    }
                    Some(ParamValue::BoolArray(_)) => {
                        ParamValue::BoolArray(a.iter().map(|x| x.as_bool()).collect::<Option<_>>().ok_or_else(err)?)
                    }
                    Some(ParamValue::StringArray(_)) => ParamValue::StringArray(
                        a.iter().map(|x| x.as_str().map(str::to_string)).collect::<Option<_>>().ok_or_else(err)?,
                    ),
                    _ if all(|x| x.is_boolean()) => {
                        ParamValue::BoolArray(a.iter().filter_map(|x| x.as_bool()).collect())
                    }
                    _ if all(|x| x.is_i64() || x.is_u64()) => {
                        ParamValue::IntegerArray(a.iter().filter_map(|x| x.as_i64()).collect())
                    }
                    _ if all(|x| x.is_number()) => ParamValue::DoubleArray(a.iter().filter_map(f).collect()),
                    _ if all(|x| x.is_string()) => {
                        ParamValue::StringArray(a.iter().filter_map(|x| x.as_str().map(str::to_string)).collect())
                    }
                    _ => return Err(err()),
                }
            }
            _ => return Err(err()),
        };
        out.insert(k.clone(), pv);
    }
    Ok(out)
}

fn is_empty_array(v: &ParamValue) -> bool {
    match v {
        ParamValue::BoolArray(a) => a.is_empty(),
        ParamValue::IntegerArray(a) => a.is_empty(),
        ParamValue::DoubleArray(a) => a.is_empty(),
        ParamValue::StringArray(a) => a.is_empty(),
        _ => false,
    }
}

/// A parameter problem. Displayed as `<source>: <key>: <problem>`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The params text is not YAML.
    #[error("{source_name}: not valid YAML: {message}")]
    Yaml {
        /// The file (or other source) of the text.
        source_name: String,
        /// The YAML parser's error.
        message: String,
    },
    /// The file cannot be read, or is not laid out as a ROS 2 params file (or, for
    /// [`map_from_json`], the JSON is not a parameter object).
    #[error("{source_name}: {message}")]
    Layout {
        /// The file (or other source) of the text.
        source_name: String,
        /// What is wrong.
        message: String,
    },
    /// A required parameter is not there.
    #[error("parameter `{key}`: missing")]
    Missing {
        /// The parameter's name.
        key: String,
    },
    /// A parameter of the wrong type.
    #[error("parameter `{key}`: expected {expected}, found {found}")]
    WrongType {
        /// The parameter's name.
        key: String,
        /// What was expected ("a number", "an integer", ...).
        expected: &'static str,
        /// The type found.
        found: String,
    },
    /// A parameter with a value that cannot be used: out of range, inconsistent with
    /// others, or naming a file that cannot be read.
    #[error("parameter `{key}`: {problem}")]
    Invalid {
        /// The parameter's name (or the group of parameters).
        key: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A parameter the node does not have.
    #[error("parameter `{key}`: unknown parameter")]
    Unknown {
        /// The parameter's name.
        key: String,
    },
}

fn yaml_scalar(key: &str, v: &serde_norway::Value) -> Result<ParamValue, ConfigError> {
    use serde_norway::Value as Y;
    let bad = |found: &str| ConfigError::WrongType {
        key: key.to_string(),
        expected: "a parameter value",
        found: found.into(),
    };
    Ok(match v {
        Y::Bool(b) => ParamValue::Bool(*b),
        Y::Number(n) => match n.as_i64() {
            Some(i) if !n.is_f64() => ParamValue::Integer(i),
            _ => ParamValue::Double(n.as_f64().ok_or_else(|| bad("a number out of range"))?),
        },
        Y::String(s) => ParamValue::String(s.clone()),
        Y::Sequence(items) => {
            let vals: Vec<ParamValue> = items.iter().map(|x| yaml_scalar(key, x)).collect::<Result<_, _>>()?;
            if vals.iter().all(|x| matches!(x, ParamValue::Bool(_))) && !vals.is_empty() {
                ParamValue::BoolArray(vals.iter().map(|x| matches!(x, ParamValue::Bool(true))).collect())
            } else if vals.iter().all(|x| matches!(x, ParamValue::Integer(_))) && !vals.is_empty() {
                ParamValue::IntegerArray(
                    vals.iter().map(|x| if let ParamValue::Integer(i) = x { *i } else { 0 }).collect(),
                )
            } else if vals.iter().all(|x| matches!(x, ParamValue::Integer(_) | ParamValue::Double(_))) {
                ParamValue::DoubleArray(
                    vals.iter()
                        .map(|x| match x {
                            ParamValue::Integer(i) => *i as f64,
                            ParamValue::Double(d) => *d,
                            _ => 0.0,
                        })
                        .collect(),
                )
            } else if vals.iter().all(|x| matches!(x, ParamValue::String(_))) {
                ParamValue::StringArray(
                    vals.iter()
                        .map(|x| if let ParamValue::String(s) = x { s.clone() } else { String::new() })
                        .collect(),
                )
            } else {
                return Err(bad("an array of mixed types"));
            }
        }
        Y::Null => return Err(bad("nothing (null)")),
        Y::Mapping(_) => return Err(bad("a mapping")),
        Y::Tagged(_) => return Err(bad("a tagged value")),
    })
}

fn flatten(prefix: &str, v: &serde_norway::Value, out: &mut ParamMap) -> Result<(), ConfigError> {
    if let serde_norway::Value::Mapping(m) = v {
        for (k, val) in m {
            let name = match k {
                serde_norway::Value::String(s) => s.clone(),
                other => serde_norway::to_string(other).unwrap_or_default().trim().to_string(),
            };
            let key = if prefix.is_empty() { name } else { format!("{prefix}.{name}") };
            flatten(&key, val, out)?;
        }
        Ok(())
    } else {
        out.insert(prefix.to_string(), yaml_scalar(prefix, v)?);
        Ok(())
    }
}

/// Parse a ROS 2 params YAML text. Sections `/**` and the node's name (with or without
/// leading slash or namespace) apply, `/**` first, the node's own overriding it. For the
/// offline commands, which run outside any namespace; the node reads its files with
/// [`params_sections`], which matches its full name as rcl does.
pub fn parse_params_yaml(text: &str, source_name: &str, node_name: &str) -> Result<ParamMap, ConfigError> {
    let applies = |name: &str| {
        let last = name.trim_start_matches('/').rsplit('/').next().unwrap_or("");
        if name == "/**" || name == "**" {
            Some(Section::Wildcard)
        } else if last == node_name || name == node_name {
            Some(Section::Named)
        } else {
            None
        }
    };
    let s = sections(text, source_name, node_name, applies)?;
    let mut out = s.wildcard;
    out.extend(s.named);
    Ok(out)
}

/// The sections of a params file that apply to one node, flattened (`a: {b: 1}` is `a.b`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamsSections {
    /// From the sections whose key is a wildcard pattern (`/**`, `/*`, `/**/name`, `/ns/*`):
    /// shared by many nodes, so keys the node does not have are ignored (with a warning),
    /// as rclcpp ignores overrides of undeclared parameters.
    pub wildcard: ParamMap,
    /// From the sections that name the node exactly: every key must be the node's.
    pub named: ParamMap,
}

/// Which kind of section applies.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Section {
    Wildcard,
    Named,
}

/// The sections of a ROS 2 params file that apply to the node `fqn` (`/ns/name`), matched
/// as rcl matches them: a key without a leading `/` is taken as absolute, `*` stands
/// for one name token and `**` for any number (`/**` applies to every node). Within each
/// kind, sections apply in file order.
pub fn params_sections(text: &str, source_name: &str, fqn: &str) -> Result<ParamsSections, ConfigError> {
    let applies = |key: &str| {
        let key = if key.starts_with('/') { key.to_string() } else { format!("/{key}") };
        if !node_pattern_matches(&key, fqn) {
            None
        } else if key.contains('*') {
            Some(Section::Wildcard)
        } else {
            Some(Section::Named)
        }
    };
    sections(text, source_name, fqn, applies)
}

/// rcl's node-name wildcards: `*` one token, `**` zero or more tokens.
fn node_pattern_matches(pattern: &str, fqn: &str) -> bool {
    fn go(p: &[&str], n: &[&str]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(&"**"), _) => go(&p[1..], n) || (!n.is_empty() && go(p, &n[1..])),
            (Some(&"*"), Some(_)) => go(&p[1..], &n[1..]),
            (Some(a), Some(b)) if a == b => go(&p[1..], &n[1..]),
            _ => false,
        }
    }
    let tokens = |s: &str| -> Vec<String> { s.split('/').filter(|t| !t.is_empty()).map(str::to_string).collect() };
    let (p, n) = (tokens(pattern), tokens(fqn));
    go(&p.iter().map(String::as_str).collect::<Vec<_>>(), &n.iter().map(String::as_str).collect::<Vec<_>>())
}

/// The applying sections of a params file, by kind, each flattened in file order.
fn sections(
    text: &str,
    source_name: &str,
    node: &str,
    applies: impl Fn(&str) -> Option<Section>,
) -> Result<ParamsSections, ConfigError> {
    let doc: serde_norway::Value = serde_norway::from_str(text)
        .map_err(|e| ConfigError::Yaml { source_name: source_name.into(), message: e.to_string() })?;
    let layout = |m: &str| ConfigError::Layout { source_name: source_name.into(), message: m.into() };
    let top =
        doc.as_mapping().ok_or_else(|| layout("expected `<node name or /**>: ros__parameters: ...` at the top"))?;
    let mut out = ParamsSections::default();
    let mut found = false;
    for (k, v) in top {
        let name = k.as_str().unwrap_or("");
        let Some(kind) = applies(name) else { continue };
        let params = v
            .as_mapping()
            .and_then(|m| m.get("ros__parameters"))
            .ok_or_else(|| layout(&format!("section `{name}` has no `ros__parameters`")))?;
        found = true;
        let into = match kind {
            Section::Wildcard => &mut out.wildcard,
            Section::Named => &mut out.named,
        };
        flatten("", params, into)?;
    }
    if !found {
        return Err(layout(&format!("no `/**` or `{node}` section with ros__parameters")));
    }
    Ok(out)
}

/// Keys of `given` that `map` does not have (and that are not free: `mesh.levels.*`,
/// `sensors.*`), removed from `given`: a shared `/**` section's keys for other nodes.
pub fn take_unknown(map: &ParamMap, given: &mut ParamMap) -> Vec<String> {
    let unknown: Vec<String> = given.keys().filter(|k| !is_known(map, k)).cloned().collect();
    for k in &unknown {
        given.remove(k);
    }
    unknown
}

fn is_known(map: &ParamMap, k: &str) -> bool {
    map.contains_key(k) || k.starts_with("mesh.levels.") || k.starts_with("sensors.")
}

/// Each parameter's description: the comment after its value in the built-in params
/// file (`publish_rate_hz: 1000.0   # scalar topics, Hz` gives `scalar topics, Hz`), so
/// the file that documents the defaults is also what `ros2 param describe` shows.
/// Keys without such a comment are absent.
pub fn default_descriptions() -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    // (indent, key) of the mappings that enclose the current line, below ros__parameters.
    let mut path: Vec<(usize, String)> = vec![];
    for line in DEFAULT_PARAMS_YAML.lines() {
        let body = line.trim_start();
        if body.is_empty() || body.starts_with('#') || body.starts_with('-') {
            continue;
        }
        let indent = line.len() - body.len();
        let Some((key, rest)) = body.split_once(':') else { continue };
        while path.last().is_some_and(|(i, _)| *i >= indent) {
            path.pop();
        }
        let (value, comment) = match rest.split_once(" #") {
            Some((v, c)) => (v.trim(), c.trim()),
            None => (rest.trim(), ""),
        };
        if value.is_empty() {
            path.push((indent, key.trim().to_string()));
            continue;
        }
        // Below `/**: ros__parameters:` (the first two levels).
        let full: Vec<&str> = path.iter().skip(2).map(|(_, k)| k.as_str()).chain([key.trim()]).collect();
        if !comment.is_empty() && path.len() >= 2 {
            out.insert(full.join("."), comment.to_string());
        }
    }
    out
}

/// Parse a `-p name:=value` value as ROS 2 does (YAML scalar rules).
pub fn parse_override_value(key: &str, text: &str) -> Result<ParamValue, ConfigError> {
    let v: serde_norway::Value = serde_norway::from_str(text).unwrap_or(serde_norway::Value::String(text.to_string()));
    yaml_scalar(key, &v)
}

/// The default parameters as a flat map.
pub fn default_map() -> ParamMap {
    parse_params_yaml(DEFAULT_PARAMS_YAML, "built-in params", "hypoid_dynamics").unwrap_or_default()
}

/// Merge a params file's values over `map`: known keys only, and a file's
/// `mesh.levels` replace the levels of `map` as a whole. Keys under `sensors.` are
/// free (one group per sensor); a file that gives `sensors.names` replaces the
/// sensors of `map` as a whole.
pub fn merge_into(map: &mut ParamMap, given: ParamMap) -> Result<(), ConfigError> {
    if let Some(k) = given.keys().find(|k| !is_known(map, k)) {
        return Err(ConfigError::Unknown { key: k.clone() });
    }
    if given.keys().any(|k| k.starts_with("mesh.levels.")) {
        map.retain(|k, _| !k.starts_with("mesh.levels."));
    }
    if given.contains_key("sensors.names") {
        map.retain(|k, _| !k.starts_with("sensors."));
    }
    map.extend(given);
    Ok(())
}

/// Typed reads with key-naming errors.
pub struct Reader<'a> {
    map: &'a ParamMap,
}

impl<'a> Reader<'a> {
    /// Reads from `map`.
    pub fn new(map: &'a ParamMap) -> Self {
        Reader { map }
    }
    fn get(&self, key: &str) -> Result<&'a ParamValue, ConfigError> {
        self.map.get(key).ok_or_else(|| ConfigError::Missing { key: key.into() })
    }
    fn wrong(key: &str, expected: &'static str, v: &ParamValue) -> ConfigError {
        ConfigError::WrongType { key: key.into(), expected, found: v.type_name().into() }
    }
    /// A finite double (an integer is accepted).
    pub fn f64(&self, key: &str) -> Result<f64, ConfigError> {
        let v = match self.get(key)? {
            ParamValue::Double(d) => *d,
            ParamValue::Integer(i) => *i as f64,
            other => return Err(Self::wrong(key, "a number", other)),
        };
        if !v.is_finite() {
            return Err(ConfigError::Invalid { key: key.into(), problem: format!("must be finite, got {v}") });
        }
        Ok(v)
    }
    /// A finite double > 0 (an integer is accepted).
    pub fn positive(&self, key: &str) -> Result<f64, ConfigError> {
        let v = self.f64(key)?;
        if v <= 0.0 {
            return Err(ConfigError::Invalid { key: key.into(), problem: format!("must be > 0, got {v}") });
        }
        Ok(v)
    }
    /// A finite double ≥ 0 (an integer is accepted).
    pub fn non_negative(&self, key: &str) -> Result<f64, ConfigError> {
        let v = self.f64(key)?;
        if v < 0.0 {
            return Err(ConfigError::Invalid { key: key.into(), problem: format!("must be ≥ 0, got {v}") });
        }
        Ok(v)
    }
    /// A damping ratio: a finite double in [0, 1).
    pub(crate) fn ratio(&self, key: &str) -> Result<f64, ConfigError> {
        let v = self.non_negative(key)?;
        if v >= 1.0 {
            return Err(ConfigError::Invalid {
                key: key.into(),
                problem: format!("damping ratio must be < 1, got {v}"),
            });
        }
        Ok(v)
    }
    /// An integer in 1..1000 (a tooth count).
    pub(crate) fn count(&self, key: &str) -> Result<u32, ConfigError> {
        match self.get(key)? {
            ParamValue::Integer(i) if *i > 0 && *i < 1000 => Ok(*i as u32),
            ParamValue::Integer(i) => {
                Err(ConfigError::Invalid { key: key.into(), problem: format!("must be in 1..1000, got {i}") })
            }
            other => Err(Self::wrong(key, "an integer", other)),
        }
    }
    /// An integer within `range` (inclusive).
    pub fn int_in(&self, key: &str, range: std::ops::RangeInclusive<i64>) -> Result<i64, ConfigError> {
        match self.get(key)? {
            ParamValue::Integer(i) if range.contains(i) => Ok(*i),
            ParamValue::Integer(i) => Err(ConfigError::Invalid {
                key: key.into(),
                problem: format!("must be in {}..={}, got {i}", range.start(), range.end()),
            }),
            other => Err(Self::wrong(key, "an integer", other)),
        }
    }
    /// A bool.
    pub fn bool(&self, key: &str) -> Result<bool, ConfigError> {
        match self.get(key)? {
            ParamValue::Bool(b) => Ok(*b),
            other => Err(Self::wrong(key, "a bool", other)),
        }
    }
    /// A string.
    pub fn string(&self, key: &str) -> Result<&'a str, ConfigError> {
        match self.get(key)? {
            ParamValue::String(s) => Ok(s),
            other => Err(Self::wrong(key, "a string", other)),
        }
    }
    /// An array of strings (an empty array of any type is an empty list).
    pub fn string_array(&self, key: &str) -> Result<Vec<String>, ConfigError> {
        match self.get(key)? {
            ParamValue::StringArray(v) => Ok(v.clone()),
            v if is_empty_array(v) => Ok(vec![]),
            other => Err(Self::wrong(key, "an array of strings", other)),
        }
    }
    /// Whether the map has `key`.
    pub(crate) fn has(&self, key: &str) -> bool {
        self.map.contains_key(key)
    }
    /// An array of finite doubles (an integer array is accepted).
    pub fn f64_array(&self, key: &str) -> Result<Vec<f64>, ConfigError> {
        let v = match self.get(key)? {
            ParamValue::DoubleArray(d) => d.clone(),
            ParamValue::IntegerArray(i) => i.iter().map(|x| *x as f64).collect(),
            other => return Err(Self::wrong(key, "an array of numbers", other)),
        };
        if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
            return Err(ConfigError::Invalid { key: key.into(), problem: format!("must be finite, got {bad}") });
        }
        Ok(v)
    }
}

fn blank(r: &Reader) -> Result<GearBlank, ConfigError> {
    Ok(GearBlank {
        pinion_teeth: r.count("gear_set.pinion_teeth")?,
        gear_teeth: r.count("gear_set.gear_teeth")?,
        gear_face_width: r.positive("gear_set.gear_face_width")?,
        gear_face_angle: r.positive("gear_set.gear_face_angle")?,
        gear_root_angle: r.positive("gear_set.gear_root_angle")?,
        gear_addendum: r.positive("gear_set.gear_addendum")?,
        gear_dedendum: r.positive("gear_set.gear_dedendum")?,
        mean_cone_distance: r.positive("gear_set.mean_cone_distance")?,
        pinion_offset: r.positive("gear_set.pinion_offset")?,
        pinion_spiral_angle: r.positive("gear_set.pinion_spiral_angle")?,
        pressure_angle: r.positive("gear_set.pressure_angle")?,
    })
}

fn system(r: &Reader) -> Result<SystemParams, ConfigError> {
    Ok(SystemParams {
        pinion_inertia: r.positive("system.pinion_inertia")?,
        pinion_mass: r.positive("system.pinion_mass")?,
        driver_inertia: r.positive("system.driver_inertia")?,
        load_inertia: r.positive("system.load_inertia")?,
        gear_mass: r.positive("system.gear_mass")?,
        gear_inertia: r.positive("system.gear_inertia")?,
        pinion_bending_stiffness: r.non_negative("system.pinion_bending_stiffness")?,
        pinion_torsional_stiffness: r.positive("system.pinion_torsional_stiffness")?,
        gear_bending_stiffness: r.non_negative("system.gear_bending_stiffness")?,
        gear_torsional_stiffness: r.positive("system.gear_torsional_stiffness")?,
        axial_support_stiffness: r.positive("system.axial_support_stiffness")?,
        lateral_support_stiffness: r.positive("system.lateral_support_stiffness")?,
        pinion_bending_lever: r.positive("system.pinion_bending_lever")?,
        gear_bending_lever: r.positive("system.gear_bending_lever")?,
    })
}

fn mesh(r: &Reader, map: &ParamMap) -> Result<MeshParams, ConfigError> {
    let backlash = r.non_negative("mesh.backlash")?;
    let friction = r.non_negative("mesh.friction")?;
    if friction >= 1.0 {
        return Err(ConfigError::Invalid {
            key: "mesh.friction".into(),
            problem: format!("must be < 1, got {friction}"),
        });
    }
    let mut names: Vec<&str> =
        map.keys().filter_map(|k| k.strip_prefix("mesh.levels.")).filter_map(|k| k.split('.').next()).collect();
    names.dedup();
    if names.is_empty() {
        return Err(ConfigError::Missing { key: "mesh.levels".into() });
    }
    let mut levels = vec![];
    for n in names {
        let key = |f: &str| format!("mesh.levels.{n}.{f}");
        let cos = r.f64_array(&key("lte_cos"))?;
        let sin = r.f64_array(&key("lte_sin"))?;
        if cos.is_empty() && sin.is_empty() {
            return Err(ConfigError::Invalid {
                key: key("lte_cos"),
                problem: "empty LTE series (give at least one harmonic)".into(),
            });
        }
        if cos.len() != sin.len() {
            return Err(ConfigError::Invalid {
                key: key("lte_sin"),
                problem: format!("has {} harmonics but lte_cos has {}", sin.len(), cos.len()),
            });
        }
        if cos.len() > MAX_HARMONICS {
            return Err(ConfigError::Invalid {
                key: key("lte_cos"),
                problem: format!("at most {MAX_HARMONICS} harmonics"),
            });
        }
        levels.push(MeshLevel {
            torque: r.positive(&key("torque"))?,
            stiffness: r.positive(&key("stiffness"))?,
            lte: LteSeries { mean: r.f64(&key("lte_mean"))?, cos, sin },
        });
    }
    levels.sort_by(|a, b| a.torque.total_cmp(&b.torque));
    if let Some(w) = levels.windows(2).find(|w| w[0].torque == w[1].torque) {
        return Err(ConfigError::Invalid {
            key: "mesh.levels".into(),
            problem: format!("two levels at {} N·m", w[0].torque),
        });
    }
    let contact = ContactPathParams {
        nodes: r.int_in("mesh.contact.nodes", 8..=4096)? as usize,
        cutter_radius: r.positive("mesh.contact.cutter_radius")?,
        lengthwise_travel: r.non_negative("mesh.contact.lengthwise_travel")?,
        contact_ratio_light: contact_ratio(r, "mesh.contact.contact_ratio_light")?,
        contact_ratio_heavy: contact_ratio(r, "mesh.contact.contact_ratio_heavy")?,
        contact_ratio_torque: r.positive("mesh.contact.contact_ratio_torque")?,
        coast_pressure_angle: r.positive("mesh.contact.coast_pressure_angle")?,
        coast_stiffness_ratio: r.positive("mesh.contact.coast_stiffness_ratio")?,
    };
    if contact.coast_pressure_angle >= 0.8 {
        return Err(ConfigError::Invalid {
            key: "mesh.contact.coast_pressure_angle".into(),
            problem: format!("must be < 0.8 rad, got {}", contact.coast_pressure_angle),
        });
    }
    Ok(MeshParams { backlash, friction, levels, tables: None, contact })
}

fn contact_ratio(r: &Reader, key: &str) -> Result<f64, ConfigError> {
    let v = r.f64(key)?;
    if !(v > 1.0 && v < 3.0) {
        return Err(ConfigError::Invalid { key: key.into(), problem: format!("must be in (1, 3), got {v}") });
    }
    Ok(v)
}

/// `mesh.tables`: a mesh table file ("" = the default tables built from the blank data).
fn mesh_tables(r: &Reader, z1: u32) -> Result<Option<std::sync::Arc<MeshTables>>, ConfigError> {
    let path = r.string("mesh.tables")?;
    if path.is_empty() {
        return Ok(None);
    }
    crate::mesh_file::read_tables(std::path::Path::new(path), z1)
        .map(|t| Some(std::sync::Arc::new(t)))
        .map_err(|e| ConfigError::Invalid { key: "mesh.tables".into(), problem: e.to_string() })
}

/// The physical model's parameters from a flat map.
pub fn model_params(map: &ParamMap) -> Result<ModelParams, ConfigError> {
    let r = Reader::new(map);
    let p = ModelParams {
        blank: blank(&r)?,
        system: system(&r)?,
        damping: DampingParams {
            mesh: r.ratio("damping.mesh")?,
            support: r.ratio("damping.support")?,
            shaft: r.ratio("damping.shaft")?,
        },
        mesh: mesh(&r, map)?,
    };
    let mut p = p;
    p.mesh.tables = mesh_tables(&r, p.blank.pinion_teeth)?;
    hypoid_model::geometry::mean_point_mesh(&p.blank)
        .map_err(|e| ConfigError::Invalid { key: "gear_set".into(), problem: e.to_string() })?;
    Ok(p)
}

/// Tooth-surface and TCA parameters (`tca.*`, with the blank of `gear_set.*`).
pub fn tca_params(map: &ParamMap) -> Result<hypoid_tca::TcaParams, ConfigError> {
    use hypoid_tca::{
        blank::BlankSection, gear_surface::GearSettings, PinionSettings, PinionVariant, TcaFlank, TcaParams,
    };
    let r = Reader::new(map);
    let angle = |key: &str, lo: f64, hi: f64| -> Result<f64, ConfigError> {
        let v = r.f64(key)?;
        if !(lo..=hi).contains(&v) {
            return Err(ConfigError::Invalid {
                key: key.into(),
                problem: format!("must be in [{lo}, {hi}] rad, got {v}"),
            });
        }
        Ok(v)
    };
    let variant_key = "tca.pinion_variant";
    let vs = r.string(variant_key)?;
    let variant = PinionVariant::parse(vs).ok_or_else(|| ConfigError::Invalid {
        key: variant_key.into(),
        problem: format!("`{vs}`: expected conjugate, tilted_formate, machine or synthesized"),
    })?;
    let flank = match r.string("tca.flank")? {
        "drive" => TcaFlank::Drive,
        "coast" => TcaFlank::Coast,
        other => {
            return Err(ConfigError::Invalid {
                key: "tca.flank".into(),
                problem: format!("`{other}`: expected drive or coast"),
            })
        }
    };
    let gear = GearSettings {
        machine_root_angle: angle("tca.gear.machine_root_angle", 0.0, 1.56)?,
        machine_center_to_back: r.f64("tca.gear.machine_center_to_back")?,
        horizontal: r.f64("tca.gear.horizontal")?,
        vertical: r.f64("tca.gear.vertical")?,
        blade_angle: angle("tca.gear.blade_angle", 0.0, 0.8)?,
        nominal_radius: r.positive("tca.gear.nominal_radius")?,
        point_width: r.positive("tca.gear.point_width")?,
    };
    let pinion = PinionSettings {
        blade_angle: angle("tca.pinion.blade_angle", 0.0, 0.8)?,
        point_radius: r.positive("tca.pinion.point_radius")?,
        radial: r.positive("tca.pinion.radial")?,
        cradle_angle: angle("tca.pinion.cradle_angle", -7.0, 7.0)?,
        swivel: angle("tca.pinion.swivel", -7.0, 7.0)?,
        sliding_base: r.f64("tca.pinion.sliding_base")?,
        blank_offset: r.f64("tca.pinion.blank_offset")?,
        machine_root_angle: angle("tca.pinion.machine_root_angle", -1.56, 1.56)?,
        machine_center_to_back: r.f64("tca.pinion.machine_center_to_back")?,
        ratio_of_roll: r.positive("tca.pinion.ratio_of_roll")?,
        coast_point_radius: r.positive("tca.pinion.coast_point_radius")?,
        tilt: angle("tca.pinion.tilt", -1.0, 1.0)?,
        tilt_axis_offset: angle("tca.pinion.tilt_axis_offset", -7.0, 7.0)?,
        fitted_convention: r.bool("tca.pinion.fitted_convention")?,
    };
    let add = r.positive("gear_set.gear_addendum")?;
    let ded = r.positive("gear_set.gear_dedendum")?;
    let clearance = r.non_negative("tca.clearance")?;
    if clearance >= add + ded {
        return Err(ConfigError::Invalid {
            key: "tca.clearance".into(),
            problem: "must be below the whole depth".into(),
        });
    }
    let blank = BlankSection {
        machine_root_angle: gear.machine_root_angle,
        machine_center_to_back: gear.machine_center_to_back,
        mean_cone_distance: r.positive("gear_set.mean_cone_distance")?,
        face_width: r.positive("gear_set.gear_face_width")?,
        whole_depth: add + ded,
        dedendum: ded,
        face_angle: angle("gear_set.gear_face_angle", 0.0, 1.56)?,
        clearance,
    };
    let approach = r.positive("tca.elastic_approach")?;
    let path_key = "tca.synthesis.path_angle";
    let synthesis = hypoid_tca::synthesis::SynthesisTargets {
        te_amplitude: r.positive("tca.synthesis.te_amplitude")?,
        path_angle: angle(path_key, -1.5, 1.5)?,
        ellipse_major: r.positive("tca.synthesis.ellipse_major")?,
        mean_height: r.positive("tca.synthesis.mean_height")?,
        coast_path_angle: angle("tca.synthesis.coast_path_angle", -1.5, 1.5)?,
    };
    if synthesis.mean_height >= add + ded {
        return Err(ConfigError::Invalid {
            key: "tca.synthesis.mean_height".into(),
            problem: "must be below the whole depth".into(),
        });
    }
    Ok(TcaParams {
        pinion_teeth: r.count("gear_set.pinion_teeth")?,
        gear_teeth: r.count("gear_set.gear_teeth")?,
        offset: r.positive("gear_set.pinion_offset")?,
        gear,
        pinion,
        blank,
        variant,
        flank,
        ratio_perturbation: 0.0,
        synthesis,
        elastic_approach: approach,
        roll_positions: r.int_in("tca.roll_positions", 4..=100_000)? as usize,
        mesh_cycles: r.int_in("tca.mesh_cycles", 1..=20)? as usize,
    })
}

/// Virtual sensors from `sensors.*` (README "Virtual sensors"): `sensors.names` lists
/// them (absent or empty: none); each has its group `sensors.<name>.*`. FRF files
/// (`sensors.<name>.frf.file`) are read here, relative to `base_dir` (the params
/// file's directory) unless absolute.
pub fn sensor_specs(
    map: &ParamMap,
    base_dir: Option<&std::path::Path>,
) -> Result<Vec<hypoid_sensors::SensorSpec>, ConfigError> {
    let r = Reader::new(map);
    let names = sensor_names(&r, map)?;
    let mut specs = vec![];
    for (idx, name) in names.iter().enumerate() {
        specs.push(sensor_spec(&SensorKeys { r: &r, name }, idx, base_dir)?);
    }
    Ok(specs)
}

fn invalid(key: String, problem: String) -> ConfigError {
    ConfigError::Invalid { key, problem }
}

/// `sensors.names`, checked: each a valid name (it names ROS topics), none twice, and
/// no `sensors.<name>.*` key for a sensor not listed (a typo would be ignored silently).
fn sensor_names(r: &Reader, map: &ParamMap) -> Result<Vec<String>, ConfigError> {
    let names = if r.has("sensors.names") { r.string_array("sensors.names")? } else { vec![] };
    for (i, n) in names.iter().enumerate() {
        let ok = n.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
            && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok {
            return Err(invalid(
                "sensors.names".into(),
                format!("`{n}`: a sensor name is a letter then letters, digits or _ (it names ROS topics)"),
            ));
        }
        if names[..i].contains(n) {
            return Err(invalid("sensors.names".into(), format!("`{n}` is listed twice")));
        }
    }
    for k in map.keys().filter_map(|k| k.strip_prefix("sensors.")) {
        let n = k.split('.').next().unwrap_or("");
        if k != "names" && !names.iter().any(|x| x == n) {
            return Err(invalid(format!("sensors.{k}"), format!("sensor `{n}` is not listed in sensors.names")));
        }
    }
    Ok(names)
}

/// The keys of one sensor's group `sensors.<name>.*`, and reads of the optional ones
/// with their defaults.
struct SensorKeys<'r, 'a> {
    r: &'r Reader<'a>,
    name: &'r str,
}

impl SensorKeys<'_, '_> {
    /// `sensors.<name>.<f>`.
    fn key(&self, f: &str) -> String {
        format!("sensors.{}.{f}", self.name)
    }
    fn opt_f64(&self, f: &str, d: f64) -> Result<f64, ConfigError> {
        if self.r.has(&self.key(f)) {
            self.r.f64(&self.key(f))
        } else {
            Ok(d)
        }
    }
    fn opt_arr(&self, f: &str, d: &[f64]) -> Result<Vec<f64>, ConfigError> {
        if self.r.has(&self.key(f)) {
            self.r.f64_array(&self.key(f))
        } else {
            Ok(d.to_vec())
        }
    }
    fn opt_int(&self, f: &str, d: i64, range: std::ops::RangeInclusive<i64>) -> Result<i64, ConfigError> {
        if self.r.has(&self.key(f)) {
            self.r.int_in(&self.key(f), range)
        } else {
            Ok(d)
        }
    }
}

/// One sensor (the `idx`-th listed: its default noise seed is idx + 1).
fn sensor_spec(
    k: &SensorKeys,
    idx: usize,
    base_dir: Option<&std::path::Path>,
) -> Result<hypoid_sensors::SensorSpec, ConfigError> {
    use hypoid_sensors::{SensorKind, SensorSpec};
    let kind_s = k.r.string(&k.key("kind"))?;
    let kind = SensorKind::parse(kind_s).ok_or_else(|| {
        invalid(k.key("kind"), format!("`{kind_s}`: expected accelerometer (m/s²) or microphone (Pa)"))
    })?;
    let path = match k.r.string(&k.key("path"))? {
        "modal" => modal_path(k)?,
        "frf" => frf_path(k, base_dir)?,
        other => return Err(invalid(k.key("path"), format!("`{other}`: expected modal or frf"))),
    };
    let chain = chain_spec(k, idx)?;
    let orders = order_spec(k)?;
    let a_weighting = if k.r.has(&k.key("a_weighting")) { Some(k.r.bool(&k.key("a_weighting"))?) } else { None };
    Ok(SensorSpec { name: k.name.to_string(), kind, path, chain, orders, a_weighting })
}

/// `sensors.<name>.modal.*`: the modal transfer path, the lengths of its arrays checked
/// against the number of modes.
fn modal_path(k: &SensorKeys) -> Result<hypoid_sensors::TransferPath, ConfigError> {
    use hypoid_sensors::{modal::ModalPath, TransferPath, INPUTS};
    let frequency_hz = k.r.f64_array(&k.key("modal.frequency_hz"))?;
    let damping_ratio = k.r.f64_array(&k.key("modal.damping_ratio"))?;
    let input = k.r.f64_array(&k.key("modal.input_participation"))?;
    let output_participation = k.r.f64_array(&k.key("modal.output_participation"))?;
    let n = frequency_hz.len();
    if n == 0 {
        return Err(invalid(k.key("modal.frequency_hz"), "no modes".into()));
    }
    for (f, len, want) in [
        ("modal.damping_ratio", damping_ratio.len(), n),
        ("modal.input_participation", input.len(), INPUTS * n),
        ("modal.output_participation", output_participation.len(), n),
    ] {
        if len != want {
            return Err(invalid(
                k.key(f),
                format!("has {len} values, expected {want} for {n} modes in modal.frequency_hz"),
            ));
        }
    }
    let m = ModalPath {
        frequency_hz,
        damping_ratio,
        input_participation: input.chunks(INPUTS).map(|c| std::array::from_fn(|j| c[j])).collect(),
        output_participation,
    };
    m.validate().map_err(|e| invalid(k.key("modal"), e.to_string()))?;
    Ok(TransferPath::Modal(m))
}

/// `sensors.<name>.frf.*`: a measured FRF file (UFF 58 or CSV by its extension), read
/// relative to `base_dir` unless absolute, to be fitted with `frf.poles` poles.
fn frf_path(k: &SensorKeys, base_dir: Option<&std::path::Path>) -> Result<hypoid_sensors::TransferPath, ConfigError> {
    use hypoid_sensors::{frf, FrfPath, TransferPath};
    let file = k.r.string(&k.key("frf.file"))?;
    let p = std::path::Path::new(file);
    let p = match base_dir {
        Some(b) if p.is_relative() => b.join(p),
        _ => p.to_path_buf(),
    };
    let text = std::fs::read_to_string(&p)
        .map_err(|e| invalid(k.key("frf.file"), format!("{}: cannot read: {e}", p.display())))?;
    let source = p.display().to_string();
    let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let nodes = frf::UffNodes {
        pinion_node: k.opt_int("frf.pinion_node", 1, 0..=i64::from(i32::MAX))?,
        gear_node: k.opt_int("frf.gear_node", 2, 0..=i64::from(i32::MAX))?,
    };
    let data = match ext.as_str() {
        "uff" | "unv" | "uf" => frf::parse_uff58(&text, &source, nodes),
        "csv" => frf::parse_csv(&text, &source),
        _ => return Err(invalid(k.key("frf.file"), format!("{source}: expected a .uff/.unv (UFF 58) or .csv file"))),
    }
    .map_err(|e| invalid(k.key("frf.file"), e.to_string()))?;
    let max_residual = k.opt_f64("frf.max_residual", 0.02)?;
    if !(max_residual > 0.0 && max_residual < 1.0) {
        return Err(invalid(k.key("frf.max_residual"), format!("must be in (0, 1), got {max_residual}")));
    }
    Ok(TransferPath::Frf(FrfPath { data, poles: k.opt_int("frf.poles", 16, 2..=100)? as usize, max_residual }))
}

/// The measurement chain (sensitivity, noise, ADC); the `idx`-th sensor's default noise
/// seed is idx + 1, so that sensors do not share their noise.
fn chain_spec(k: &SensorKeys, idx: usize) -> Result<hypoid_sensors::chain::ChainSpec, ConfigError> {
    let chain = hypoid_sensors::chain::ChainSpec {
        sensitivity: k.opt_f64("sensitivity", 1.0)?,
        noise_rms: k.opt_f64("noise_rms", 0.0)?,
        noise_seed: k.opt_int("noise_seed", idx as i64 + 1, 0..=i64::MAX)? as u64,
        adc_bits: k.opt_int("adc_bits", 0, 0..=32)? as u32,
        adc_range: k.opt_f64("adc_range", 10.0)?,
    };
    // The chain's error starts with the name of the field at fault: that is the key.
    chain.validate().map_err(|e| {
        let e = e.to_string();
        invalid(k.key(e.split(' ').next().unwrap_or("chain")), e)
    })?;
    Ok(chain)
}

/// The orders tracked (`mesh_orders`, `shaft_orders`, `window_revolutions`), checked
/// against the pinion's tooth count.
fn order_spec(k: &SensorKeys) -> Result<hypoid_sensors::orders::OrderSpec, ConfigError> {
    use hypoid_sensors::orders::OrderSpec;
    let orders = OrderSpec {
        mesh_orders: k.opt_arr("mesh_orders", &[1.0, 2.0, 3.0])?,
        shaft_orders: k.opt_arr("shaft_orders", &[1.0])?,
        window_revolutions: k.opt_int("window_revolutions", 1, 1..=1000)? as u32,
    };
    let z1 = k.r.count("gear_set.pinion_teeth").unwrap_or(1);
    // Each list alone, to name the key that holds a bad order.
    for (f, m, s) in
        [("mesh_orders", orders.mesh_orders.clone(), vec![]), ("shaft_orders", vec![], orders.shaft_orders.clone())]
    {
        OrderSpec { mesh_orders: m, shaft_orders: s, ..orders.clone() }
            .validate(z1)
            .map_err(|e| invalid(k.key(f), e.to_string()))?;
    }
    orders.validate(z1).map_err(|e| invalid(format!("{} and shaft_orders", k.key("mesh_orders")), e.to_string()))?;
    Ok(orders)
}

/// Model kind from the `model` parameter.
pub fn model_kind(map: &ParamMap) -> Result<ModelKind, ConfigError> {
    parse_model_kind("model", Reader::new(map).string("model")?)
}

/// Model kind from its name (`nltv`, `nlti` or `lti`); `key` names the parameter or
/// option in the error.
pub fn parse_model_kind(key: &str, s: &str) -> Result<ModelKind, ConfigError> {
    match s {
        "nlti" => Ok(ModelKind::Nlti),
        "lti" => Ok(ModelKind::Lti),
        "nltv" => Ok(ModelKind::Nltv),
        other => {
            Err(ConfigError::Invalid { key: key.into(), problem: format!("must be nltv, nlti or lti, got `{other}`") })
        }
    }
}

/// Smallest `solver.max_step` / `solver.fixed_step`, s.
pub const MIN_STEP: f64 = 1e-7;

/// Solver settings from `solver.*`.
pub fn step_control(map: &ParamMap) -> Result<StepControl, ConfigError> {
    let r = Reader::new(map);
    let rtol = r.positive("solver.rtol")?;
    let atol = r.positive("solver.atol")?;
    let h_max = r.positive("solver.max_step")?;
    let fixed = r.non_negative("solver.fixed_step")?;
    if rtol >= 0.1 {
        return Err(ConfigError::Invalid { key: "solver.rtol".into(), problem: format!("must be < 0.1, got {rtol}") });
    }
    // A step far below the shortest period of the model (~0.1 ms) only multiplies the
    // work: 1e-300 s would never reach the end.
    for (key, h) in [("solver.max_step", h_max), ("solver.fixed_step", fixed)] {
        if h != 0.0 && !(MIN_STEP..=1.0).contains(&h) {
            return Err(ConfigError::Invalid {
                key: key.into(),
                problem: format!("must be in {MIN_STEP:e}–1 s, got {h:e}"),
            });
        }
    }
    Ok(StepControl { rtol, atol, h_max, fixed: (fixed > 0.0).then_some(fixed), ..StepControl::default() })
}

/// The default model parameters.
pub fn default_params() -> Result<ModelParams, ConfigError> {
    model_params(&default_map())
}

/// Load a params file (or the built-in default when `path` is None) into a flat map.
pub fn load_map(path: Option<&std::path::Path>, node_name: &str) -> Result<ParamMap, ConfigError> {
    // A params file may give only some parameters: the defaults fill the rest.
    let mut map = default_map();
    if let Some(p) = path {
        merge_into(&mut map, load_given(p, node_name)?)?;
    }
    Ok(map)
}

/// Only the parameters a params file gives (no defaults filled in).
pub fn load_given(p: &std::path::Path, node_name: &str) -> Result<ParamMap, ConfigError> {
    let name = p.display().to_string();
    let text = std::fs::read_to_string(p)
        .map_err(|e| ConfigError::Layout { source_name: name.clone(), message: format!("cannot read: {e}") })?;
    parse_params_yaml(&text, &name, node_name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One default per parameter: the built-in params file and the `Default` impls of
    /// the typed parameters say the same (a value changed in one only fails here).
    #[test]
    fn every_node_setting_is_described_by_its_comment() {
        let d = default_descriptions();
        assert_eq!(d.get("publish_rate_hz").map(String::as_str), Some("scalar topics, Hz"));
        assert_eq!(d.get("limits.max_speed").map(String::as_str), Some("rad/s (9549 rpm)"));
        assert_eq!(d.get("gear_set.pinion_teeth").map(String::as_str), Some("[T1]"));
        let map = default_map();
        assert!(d.keys().all(|k| map.contains_key(k)), "a description for a key that is not a parameter");
        for k in ["publish_rate_hz", "sample_rate_hz", "use_sim_time", "model", "record.enabled", "scalar_qos"] {
            assert!(d.contains_key(k), "{k} has no description");
        }
    }

    #[test]
    fn the_defaults_are_the_params_file() {
        let map = default_map();
        assert_eq!(model_params(&map).expect("params"), ModelParams::default());
        assert_eq!(step_control(&map).expect("solver"), StepControl::default());
        assert_eq!(model_params(&map).expect("params").blank, GearBlank::default());
    }

    #[test]
    fn a_map_survives_json_with_its_types() {
        let mut m = default_map();
        m.insert("limits.max_acceleration".into(), ParamValue::Double(210.0));
        m.insert("model".into(), ParamValue::String("nltv".into()));
        let back = map_from_json(&map_to_json(&m), "test").expect("round trip");
        assert_eq!(back, m);
        assert!(map_from_json("[1]", "test").is_err());
        assert!(map_from_json("{\"x\": {}}", "test").is_err());
    }

    #[test]
    fn tca_defaults_parse_and_bad_values_name_the_key() {
        let m = default_map();
        let t = tca_params(&m).expect("tca params");
        assert_eq!(t.variant, hypoid_tca::PinionVariant::Synthesized);
        assert!((t.gear.horizontal - 0.085598).abs() < 1e-12 && (t.pinion.ratio_of_roll - 3.9936).abs() < 1e-12);
        let mut bad = m.clone();
        bad.insert("tca.roll_positions".into(), ParamValue::Integer(2));
        let e = tca_params(&bad).expect_err("too few positions").to_string();
        assert!(e.contains("tca.roll_positions"), "{e}");
    }

    #[test]
    fn defaults_parse_and_validate() {
        let m = default_map();
        assert!(m.contains_key("mesh.levels.t113.stiffness"));
        let p = model_params(&m).unwrap();
        assert_eq!(p.mesh.levels.len(), 4);
        assert_eq!(p.blank.gear_teeth, 43);
        assert_eq!(model_kind(&m).unwrap(), ModelKind::Nlti);
        step_control(&m).unwrap();
    }

    #[test]
    fn node_section_overrides_wildcard() {
        let text = "/**:\n  ros__parameters:\n    a: 1.0\n    b: 2\n/ns/hypoid_dynamics:\n  ros__parameters:\n    a: 3.0\nother:\n  ros__parameters:\n    a: 9.0\n";
        let m = parse_params_yaml(text, "t", "hypoid_dynamics").unwrap();
        assert_eq!(m["a"], ParamValue::Double(3.0));
        assert_eq!(m["b"], ParamValue::Integer(2));
    }

    fn with(key: &str, v: ParamValue) -> Result<ModelParams, ConfigError> {
        let mut m = default_map();
        m.insert(key.into(), v);
        model_params(&m)
    }

    #[test]
    fn bad_values_name_the_key() {
        let cases: Vec<(&str, ParamValue, &str)> = vec![
            ("system.pinion_mass", ParamValue::Double(0.0), "must be > 0"),
            ("system.gear_mass", ParamValue::Double(-3.0), "must be > 0"),
            ("system.lateral_support_stiffness", ParamValue::Double(-1.0), "must be > 0"),
            ("system.gear_inertia", ParamValue::Double(f64::NAN), "finite"),
            ("damping.mesh", ParamValue::Double(1.0), "damping ratio must be < 1"),
            ("system.pinion_mass", ParamValue::String("heavy".into()), "expected a number, found string"),
            ("mesh.levels.t113.lte_cos", ParamValue::DoubleArray(vec![]), "lte_"),
        ];
        for (key, v, needle) in cases {
            let e = with(key, v).unwrap_err().to_string();
            assert!(e.contains(key.split('.').next().unwrap()) && e.contains(needle), "{key}: {e}");
        }
        let mut m = default_map();
        m.remove("system.pinion_inertia");
        assert_eq!(model_params(&m).unwrap_err().to_string(), "parameter `system.pinion_inertia`: missing");
    }

    #[test]
    fn empty_lte_series_is_rejected() {
        let mut m = default_map();
        m.insert("mesh.levels.t226.lte_cos".into(), ParamValue::DoubleArray(vec![]));
        m.insert("mesh.levels.t226.lte_sin".into(), ParamValue::DoubleArray(vec![]));
        let e = model_params(&m).unwrap_err().to_string();
        assert!(e.contains("mesh.levels.t226.lte_cos") && e.contains("empty LTE series"), "{e}");
    }

    #[test]
    fn no_sensors_by_default_and_sensor_errors_name_the_key() {
        let m = default_map();
        assert!(sensor_specs(&m, None).expect("default").is_empty());
        let text = "/**:\n  ros__parameters:\n    sensors:\n      names: [acc]\n      acc:\n        kind: accelerometer\n        path: modal\n        modal:\n          frequency_hz: [500.0, 900.0]\n          damping_ratio: [0.02, 0.03]\n          input_participation: [0.1, 0, 0, 0, 0, 0, 0, 0.2, 0, 0, 0, 0]\n          output_participation: [0.3, 0.4]\n";
        let mut map = default_map();
        merge_into(&mut map, parse_params_yaml(text, "t", "hypoid_dynamics").expect("yaml")).expect("merge");
        let s = sensor_specs(&map, None).expect("specs");
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].orders.mesh_orders, vec![1.0, 2.0, 3.0]);
        assert_eq!(s[0].a_weighting, None);
        assert!(!s[0].a_weighted(), "an accelerometer is not A-weighted by default");
        let mut asked = map.clone();
        asked.insert("sensors.acc.a_weighting".into(), ParamValue::Bool(true));
        assert!(sensor_specs(&asked, None).expect("specs")[0].a_weighted());
        let cases: Vec<(&str, ParamValue, &str)> = vec![
            ("sensors.acc.kind", ParamValue::String("geophone".into()), "expected accelerometer"),
            ("sensors.acc.modal.damping_ratio", ParamValue::DoubleArray(vec![0.02]), "has 1 values, expected 2"),
            ("sensors.acc.modal.input_participation", ParamValue::DoubleArray(vec![0.1; 7]), "expected 12"),
            ("sensors.acc.path", ParamValue::String("fir".into()), "expected modal or frf"),
            ("sensors.acc.adc_bits", ParamValue::Integer(40), "must be in 0..=32"),
            ("sensors.acc.noise_rms", ParamValue::Double(-1.0), "must be ≥ 0"),
            ("sensors.acc.shaft_orders", ParamValue::DoubleArray(vec![0.5]), "whole number of cycles"),
            ("sensors.acc.a_weighting", ParamValue::String("yes".into()), "a bool"),
            ("sensors.mic.kind", ParamValue::String("microphone".into()), "not listed in sensors.names"),
        ];
        for (key, v, needle) in cases {
            let mut bad = map.clone();
            bad.insert(key.into(), v);
            let e = sensor_specs(&bad, None).expect_err(key).to_string();
            assert!(e.contains(key) && e.contains(needle), "{key}: {e}");
        }
        // A recording's JSON keeps the names as strings.
        let back = map_from_json(&map_to_json(&map), "t").expect("json");
        assert_eq!(sensor_specs(&back, None).expect("specs").len(), 1);
    }

    #[test]
    fn an_frf_csv_loads_relative_to_the_params_and_its_errors_name_file_and_line() {
        use hypoid_sensors::discrete::Continuous;
        let dir = std::env::temp_dir().join(format!("hypoid_frf_csv_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let m = hypoid_sensors::modal::ModalPath {
            frequency_hz: vec![300.0, 1200.0, 4000.0],
            damping_ratio: vec![0.03, 0.02, 0.02],
            input_participation: vec![[0.1, 0.05, 0.02, 0.08, 0.04, 0.03]; 3],
            output_participation: vec![0.2, 0.3, 0.1],
        };
        let mut csv = String::from("frequency [Hz],pinion_x re,pinion_x im,...\n");
        for k in 0..=600 {
            let f = 20.0 + 20.0 * k as f64;
            let cells: Vec<String> = (0..6)
                .map(|j| {
                    let h = m.response(j, std::f64::consts::TAU * f);
                    format!("{:e},{:e}", h.re, h.im)
                })
                .collect();
            csv += &format!("{f},{}\n", cells.join(","));
        }
        std::fs::write(dir.join("h.csv"), &csv).expect("write");
        let mut map = default_map();
        let set = |map: &mut ParamMap, k: &str, v: ParamValue| {
            map.insert(k.to_string(), v);
        };
        set(&mut map, "sensors.names", ParamValue::StringArray(vec!["acc".into()]));
        set(&mut map, "sensors.acc.kind", ParamValue::String("accelerometer".into()));
        set(&mut map, "sensors.acc.path", ParamValue::String("frf".into()));
        set(&mut map, "sensors.acc.frf.file", ParamValue::String("h.csv".into()));
        set(&mut map, "sensors.acc.frf.poles", ParamValue::Integer(8));
        let specs = sensor_specs(&map, Some(&dir)).expect("specs");
        let bank = hypoid_sensors::SensorBank::new(&specs, 25600.0, 10).expect("bank");
        assert!(bank.report(0).fit_residual < 1e-3, "{:?}", bank.report(0));
        // A corrupt cell: the key, the file and its line.
        std::fs::write(dir.join("h.csv"), csv.replacen("40,", "40,x", 1)).expect("write");
        let e = sensor_specs(&map, Some(&dir)).expect_err("corrupt").to_string();
        assert!(e.contains("sensors.acc.frf.file") && e.contains("h.csv:3:"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn override_values_follow_yaml_rules() {
        assert_eq!(parse_override_value("k", "2.5").unwrap(), ParamValue::Double(2.5));
        assert_eq!(parse_override_value("k", "true").unwrap(), ParamValue::Bool(true));
        assert_eq!(parse_override_value("k", "zstd").unwrap(), ParamValue::String("zstd".into()));
        assert_eq!(parse_override_value("k", "[1.0, 2]").unwrap(), ParamValue::DoubleArray(vec![1.0, 2.0]));
    }
}
