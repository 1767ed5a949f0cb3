//! The ROS 2 command line, read as rcl reads it: everything between `--ros-args` and `--` (or
//! the end) is ROS's, the rest the program's own. What is understood:
//!
//! - `-r` / `--remap FROM:=TO`, optionally for one node only (`NODE:FROM:=TO`): `__ns` and
//!   `__node` move and rename a node, any other name remaps a topic (resolved against the node's
//!   namespace first, as rcl does);
//! - `-p` / `--param NAME:=VALUE`, the value read as YAML (`10` an integer, `10.0` a double,
//!   `true` a bool, `[a, b]` an array, anything else a string);
//! - `--params-file FILE`, YAML in the rcl layout (`/**:` or a node's name, then
//!   `ros__parameters:`), nested names joined with dots;
//! - `-e` / `--enclave NAME`, the SROS2 enclave (`crate::security`);
//! - `--log-level LEVEL` (or `NAME:=LEVEL`), and the flags rcl accepts that change nothing here
//!   (`--enable-rosout-logs`, `--disable-stdout-logs`, ...), accepted and ignored.
//!
//! Parameter sources apply in the order they stand on the command line, a later one winning, as
//! rcl applies them. Anything else after `--ros-args` is refused with the argument named.

use crate::Error;
use ros2_client::parameters::{ParameterType, ParameterValue};
use std::path::{Path, PathBuf};

/// One `-r` rule.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Remap {
    /// The node it is for (`NODE:FROM:=TO`); `None`: every node of the process.
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

/// Where a parameter value came from, in command-line order.
#[derive(Clone, Debug, PartialEq)]
enum ParamSource {
    /// `-p NAME:=VALUE`: for every node.
    Assignment { name: String, value: ParameterValue },
    /// `--params-file`: its rules, already read.
    File { path: PathBuf, rules: Vec<FileRule> },
}

/// A node pattern of a params file and the values under its `ros__parameters`.
#[derive(Clone, Debug, PartialEq)]
struct FileRule {
    pattern: String,
    values: Vec<(String, ParameterValue)>,
}

/// The ROS part of a command line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    pub remaps: Vec<Remap>,
    sources: Vec<ParamSource>,
    /// `--log-level`: the default level, then per logger.
    pub log_levels: Vec<(Option<String>, String)>,
    /// `-e` / `--enclave`: the SROS2 enclave of the process's participant (the last one given).
    pub enclave: Option<String>,
}

/// A parameter a node declares: its name, its default (which fixes its type) and what it means.
#[derive(Clone, Debug)]
pub struct Declared {
    pub name: &'static str,
    pub default: ParameterValue,
    pub description: &'static str,
}

/// Where a node stands after the remaps: its namespace and its name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodePlace {
    pub namespace: String,
    pub name: String,
}

impl NodePlace {
    /// `/ns/name`.
    pub fn fully_qualified(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.name)
        } else {
            format!("{}/{}", self.namespace, self.name)
        }
    }
}

