//! `--ros-args` as ROS 2 parses them, and ROS name resolution.
//!
//! Supported: `-p/--param name:=value`, `--params-file FILE`, `-r/--remap from:=to`
//! (including `__ns:=/x` and `__node:=name`), `--log-level [logger:=]level`,
//! `--enable/--disable-rosout-logs`, `--enable/--disable-stdout-logs`, `-e/--enclave NAME`
//! (accepted, warned about: no DDS security here), `--` to end. rcl's
//! `--enable/--disable-external-lib-logs`, `--log-config-file` and `--log-file-name` are
//! accepted and change nothing.
//! Names: `~/x` is private to the node, `x` relative to the namespace, `/x` absolute.

use std::path::PathBuf;

/// Parsed `--ros-args`.
#[derive(Debug, Clone, PartialEq)]
pub struct RosArgs {
    /// Parameter overrides from `-p name:=value`, in order.
    pub params: Vec<(String, String)>,
    /// Files given with `--params-file`, in order.
    pub params_files: Vec<PathBuf>,
    /// Remaps from `-r from:=to`, in order (`__ns` and `__node` not included).
    pub remaps: Vec<(String, String)>,
    /// The namespace from `-r __ns:=/x`, if given.
    pub namespace: Option<String>,
    /// The node name from `-r __node:=name`, if given.
    pub node_name: Option<String>,
    /// The `--log-level` argument as given (`level` or `logger:=level`).
    pub log_level: Option<String>,
    /// Log records to `/rosout` (cleared by `--disable-rosout-logs`).
    pub rosout_logs: bool,
    /// Log records to stderr (cleared by `--disable-stdout-logs`).
    pub stdout_logs: bool,
    /// The SROS2 security enclave from `-e/--enclave` (not used: the node has no DDS
    /// security; a warning says so).
    pub enclave: Option<String>,
}

impl Default for RosArgs {
    fn default() -> Self {
        RosArgs {
            params: vec![],
            params_files: vec![],
            remaps: vec![],
            namespace: None,
            node_name: None,
            log_level: None,
            rosout_logs: true,
            stdout_logs: true,
            enclave: None,
        }
    }
}

/// ROS 2's logger severities (rcutils), as `--log-level` takes them.
pub const LOG_LEVELS: [&str; 6] = ["debug", "info", "warn", "error", "fatal", "unset"];

/// A malformed argument.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--ros-args: {0}")]
pub struct ArgsError(pub String);

fn split_assign(what: &str, s: &str) -> Result<(String, String), ArgsError> {
    s.split_once(":=")
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .filter(|(a, _)| !a.is_empty())
        .ok_or_else(|| ArgsError(format!("{what} `{s}` is not of the form name:=value")))
}

impl RosArgs {
    /// Parse the arguments after the `node` subcommand. Arguments outside a
    /// `--ros-args ... [--]` section are an error (the node takes no others).
    pub fn parse(args: &[String]) -> Result<RosArgs, ArgsError> {
        let mut out = RosArgs::default();
        let mut i = 0;
        let mut in_ros = false;
        while i < args.len() {
            let a = args[i].as_str();
            let mut value = |name: &str| -> Result<String, ArgsError> {
                i += 1;
                args.get(i).cloned().ok_or_else(|| ArgsError(format!("{name} needs a value")))
            };
            match a {
                "--ros-args" => in_ros = true,
                "--" if in_ros => in_ros = false,
                _ if !in_ros => {
                    return Err(ArgsError(format!("unexpected argument `{a}` (node options go after --ros-args)")))
                }
                "-p" | "--param" => out.params.push(split_assign("parameter", &value(a)?)?),
                "--params-file" => out.params_files.push(PathBuf::from(value(a)?)),
                "-r" | "--remap" => {
                    let (from, to) = split_assign("remap", &value(a)?)?;
                    match from.as_str() {
                        "__ns" => {
                            if !to.starts_with('/') {
                                return Err(ArgsError(format!("namespace `{to}` must be absolute")));
                            }
                            out.namespace = Some(to);
                        }
                        "__node" | "__name" => out.node_name = Some(to),
                        _ => out.remaps.push((from, to)),
                    }
                }
                "--log-level" => {
                    let v = value(a)?;
                    let level = v.rsplit(":=").next().unwrap_or(&v);
                    if !LOG_LEVELS.iter().any(|l| l.eq_ignore_ascii_case(level)) {
                        return Err(ArgsError(format!(
                            "--log-level `{v}`: the level must be one of {} (ROS 2's severities, any case)",
                            LOG_LEVELS.join(", ")
                        )));
                    }
                    out.log_level = Some(v)
                }
                "--enable-rosout-logs" => out.rosout_logs = true,
                "--disable-rosout-logs" => out.rosout_logs = false,
                "--enable-stdout-logs" => out.stdout_logs = true,
                "--disable-stdout-logs" => out.stdout_logs = false,
                // rcl's other logging switches: accepted, nothing to change here (external
                // libraries never log to /rosout; no log files are written).
                "--enable-external-lib-logs" | "--disable-external-lib-logs" => {}
                "--log-config-file" | "--log-file-name" => {
                    value(a)?;
                }
                "-e" | "--enclave" => out.enclave = Some(value(a)?),
                other => return Err(ArgsError(format!("unknown ROS argument `{other}`"))),
            }
            i += 1;
        }
        if let Some(n) = &out.node_name {
            check_token(n).map_err(|e| ArgsError(format!("node name `{n}`: {e}")))?;
        }
        if let Some(ns) = &out.namespace {
            for tok in ns.trim_start_matches('/').split('/').filter(|t| !t.is_empty()) {
                check_token(tok).map_err(|e| ArgsError(format!("namespace `{ns}`: {e}")))?;
            }
        }
        Ok(out)
    }
}

