//! The launch files of `launch/` (Python, launch_ros), without launch_ros: Jazzy's launch and
//! launch_ros are not on PyPI (no `ros-jazzy-launch*` wheels, unlike rclpy), so they cannot be
//! installed here. Each file is read with Python's `ast`: its declared arguments, its one
//! launch_ros `Node` (name, namespace, executable), and the commands it builds, its own
//! functions run for given launch arguments. Those commands, with what launch_ros appends to a
//! Node's (`--ros-args -r __node:=NAME -r __ns:=NS --params-file FILE`), then run for real: the
//! team plays its episodes, and a robot's agent drives its slot from its namespace.

use crate::common;
use serde_json::{Value, json};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const TEAM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/launch/team.launch.py");
const ROBOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/launch/robot.launch.py");

/// `python -c READ_LAUNCH FILE CASES`: what the file declares and what its node runs for each
/// case (a JSON object of launch arguments), as one JSON object.
const READ_LAUNCH: &str = r#"
# What a launch file declares and what its node would run, from its source alone (no launch,
# no launch_ros): argv = FILE CASES_JSON. The table constants (ARGUMENTS, CHOICES, DEFAULT_FROM)
# are read with ast.literal_eval; the module's own functions are run (without its launch
# imports) and the keywords of its one launch_ros Node(...) call evaluated with `cfg`, the
# launch configurations as launch would give them for each case: the declared defaults, a
# DEFAULT_FROM argument the value of the one it names, the case's values over them.
import ast, json, sys

path, cases = sys.argv[1], json.loads(sys.argv[2])
tree = ast.parse(open(path).read(), path)
consts, imports, module = {}, [], []
for st in tree.body:
    if isinstance(st, ast.ImportFrom):
        imports.append([st.module, sorted(a.name for a in st.names)])
    elif isinstance(st, ast.Import):
        imports.append([None, sorted(a.name for a in st.names)])
        module.append(st)
    elif isinstance(st, ast.Assign) and len(st.targets) == 1 and isinstance(st.targets[0], ast.Name):
        consts[st.targets[0].id] = ast.literal_eval(st.value)
        module.append(st)
    elif isinstance(st, ast.FunctionDef):
        module.append(st)
    elif not (isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant)):
        sys.exit(f'unexpected top-level statement on line {st.lineno}: {ast.unparse(st)}')
functions = {st.name: st for st in tree.body if isinstance(st, ast.FunctionDef)}
scope = {}
exec(compile(ast.Module(body=module, type_ignores=[]), path, 'exec'), scope)

def calls(node, name):
    return [c for c in ast.walk(node) if isinstance(c, ast.Call)
            and isinstance(c.func, ast.Name) and c.func.id == name]

nodes = calls(tree, 'Node')
assert len(nodes) == 1, f'{len(nodes)} Node(...) calls'
node = nodes[0]
opaque = [f for f in functions.values() if node in list(ast.walk(f))][0]
gen = functions['generate_launch_description']
out = {
    'imports': imports,
    'arguments': consts['ARGUMENTS'],
    'choices': consts.get('CHOICES', {}),
    'default_from': consts.get('DEFAULT_FROM', {}),
    'declares': [ast.unparse(c) for c in calls(gen, 'DeclareLaunchArgument')],
    'returns': [ast.unparse(r.value) for r in ast.walk(gen) if isinstance(r, ast.Return)],
    'opaque': opaque.name,
    'opaque_cfg': ast.unparse(opaque.body[0]),
    'node_keywords': {k.arg: ast.unparse(k.value) for k in node.keywords},
    'cases': [],
}
for case in cases:
    cfg = {}
    for name, default, _ in consts['ARGUMENTS']:
        if name in case:
            cfg[name] = case[name]
        elif name in out['default_from']:
            cfg[name] = case.get(out['default_from'][name], cfg.get(out['default_from'][name]))
        elif default is not None:
            cfg[name] = default
        else:
            sys.exit(f'missing required argument {name!r}')
        choices = out['choices'].get(name)
        if choices is not None and cfg[name] not in choices:
            sys.exit(f'argument {name!r}: {cfg[name]!r} is not one of {choices}')
    unknown = set(case) - set(cfg)
    if unknown:
        sys.exit(f'undeclared arguments {sorted(unknown)}')
    env = dict(scope, cfg=cfg)
    out['cases'].append({k.arg: eval(compile(ast.Expression(k.value), path, 'eval'), env)
                         for k in node.keywords
                         if k.arg in ('executable', 'name', 'namespace', 'arguments', 'parameters')})
print(json.dumps(out))
"#;