impl RosArgs {
    /// Splits `args` (without the program name) into the program's own arguments and the ROS
    /// part, reading every params file named. Errors name the argument.
    pub fn split(args: impl IntoIterator<Item = String>) -> Result<(Vec<String>, RosArgs), Error> {
        let mut own = Vec::new();
        let mut ros = RosArgs::default();
        let mut it = args.into_iter();
        let mut in_ros = false;
        while let Some(a) = it.next() {
            if !in_ros {
                if a == "--ros-args" {
                    in_ros = true;
                } else {
                    own.push(a);
                }
                continue;
            }
            let mut value_of = |flag: &str| {
                it.next().ok_or_else(|| Error::RosArgument {
                    arg: flag.to_string(),
                    reason: "needs a value".into(),
                })
            };
            match a.as_str() {
                "--" => in_ros = false,
                "--ros-args" => {}
                "-r" | "--remap" => {
                    let rule = value_of(&a)?;
                    ros.remaps.push(parse_remap(&rule)?);
                }
                "-p" | "--param" => {
                    let rule = value_of(&a)?;
                    let (name, value) = split_assignment(&rule).ok_or_else(|| bad(&a, &rule))?;
                    if name.is_empty() || name.contains(':') {
                        return Err(bad(&a, &rule));
                    }
                    ros.sources.push(ParamSource::Assignment {
                        name: name.to_string(),
                        value: parse_value(value).map_err(|reason| Error::RosArgument {
                            arg: format!("{a} {rule}"),
                            reason,
                        })?,
                    });
                }
                "--params-file" => {
                    let path = PathBuf::from(value_of(&a)?);
                    let rules = read_params_file(&path)?;
                    ros.sources.push(ParamSource::File { path, rules });
                }
                "--log-level" => {
                    let v = value_of(&a)?;
                    let level = match split_assignment(&v) {
                        Some((logger, level)) => (Some(logger.to_string()), level.to_string()),
                        None => (None, v.clone()),
                    };
                    let known = ["debug", "info", "warn", "error", "fatal", "unset"];
                    if !known.contains(&level.1.to_ascii_lowercase().as_str()) {
                        return Err(Error::RosArgument {
                            arg: format!("{a} {v}"),
                            reason: format!("the level is one of {}", known.join(", ")),
                        });
                    }
                    ros.log_levels.push(level);
                }
                "-e" | "--enclave" => {
                    ros.enclave = Some(value_of(&a)?);
                }
                "--log-config-file" | "--log-file-name" => {
                    value_of(&a)?;
                }
                "--enable-rosout-logs"
                | "--disable-rosout-logs"
                | "--enable-stdout-logs"
                | "--disable-stdout-logs"
                | "--enable-external-lib-logs"
                | "--disable-external-lib-logs" => {}
                _ => {
                    return Err(Error::RosArgument {
                        arg: a,
                        reason: "not a ROS argument (-r, -p, --params-file, --log-level, ...)"
                            .into(),
                    });
                }
            }
        }
        Ok((own, ros))
    }

    /// Where a node of default namespace `namespace` and name `name` stands after the
    /// `__ns` and `__node` remaps (a rule for this node by its default name beats one for
    /// every node).
    pub fn place(&self, namespace: &str, name: &str) -> NodePlace {
        let pick = |key: &str| {
            let mine = self
                .remaps
                .iter()
                .rev()
                .find(|r| r.from == key && r.node.as_deref() == Some(name));
            mine.or_else(|| {
                self.remaps
                    .iter()
                    .rev()
                    .find(|r| r.from == key && r.node.is_none())
            })
            .map(|r| r.to.clone())
        };
        let namespace = match pick("__ns") {
            Some(ns) if ns.starts_with('/') => ns.trim_end_matches('/').to_string(),
            Some(ns) => format!("{}/{}", namespace.trim_end_matches('/'), ns),
            None => namespace.to_string(),
        };
        NodePlace {
            namespace: if namespace.is_empty() {
                "/".into()
            } else {
                namespace
            },
            name: pick("__node").unwrap_or_else(|| name.to_string()),
        }
    }

    /// Whether any `__ns` or `__node` remap is given (a process of several nodes of one name
    /// cannot take them for every node).
    pub fn moves_nodes(&self) -> bool {
        self.remaps
            .iter()
            .any(|r| r.from == "__ns" || r.from == "__node")
    }

    /// The topic `topic` (absolute, or relative to the node's namespace) of the node at
    /// `place` (whose default name was `default_name`) after the topic remaps; the last
    /// matching rule wins.
    pub fn topic(&self, place: &NodePlace, default_name: &str, topic: &str) -> String {
        let resolved = resolve(&place.namespace, topic);
        let rule = self.remaps.iter().rev().find(|r| {
            !r.from.starts_with("__")
                && r.node
                    .as_deref()
                    .is_none_or(|n| n == default_name || n == place.name)
                && resolve(&place.namespace, &r.from) == resolved
        });
        match rule {
            Some(r) => resolve(&place.namespace, &r.to),
            None => resolved,
        }
    }