/// A node name or namespace token that ROS 2 would refuse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("letters, digits and single underscores, not starting with a digit")]
struct BadToken;

fn check_token(t: &str) -> Result<(), BadToken> {
    let ok = !t.is_empty()
        && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && t.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && !t.contains("__");
    if ok {
        Ok(())
    } else {
        Err(BadToken)
    }
}

/// Resolves ROS names for one node.
#[derive(Debug, Clone, PartialEq)]
pub struct Names {
    /// Namespace, absolute, no trailing slash ("/" for the root).
    pub namespace: String,
    /// Node name (without namespace).
    pub node: String,
    remaps: Vec<(String, String)>,
}

impl Names {
    /// Names for node `node` in `namespace`, with these remaps (`from`, `to`; expanded
    /// against this namespace and node).
    pub fn new(namespace: &str, node: &str, remaps: &[(String, String)]) -> Names {
        let ns = if namespace.len() > 1 { namespace.trim_end_matches('/').to_string() } else { "/".to_string() };
        let mut n = Names { namespace: ns, node: node.to_string(), remaps: vec![] };
        n.remaps = remaps.iter().map(|(f, t)| (n.expand(f), n.expand(t))).collect();
        n
    }

    /// Fully qualified node name, e.g. `/hypoid_dynamics` or `/bench/hypoid_dynamics`.
    pub fn fqn(&self) -> String {
        self.expand("~")
    }

    /// Expand `~`, relative and absolute names to an absolute one (no remapping).
    pub fn expand(&self, name: &str) -> String {
        let ns = if self.namespace == "/" { "" } else { self.namespace.as_str() };
        if name == "~" {
            format!("{ns}/{}", self.node)
        } else if let Some(rest) = name.strip_prefix("~/") {
            format!("{ns}/{}/{rest}", self.node)
        } else if name.starts_with('/') {
            name.to_string()
        } else {
            format!("{ns}/{name}")
        }
    }

    /// The absolute name after remapping.
    pub fn resolve(&self, name: &str) -> String {
        let abs = self.expand(name);
        self.remaps.iter().find(|(f, _)| *f == abs).map(|(_, t)| t.clone()).unwrap_or(abs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(s: &[&str]) -> Vec<String> {
        s.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn parses_ros_args() {
        let a = RosArgs::parse(&v(&[
            "--ros-args",
            "-p",
            "publish_rate_hz:=500.0",
            "--params-file",
            "p.yaml",
            "-r",
            "__ns:=/bench",
            "-r",
            "__node:=axle",
            "-r",
            "~/mesh_force:=/nvh/force",
            "--log-level",
            "debug",
        ]))
        .unwrap();
        assert_eq!(a.params, vec![("publish_rate_hz".into(), "500.0".into())]);
        assert_eq!(a.params_files, vec![PathBuf::from("p.yaml")]);
        assert_eq!(a.namespace.as_deref(), Some("/bench"));
        assert_eq!(a.node_name.as_deref(), Some("axle"));
        let n = Names::new("/bench", "axle", &a.remaps);
        assert_eq!(n.fqn(), "/bench/axle");
        assert_eq!(n.resolve("~/mesh_force"), "/nvh/force");
        assert_eq!(n.resolve("~/waveform"), "/bench/axle/waveform");
        assert_eq!(n.resolve("/diagnostics"), "/diagnostics");
        assert_eq!(
            Names::new("/", "hypoid_dynamics", &[]).resolve("~/cmd/input_speed"),
            "/hypoid_dynamics/cmd/input_speed"
        );
    }

    #[test]
    fn rejects_malformed() {
        for bad in [
            &["-p", "x:=1"][..],
            &["--ros-args", "-p", "x=1"],
            &["--ros-args", "-p"],
            &["--ros-args", "--frob"],
            &["--ros-args", "-r", "__ns:=rel"],
            &["--ros-args", "-r", "__node:=9x"],
            &["--ros-args", "--log-level", "chatty"],
            &["--ros-args", "--log-level", "rclrs:=loud"],
        ] {
            assert!(RosArgs::parse(&v(bad)).is_err(), "{bad:?}");
        }
        for good in ["DEBUG", "warn", "hypoid_dynamics:=Fatal"] {
            let a = RosArgs::parse(&v(&["--ros-args", "--log-level", good])).expect(good);
            assert_eq!(a.log_level.as_deref(), Some(good));
        }
    }
}