/// Any Python 3.9 or later (`ast.unparse`): nothing but the standard library is imported.
fn python() -> &'static str {
    ["python3.11", "python3"]
        .into_iter()
        .find(|p| {
            Command::new(p)
                .args(["-c", "import sys; assert sys.version_info >= (3, 9)"])
                .status()
                .is_ok_and(|s| s.success())
        })
        .expect("Python 3.9 or later is needed to read the launch files")
}

/// What `file` declares, and its node for each of `cases`.
fn read_launch(file: &str, cases: Value) -> Value {
    let out = Command::new(python())
        .args(["-c", READ_LAUNCH, file, &cases.to_string()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "reading {file}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The declared arguments as (name, default) pairs, `None` for a required one.
fn defaults(seen: &Value) -> Vec<(String, Option<String>)> {
    seen["arguments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            (
                a[0].as_str().unwrap().to_string(),
                a[1].as_str().map(str::to_string),
            )
        })
        .collect()
}

fn strings(v: &Value) -> Vec<&str> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect()
}

/// The ROS arguments launch_ros (Jazzy, 0.26) appends to a Node's command: `--ros-args`, then
/// `-r __node:=NAME` if named, `-r __ns:=/NS` if in a namespace (made absolute), then one
/// `--params-file` per parameter dictionary, written as `/NS/NAME: ros__parameters: ...`.
fn launch_ros_arguments(node: &Value, dir: &Path) -> Vec<String> {
    let mut args = vec!["--ros-args".to_string()];
    let name = node["name"].as_str();
    if let Some(name) = name {
        args.extend(["-r".into(), format!("__node:={name}")]);
    }
    let ns = node["namespace"].as_str().map(|ns| {
        if ns.starts_with('/') {
            ns.to_string()
        } else {
            format!("/{ns}")
        }
    });
    if let Some(ns) = &ns {
        args.extend(["-r".into(), format!("__ns:={ns}")]);
    }
    for (i, params) in node["parameters"]
        .as_array()
        .map_or(&[][..], |p| p.as_slice())
        .iter()
        .enumerate()
    {
        let fqn = format!(
            "{}/{}",
            ns.as_deref().unwrap_or("").trim_end_matches('/'),
            name.expect("launch_ros names the node of a parameter dictionary")
        );
        // JSON scalars are YAML scalars, and floats keep their `.0` (a double, not an integer).
        let mut yaml = format!("{fqn}:\n  ros__parameters:\n");
        for (k, v) in params.as_object().unwrap() {
            yaml.push_str(&format!("    {k}: {v}\n"));
        }
        let file = dir.join(format!("launch_params_{i}.yaml"));
        std::fs::write(&file, yaml).unwrap();
        args.extend(["--params-file".into(), file.display().to_string()]);
    }
    args
}

/// The node's command: its executable, its arguments, launch_ros's.
fn node_command(node: &Value, dir: &Path, domain: &str) -> Command {
    let mut cmd = Command::new(node["executable"].as_str().unwrap());
    cmd.args(strings(&node["arguments"]))
        .args(launch_ros_arguments(node, dir))
        .env("ROS_DOMAIN_ID", domain)
        .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE");
    cmd
}