    /// The values of the node at `place` for its `declared` parameters: each default, then
    /// every source that names it, in order. An undeclared name or a value of another type is
    /// refused with its name (an integer is taken for a double: `-p idle_timeout:=20`).
    pub fn parameters(
        &self,
        place: &NodePlace,
        declared: &[Declared],
    ) -> Result<Vec<(String, ParameterValue)>, Error> {
        let mut values: Vec<(String, ParameterValue)> = declared
            .iter()
            .map(|d| (d.name.to_string(), d.default.clone()))
            .collect();
        let fqn = place.fully_qualified();
        let mut set = |name: &str, value: &ParameterValue, origin: &str| -> Result<(), Error> {
            let Some(d) = declared.iter().position(|d| d.name == name) else {
                return Err(Error::Parameter {
                    node: fqn.clone(),
                    name: name.to_string(),
                    reason: format!(
                        "not a parameter of this node ({origin}); its parameters are {}",
                        declared
                            .iter()
                            .map(|d| d.name)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                });
            };
            values[d].1 = coerce(&declared[d].default, value).ok_or_else(|| Error::Parameter {
                node: fqn.clone(),
                name: name.to_string(),
                reason: format!(
                    "is {}, and {origin} gives {} {}",
                    type_name(declared[d].default.to_parameter_type()),
                    type_name(value.to_parameter_type()),
                    show(value)
                ),
            })?;
            Ok(())
        };
        for s in &self.sources {
            match s {
                ParamSource::Assignment { name, value } => set(name, value, "-p")?,
                ParamSource::File { path, rules } => {
                    let origin = path.display().to_string();
                    for r in rules.iter().filter(|r| pattern_matches(&r.pattern, &fqn)) {
                        for (name, value) in &r.values {
                            set(name, value, &origin)?;
                        }
                    }
                }
            }
        }
        Ok(values)
    }
}

fn bad(flag: &str, rule: &str) -> Error {
    Error::RosArgument {
        arg: format!("{flag} {rule}"),
        reason: "expected NAME:=VALUE".into(),
    }
}

fn split_assignment(s: &str) -> Option<(&str, &str)> {
    s.split_once(":=")
}

fn parse_remap(rule: &str) -> Result<Remap, Error> {
    let (lhs, to) = split_assignment(rule).ok_or_else(|| bad("-r", rule))?;
    // `NODE:FROM`: a single colon before the `:=` names the node (rcl's syntax).
    let (node, from) = match lhs.split_once(':') {
        Some((n, f)) => (Some(n.to_string()), f.to_string()),
        None => (None, lhs.to_string()),
    };
    if from.is_empty() || to.is_empty() {
        return Err(bad("-r", rule));
    }
    if from == "__node" && to.contains('/') {
        return Err(Error::RosArgument {
            arg: format!("-r {rule}"),
            reason: "a node name has no '/' (move it with __ns)".into(),
        });
    }
    Ok(Remap {
        node,
        from,
        to: to.to_string(),
    })
}

/// `name` resolved against namespace `ns`: absolute names stay, `~` is not offered.
fn resolve(ns: &str, name: &str) -> String {
    if name.starts_with('/') {
        name.to_string()
    } else if ns == "/" {
        format!("/{name}")
    } else {
        format!("{ns}/{name}")
    }
}

/// rcl's node-name patterns of a params file: `/**` (any namespace depth), `*` (one token), a
/// name without the leading slash taken from the root.
fn pattern_matches(pattern: &str, fqn: &str) -> bool {
    let pattern = pattern.strip_prefix('/').unwrap_or(pattern);
    let p: Vec<&str> = pattern.split('/').filter(|t| !t.is_empty()).collect();
    let n: Vec<&str> = fqn.split('/').filter(|t| !t.is_empty()).collect();
    fn go(p: &[&str], n: &[&str]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(&"**"), _) => go(&p[1..], n) || (!n.is_empty() && go(p, &n[1..])),
            (Some(&t), Some(&m)) if t == "*" || t == m => go(&p[1..], &n[1..]),
            _ => false,
        }
    }
    go(&p, &n)
}

fn type_name(t: ParameterType) -> &'static str {
    match t {
        ParameterType::NotSet => "not set",
        ParameterType::Bool => "a bool",
        ParameterType::Integer => "an integer",
        ParameterType::Double => "a double",
        ParameterType::String => "a string",
        ParameterType::ByteArray => "a byte array",
        ParameterType::BoolArray => "a bool array",
        ParameterType::IntegerArray => "an integer array",
        ParameterType::DoubleArray => "a double array",
        ParameterType::StringArray => "a string array",
    }
}

fn show(v: &ParameterValue) -> String {
    match v {
        ParameterValue::String(s) => format!("{s:?}"),
        ParameterValue::Boolean(b) => b.to_string(),
        ParameterValue::Integer(i) => i.to_string(),
        ParameterValue::Double(d) => d.to_string(),
        other => format!("{other:?}"),
    }
}

/// `value` as the type of `default`, if it is that type (an integer or integer array also
/// reads as a double or double array, without loss below 2^53; an empty array as any array).
pub(crate) fn coerce(default: &ParameterValue, value: &ParameterValue) -> Option<ParameterValue> {
    use ParameterValue as V;
    let exact = |i: i64| (i.unsigned_abs() <= 1 << 53).then_some(i as f64);
    Some(match (default, value) {
        (V::Double(_), V::Integer(i)) => V::Double(exact(*i)?),
        (V::DoubleArray(_), V::IntegerArray(a)) => {
            V::DoubleArray(a.iter().map(|&i| exact(i)).collect::<Option<_>>()?)
        }
        (d, v) if is_array(d) && is_empty_array(v) => match d {
            V::BooleanArray(_) => V::BooleanArray(vec![]),
            V::IntegerArray(_) => V::IntegerArray(vec![]),
            V::DoubleArray(_) => V::DoubleArray(vec![]),
            V::StringArray(_) => V::StringArray(vec![]),
            _ => V::ByteArray(vec![]),
        },
        (d, v) if d.to_parameter_type() == v.to_parameter_type() => v.clone(),
        _ => return None,
    })
}

fn is_array(v: &ParameterValue) -> bool {
    use ParameterValue as V;
    matches!(
        v,
        V::ByteArray(_)
            | V::BooleanArray(_)
            | V::IntegerArray(_)
            | V::DoubleArray(_)
            | V::StringArray(_)
    )
}

fn is_empty_array(v: &ParameterValue) -> bool {
    use ParameterValue as V;
    match v {
        V::ByteArray(a) => a.is_empty(),
        V::BooleanArray(a) => a.is_empty(),
        V::IntegerArray(a) => a.is_empty(),
        V::DoubleArray(a) => a.is_empty(),
        V::StringArray(a) => a.is_empty(),
        _ => false,
    }
}

/// A `-p` value: one YAML scalar or flow sequence.
fn parse_value(text: &str) -> Result<ParameterValue, String> {
    let docs = yaml_rust2::YamlLoader::load_from_str(text).map_err(|e| e.to_string())?;
    match docs.first() {
        // An empty value is the empty string, as rcl reads `-p name:=`.
        None => Ok(ParameterValue::String(String::new())),
        Some(y) => from_yaml(y),
    }
}