#[test]
fn the_launch_files_parse_and_name_the_nodes() {
    // The team: `mcaa launch` with the arguments, as the node /mcaa_sim.
    let seen = read_launch(
        TEAM,
        json!([
            {"bundle": "/b/team.safetensors"},
            {"bundle": "/b/team.safetensors", "scenario": "tight", "episodes": "2", "seed": "5",
             "rate": "10", "agents": "host", "external": "rover_0, drone_1", "watchers": "1",
             "dump": "/d/run.jsonl", "record": "/d/bag", "json": "true",
             "step_timeout": "60", "mcaa": "/opt/mcaa/bin/mcaa"},
            {"bundle": "b.safetensors", "rate": "0.0", "watchers": "0", "seed": ""},
        ]),
    );
    let want: Vec<(String, Option<String>)> = [
        ("scenario", Some("loose")),
        ("bundle", None),
        ("episodes", Some("1")),
        ("seed", Some("")),
        ("rate", Some("0")),
        ("agents", Some("process")),
        ("external", Some("")),
        ("step_timeout", Some("2")),
        ("start_timeout", Some("30")),
        ("watchers", Some("0")),
        ("dump", Some("")),
        ("record", Some("")),
        ("json", Some("false")),
        ("mcaa", Some("mcaa")),
    ]
    .into_iter()
    .map(|(n, d)| (n.to_string(), d.map(str::to_string)))
    .collect();
    assert_eq!(defaults(&seen), want);
    assert_eq!(
        seen["choices"],
        json!({"agents": ["process", "host"], "json": ["false", "true"]})
    );
    check_launch_structure(&seen, "simulator");
    let kw = &seen["node_keywords"];
    assert_eq!(kw["name"], "'mcaa_sim'");
    assert_eq!(kw["executable"], "cfg['mcaa']");
    assert!(
        kw.get("namespace").is_none(),
        "the simulator stays in /: {kw}"
    );
    assert!(
        kw["on_exit"].as_str().unwrap().starts_with("Shutdown("),
        "the launch ends with the run: {kw}"
    );
    let cases = seen["cases"].as_array().unwrap();
    assert_eq!(cases[0]["executable"], "mcaa", "mcaa on PATH by default");
    assert_eq!(cases[0]["name"], "mcaa_sim");
    assert_eq!(
        strings(&cases[0]["arguments"]),
        [
            "launch",
            "--scenario",
            "loose",
            "--bundle",
            "/b/team.safetensors",
            "--episodes",
            "1",
            "--agents",
            "process",
            "--step-timeout",
            "2",
            "--start-timeout",
            "30"
        ],
        "the defaults: no --rate (as fast as the team answers), the table, not --json"
    );
    assert_eq!(cases[1]["executable"], "/opt/mcaa/bin/mcaa");
    assert_eq!(
        strings(&cases[1]["arguments"]),
        [
            "launch",
            "--scenario",
            "tight",
            "--bundle",
            "/b/team.safetensors",
            "--episodes",
            "2",
            "--agents",
            "host",
            "--step-timeout",
            "60",
            "--start-timeout",
            "30",
            "--seed",
            "5",
            "--rate",
            "10",
            "--watchers",
            "1",
            "--external",
            "rover_0",
            "--external",
            "drone_1",
            "--dump",
            "/d/run.jsonl",
            "--record",
            "/d/bag",
            "--json"
        ]
    );
    assert!(
        !strings(&cases[2]["arguments"]).contains(&"--rate"),
        "rate:=0.0 is as fast as possible: {}",
        cases[2]["arguments"]
    );

    // A robot: `mcaa agent --slot SLOT` as /<robot>/mcaa_agent, the robot the slot by default.
    let seen = read_launch(
        ROBOT,
        json!([
            {"slot": "rover_3", "bundle": "/b/team.safetensors"},
            {"slot": "rover_3", "bundle": "/b/team.safetensors", "robot": "robot7",
             "idle_timeout": "2", "start_timeout": "5.5", "managed": "true",
             "mcaa": "/usr/local/bin/mcaa-agent"},
        ]),
    );
    let want: Vec<(String, Option<String>)> = [
        ("slot", None),
        ("bundle", None),
        ("robot", None),
        ("idle_timeout", Some("10.0")),
        ("start_timeout", Some("60.0")),
        ("managed", Some("false")),
        ("mcaa", Some("mcaa")),
    ]
    .into_iter()
    .map(|(n, d)| (n.to_string(), d.map(str::to_string)))
    .collect();
    assert_eq!(defaults(&seen), want);
    assert_eq!(seen["default_from"], json!({"robot": "slot"}));
    assert_eq!(seen["choices"], json!({"managed": ["false", "true"]}));
    check_launch_structure(&seen, "agent");
    let kw = &seen["node_keywords"];
    assert_eq!(kw["name"], "'mcaa_agent'");
    assert_eq!(kw["namespace"], "cfg['robot']");
    assert_eq!(kw["executable"], "cfg['mcaa']");
    let cases = seen["cases"].as_array().unwrap();
    assert_eq!(
        (&cases[0]["name"], &cases[0]["namespace"]),
        (&json!("mcaa_agent"), &json!("rover_3")),
        "the robot is the slot by default"
    );
    assert_eq!(
        strings(&cases[0]["arguments"]),
        ["agent", "--slot", "rover_3"]
    );
    assert_eq!(
        cases[0]["parameters"],
        json!([{"bundle": "/b/team.safetensors", "idle_timeout": 10.0, "start_timeout": 60.0}])
    );
    assert_eq!(cases[1]["namespace"], "robot7");
    assert_eq!(cases[1]["executable"], "/usr/local/bin/mcaa-agent");
    assert_eq!(
        strings(&cases[1]["arguments"]),
        ["--slot", "rover_3", "--managed"],
        "mcaa-agent has no subcommand; managed:=true starts a lifecycle node"
    );
    // Doubles, as the node declares them: `2` would be an integer in the params file.
    assert_eq!(
        cases[1]["parameters"],
        json!([{"bundle": "/b/team.safetensors", "idle_timeout": 2.0, "start_timeout": 5.5}])
    );
}