fn from_yaml(y: &yaml_rust2::Yaml) -> Result<ParameterValue, String> {
    use ParameterValue as V;
    use yaml_rust2::Yaml as Y;
    Ok(match y {
        Y::Boolean(b) => V::Boolean(*b),
        Y::Integer(i) => V::Integer(*i),
        Y::Real(_) => V::Double(y.as_f64().ok_or("not a number")?),
        Y::String(s) => V::String(s.clone()),
        Y::Array(a) => {
            let items: Vec<V> = a.iter().map(from_yaml).collect::<Result<_, _>>()?;
            let all = |t: ParameterType| items.iter().all(|v| v.to_parameter_type() == t);
            if items.is_empty() {
                V::StringArray(vec![])
            } else if all(ParameterType::Bool) {
                V::BooleanArray(
                    items
                        .iter()
                        .map(|v| matches!(v, V::Boolean(true)))
                        .collect(),
                )
            } else if all(ParameterType::Integer) {
                V::IntegerArray(
                    items
                        .iter()
                        .map(|v| if let V::Integer(i) = v { *i } else { 0 })
                        .collect(),
                )
            } else if items
                .iter()
                .all(|v| matches!(v, V::Double(_) | V::Integer(_)))
            {
                V::DoubleArray(
                    items
                        .iter()
                        .map(|v| match v {
                            V::Double(d) => *d,
                            V::Integer(i) => *i as f64,
                            _ => 0.0,
                        })
                        .collect(),
                )
            } else if all(ParameterType::String) {
                V::StringArray(
                    items
                        .iter()
                        .map(|v| {
                            if let V::String(s) = v {
                                s.clone()
                            } else {
                                String::new()
                            }
                        })
                        .collect(),
                )
            } else {
                return Err("an array holds values of one type".into());
            }
        }
        Y::Null => return Err("no value (null)".into()),
        Y::Hash(_) => return Err("a mapping is not a parameter value".into()),
        Y::Alias(_) | Y::BadValue => return Err("not a value".into()),
    })
}

/// The rules of a params file: every `ros__parameters` mapping, under the node path of the
/// keys above it.
fn read_params_file(path: &Path) -> Result<Vec<FileRule>, Error> {
    let fail = |reason: String| Error::ParamsFile {
        path: path.to_path_buf(),
        reason,
    };
    let text = std::fs::read_to_string(path).map_err(|e| fail(e.to_string()))?;
    let docs = yaml_rust2::YamlLoader::load_from_str(&text).map_err(|e| fail(e.to_string()))?;
    let mut rules = Vec::new();
    for d in &docs {
        collect_rules(d, "", &mut rules).map_err(&fail)?;
    }
    if rules.is_empty() {
        return Err(fail(
            "no `ros__parameters` (the layout is NODE: ros__parameters: NAME: VALUE)".into(),
        ));
    }
    Ok(rules)
}

fn collect_rules(
    y: &yaml_rust2::Yaml,
    node: &str,
    rules: &mut Vec<FileRule>,
) -> Result<(), String> {
    let yaml_rust2::Yaml::Hash(h) = y else {
        return Err(format!("under {node:?}: expected a mapping"));
    };
    for (k, v) in h {
        let key = k
            .as_str()
            .ok_or_else(|| format!("under {node:?}: a key is not a string"))?;
        if key == "ros__parameters" {
            let mut values = Vec::new();
            flatten(v, "", &mut values).map_err(|e| format!("{node}: ros__parameters: {e}"))?;
            rules.push(FileRule {
                pattern: if node.is_empty() {
                    "/**".into()
                } else {
                    node.into()
                },
                values,
            });
        } else {
            let path = format!("{}/{}", node, key.trim_matches('/'));
            collect_rules(v, &path, rules)?;
        }
    }
    Ok(())
}