/// Both files: launch and launch_ros imported, every argument declared, the node made by an
/// OpaqueFunction (`opaque`) from every declared argument's value.
fn check_launch_structure(seen: &Value, opaque: &str) {
    let imports = &seen["imports"];
    assert!(
        imports
            .as_array()
            .unwrap()
            .contains(&json!(["launch_ros.actions", ["Node"]])),
        "{imports}"
    );
    let declares = strings(&seen["declares"]);
    assert_eq!(
        declares,
        ["DeclareLaunchArgument(name, description=description, **extra)"],
        "every row of ARGUMENTS declared"
    );
    assert_eq!(
        strings(&seen["returns"]),
        [format!(
            "LaunchDescription(declared + [OpaqueFunction(function={opaque})])"
        )]
    );
    assert_eq!(seen["opaque"], opaque);
    assert_eq!(
        seen["opaque_cfg"],
        "cfg = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}"
    );
}

/// The team file's command plays 2 episodes and reports them; the robot file's agent, in
/// `/robot7`, serves rover_0 to that same command with rover_0 external and its topics
/// remapped to the robot (as robot.launch.py says): the run is the team's, state for state.
#[test]
fn the_commands_the_launch_files_build_play_a_team_and_drive_a_robot() {
    let dir = common::temp_dir("launch-files");
    let bundle = crate::launch::bundle_file(&dir);
    let b = bundle.to_str().unwrap();
    let mcaa = env!("CARGO_BIN_EXE_mcaa");
    let domain = crate::domain::lease();
    let team_dump = dir.join("team.jsonl");
    let robot_dump = dir.join("robot.jsonl");
    // Patient steps: a slow agent on a loaded machine is waited for (the dumps are compared).
    let team = |dump: &Path| {
        json!({"bundle": b, "episodes": "2", "agents": "host", "json": "true",
               "step_timeout": "60", "dump": dump.to_str().unwrap(), "mcaa": mcaa})
    };
    let mut with_robot = team(&robot_dump);
    with_robot["external"] = json!("rover_0");
    let sims = read_launch(TEAM, json!([team(&team_dump), with_robot]));
    let robot = read_launch(
        ROBOT,
        json!([{"slot": "rover_0", "robot": "robot7", "bundle": b, "idle_timeout": "2.0",
                "mcaa": mcaa}]),
    );

    let t = Instant::now();
    let out = node_command(&sims["cases"][0], &dir, &domain.env())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the team launch file's command failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["episodes"], 2, "{report}");
    assert_eq!(
        report["team"],
        json!({"rovers": 4, "drones": 2, "comms": 2})
    );
    assert_eq!(report["scenario"], "loose");
    eprintln!(
        "team launch command: 2 episodes in {:.1} s",
        t.elapsed().as_secs_f64()
    );

    let t = Instant::now();
    let mut agent = node_command(&robot["cases"][0], &dir, &domain.env())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut sim = node_command(&sims["cases"][1], &dir, &domain.env());
    sim.args([
        "--ros-args",
        "-r",
        "/rover_0/observation:=/robot7/observation",
    ])
    .args(["-r", "/rover_0/action:=/robot7/action"]);
    let out = sim.output().unwrap();
    // The agent exits by itself once the simulator is gone for its idle_timeout (2 s, from
    // the params file: the default is 10 s).
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(s) = agent.try_wait().unwrap() {
            break Some(s);
        }
        if Instant::now() > deadline {
            // SAFETY: a signal to the child this test started.
            unsafe { libc::kill(agent.id() as libc::pid_t, libc::SIGTERM) };
            break None;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let agent_out = agent.wait_with_output().unwrap();
    let log = String::from_utf8_lossy(&agent_out.stderr);
    assert!(
        out.status.success(),
        "the team command with rover_0 external failed: {}\nagent: {log}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        log.contains("serving rover_0 as /robot7/mcaa_agent"),
        "the robot launch file's node: {log}"
    );
    assert!(
        status.is_some_and(|s| s.success()),
        "the agent did not exit cleanly by itself ({status:?}): {log}"
    );
    assert!(
        log.contains("no observation for 2s"),
        "idle_timeout:=2.0 reached the node: {log}"
    );
    let played = |p: &Path| std::fs::read_to_string(p).unwrap();
    let (want, got) = (played(&team_dump), played(&robot_dump));
    assert_eq!(want.lines().count(), 122, "2 episodes of 61 states");
    assert!(
        want == got,
        "rover_0 served by the robot's agent played otherwise than the team host's"
    );
    eprintln!(
        "robot launch command: rover_0 from /robot7 for 2 episodes in {:.1} s",
        t.elapsed().as_secs_f64()
    );
    std::fs::remove_dir_all(&dir).ok();
}