fn flatten(
    y: &yaml_rust2::Yaml,
    prefix: &str,
    out: &mut Vec<(String, ParameterValue)>,
) -> Result<(), String> {
    match y {
        yaml_rust2::Yaml::Hash(h) => {
            for (k, v) in h {
                let key = k.as_str().ok_or("a parameter name is not a string")?;
                let name = if prefix.is_empty() {
                    key.to_string()
                } else {
                    format!("{prefix}.{key}")
                };
                flatten(v, &name, out)?;
            }
            Ok(())
        }
        _ => {
            let value = from_yaml(y).map_err(|e| format!("{prefix}: {e}"))?;
            out.push((prefix.to_string(), value));
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ParameterValue as V;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    fn declared() -> Vec<Declared> {
        vec![
            Declared {
                name: "bundle",
                default: V::String(String::new()),
                description: "",
            },
            Declared {
                name: "idle_timeout",
                default: V::Double(10.0),
                description: "",
            },
            Declared {
                name: "use_sim_time",
                default: V::Boolean(false),
                description: "",
            },
            Declared {
                name: "slots",
                default: V::StringArray(vec![]),
                description: "",
            },
        ]
    }

    #[test]
    fn ros_arguments_are_split_from_the_programs_own() {
        let (own, ros) = RosArgs::split(args(
            "--bundle a.st --ros-args -r __ns:=/robot7 -p idle_timeout:=2.5 -- --slot rover_1 --ros-args -r cmd:=/x",
        ))
        .unwrap();
        assert_eq!(own, args("--bundle a.st --slot rover_1"));
        assert_eq!(ros.remaps.len(), 2);
        assert_eq!(
            ros.remaps[1],
            Remap {
                node: None,
                from: "cmd".into(),
                to: "/x".into()
            }
        );
        assert_eq!(
            ros.sources,
            vec![ParamSource::Assignment {
                name: "idle_timeout".into(),
                value: V::Double(2.5)
            }]
        );
    }

    #[test]
    fn values_read_as_yaml() {
        assert_eq!(parse_value("10").unwrap(), V::Integer(10));
        assert_eq!(parse_value("10.0").unwrap(), V::Double(10.0));
        assert_eq!(parse_value("true").unwrap(), V::Boolean(true));
        assert_eq!(parse_value("rover_3").unwrap(), V::String("rover_3".into()));
        assert_eq!(parse_value("'10'").unwrap(), V::String("10".into()));
        assert_eq!(parse_value("").unwrap(), V::String(String::new()));
        assert_eq!(
            parse_value("[rover_0, comms_1]").unwrap(),
            V::StringArray(vec!["rover_0".into(), "comms_1".into()])
        );
        assert_eq!(
            parse_value("[1, 2.5]").unwrap(),
            V::DoubleArray(vec![1.0, 2.5])
        );
        assert!(parse_value("[1, a]").is_err());
    }

    #[test]
    fn unknown_and_malformed_arguments_are_refused_by_name() {
        for (line, arg) in [
            ("--ros-args --frobnicate", "--frobnicate"),
            ("--ros-args -p idle_timeout", "-p idle_timeout"),
            ("--ros-args -r nocolon", "-r nocolon"),
            ("--ros-args -r __node:=a/b", "-r __node:=a/b"),
            ("--ros-args -p", "-p"),
            ("--ros-args --log-level loud", "--log-level loud"),
        ] {
            match RosArgs::split(args(line)) {
                Err(Error::RosArgument { arg: a, .. }) => assert_eq!(a, arg, "{line}"),
                other => panic!("{line}: {other:?}"),
            }
        }
    }

    #[test]
    fn ns_and_node_remaps_place_the_node_and_node_specific_rules_win() {
        let (_, ros) = RosArgs::split(args(
            "--ros-args -r __ns:=/robot7 -r mcaa_sim:__ns:=/sim -r mcaa_agent:__node:=brain",
        ))
        .unwrap();
        let agent = ros.place("/rover_3", "mcaa_agent");
        assert_eq!(agent.fully_qualified(), "/robot7/brain");
        assert_eq!(
            ros.place("/", "mcaa_sim").fully_qualified(),
            "/sim/mcaa_sim"
        );
        // A relative namespace goes under the default one.
        let (_, ros) = RosArgs::split(args("--ros-args -r __ns:=fleet")).unwrap();
        assert_eq!(
            ros.place("/rover_3", "mcaa_agent").fully_qualified(),
            "/rover_3/fleet/mcaa_agent"
        );
        assert_eq!(
            RosArgs::default().place("/", "mcaa_sim").fully_qualified(),
            "/mcaa_sim"
        );
    }

    #[test]
    fn topics_resolve_in_the_namespace_then_remap() {
        let (_, ros) = RosArgs::split(args(
            "--ros-args -r __ns:=/robot7 -r observation:=obs_raw -r other_node:action:=/nope",
        ))
        .unwrap();
        let place = ros.place("/rover_3", "mcaa_agent");
        assert_eq!(
            ros.topic(&place, "mcaa_agent", "observation"),
            "/robot7/obs_raw"
        );
        assert_eq!(ros.topic(&place, "mcaa_agent", "action"), "/robot7/action");
        assert_eq!(ros.topic(&place, "mcaa_agent", "/clock"), "/clock");
        // An absolute rule matches the resolved name.
        let (_, ros) = RosArgs::split(args("--ros-args -r /rover_0/observation:=/r0/obs")).unwrap();
        let sim = ros.place("/", "mcaa_sim");
        assert_eq!(
            ros.topic(&sim, "mcaa_sim", "/rover_0/observation"),
            "/r0/obs"
        );
    }

    #[test]
    fn parameters_apply_in_order_and_are_typed() {
        let dir = std::env::temp_dir().join(format!("mcaa-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("p.yaml");
        std::fs::write(
            &file,
            "/**:\n  ros__parameters:\n    bundle: all.st\n    idle_timeout: 30\n\
             rover_3:\n  mcaa_agent:\n    ros__parameters:\n      bundle: mine.st\n\
             /comms_0/mcaa_agent:\n  ros__parameters:\n    bundle: theirs.st\n",
        )
        .unwrap();
        let line = format!(
            "--ros-args -p idle_timeout:=5.0 --params-file {} -p use_sim_time:=true",
            file.display()
        );
        let (_, ros) = RosArgs::split(args(&line)).unwrap();
        let place = ros.place("/rover_3", "mcaa_agent");
        let got = ros.parameters(&place, &declared()).unwrap();
        assert_eq!(
            got,
            vec![
                ("bundle".to_string(), V::String("mine.st".into())),
                // The file comes after `-p` and wins; its integer 30 reads as a double.
                ("idle_timeout".to_string(), V::Double(30.0)),
                ("use_sim_time".to_string(), V::Boolean(true)),
                ("slots".to_string(), V::StringArray(vec![])),
            ]
        );
        let other = ros.place("/rover_4", "mcaa_agent");
        assert_eq!(
            ros.parameters(&other, &declared()).unwrap()[0].1,
            V::String("all.st".into())
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn undeclared_and_ill_typed_parameters_are_refused_by_name() {
        let place = RosArgs::default().place("/rover_3", "mcaa_agent");
        for (line, name, needle) in [
            (
                "--ros-args -p idle_timout:=5.0",
                "idle_timout",
                "not a parameter",
            ),
            (
                "--ros-args -p idle_timeout:=soon",
                "idle_timeout",
                "is a double",
            ),
            ("--ros-args -p use_sim_time:=1", "use_sim_time", "is a bool"),
            ("--ros-args -p slots:=[1,2]", "slots", "a string array"),
        ] {
            let (_, ros) = RosArgs::split(args(line)).unwrap();
            match ros.parameters(&place, &declared()) {
                Err(Error::Parameter {
                    node,
                    name: n,
                    reason,
                }) => {
                    assert_eq!(node, "/rover_3/mcaa_agent");
                    assert_eq!(n, name, "{line}");
                    assert!(reason.contains(needle), "{line}: {reason}");
                }
                other => panic!("{line}: {other:?}"),
            }
        }
    }

    #[test]
    fn params_file_patterns_match_as_rcl_does() {
        assert!(pattern_matches("/**", "/a/b/c"));
        assert!(pattern_matches("/**", "/c"));
        assert!(pattern_matches("/*/mcaa_agent", "/rover_1/mcaa_agent"));
        assert!(!pattern_matches("/*/mcaa_agent", "/mcaa_agent"));
        assert!(pattern_matches("/**/mcaa_agent", "/mcaa_agent"));
        assert!(pattern_matches("rover_1/mcaa_agent", "/rover_1/mcaa_agent"));
        assert!(!pattern_matches(
            "/rover_1/mcaa_agent",
            "/rover_2/mcaa_agent"
        ));
        assert!(!pattern_matches("/rover_1", "/rover_1/mcaa_agent"));
    }

    #[test]
    fn a_params_file_without_ros_parameters_is_refused() {
        let dir = std::env::temp_dir().join(format!("mcaa-params-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("p.yaml");
        std::fs::write(&file, "bundle: a.st\n").unwrap();
        let line = format!("--ros-args --params-file {}", file.display());
        assert!(matches!(
            RosArgs::split(args(&line)),
            Err(Error::ParamsFile { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
