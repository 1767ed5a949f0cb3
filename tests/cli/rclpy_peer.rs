//! ROS 2 Jazzy's own client, rclpy on Fast DDS (Jazzy's default middleware), from PyPI, against
//! the mcaa nodes on RustDDS: what a ROS user's tools see of them.

use crate::common;
use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// rclpy and the interface packages the peer scripts import, from PyPI (Python 3.11 wheels).
const RCLPY: &[&str] = &[
    "ros-jazzy-rclpy[fastrtps]",
    "ros-jazzy-rcl-interfaces",
    "ros-jazzy-lifecycle-msgs",
    "ros-jazzy-rosgraph-msgs",
    "ros-jazzy-visualization-msgs",
    "ros-jazzy-geometry-msgs",
    "ros-jazzy-nav-msgs",
    "ros-jazzy-std-srvs",
];

/// A Python 3.11 with rclpy, in a venv under the target dir, made on first use.
pub fn rclpy_python() -> PathBuf {
    let base = ["python3.11", "python3"]
        .into_iter()
        .find(|p| {
            Command::new(p)
                .args(["-c", "import sys; assert sys.version_info[:2] == (3, 11)"])
                .status()
                .is_ok_and(|s| s.success())
        })
        .expect("Python 3.11 is needed for the rclpy tests (Jazzy's wheels are cp311)");
    crate::python_peer::venv("rclpy-venv", base, RCLPY)
}

/// Fast DDS on loopback only (see DEVELOPERS.md: no `ROS_AUTOMATIC_DISCOVERY_RANGE` for it).
pub fn fast_dds_loopback(cmd: &mut Command, domain: &str) {
    cmd.env(
        "FASTRTPS_DEFAULT_PROFILES_FILE",
        concat!(env!("CARGO_MANIFEST_DIR"), "/ros/fastdds_loopback.xml"),
    )
    .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
    .env_remove("ROS_STATIC_PEERS")
    .env("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    .env("ROS_DOMAIN_ID", domain);
}

/// An agent moved by `-r __ns`, its parameter set by `-p`: rclpy finds `/robot7/mcaa_agent` in
/// the graph, reads its parameters, sets `idle_timeout`, is refused the read-only `slot`, reads
/// the node's log on `/rosout`, and reads each of its topics' type hash from the endpoints.
#[test]
fn rclpy_lists_the_agent_in_its_namespace_gets_and_sets_its_parameters_and_reads_its_rosout() {
    let dir = common::temp_dir("rclpy-params");
    let bundle = crate::launch::bundle_file(&dir);
    let py = rclpy_python();
    let domain = crate::domain::lease();
    let mut agent = Command::new(env!("CARGO_BIN_EXE_mcaa"));
    agent
        .args([
            "agent",
            "--bundle",
            bundle.to_str().unwrap(),
            "--slot",
            "rover_1",
        ])
        .args(["--start-timeout", "60"])
        .args([
            "--ros-args",
            "-r",
            "__ns:=/robot7",
            "-p",
            "idle_timeout:=9.0",
        ])
        .env("ROS_DOMAIN_ID", domain.env())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    let mut agent = agent.spawn().unwrap();
    let mut peer = Command::new(&py);
    peer.arg(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/python/rclpy_params.py"
    ))
    .arg("/robot7/mcaa_agent");
    fast_dds_loopback(&mut peer, &domain.env());
    let out = peer.output().unwrap();
    // SAFETY: a signal to the child this test started.
    unsafe { libc::kill(agent.id() as libc::pid_t, libc::SIGTERM) };
    let status = agent.wait().unwrap();
    assert!(
        out.status.success(),
        "rclpy peer: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(status.success(), "the agent did not stop cleanly: {status}");
    let seen: Value = serde_json::from_slice(&out.stdout).unwrap();
    let nodes: Vec<&str> = seen["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert!(nodes.contains(&"/robot7/mcaa_agent"), "{nodes:?}");
    let listed = seen["listed"].as_array().unwrap();
    for p in [
        "bundle",
        "slot",
        "idle_timeout",
        "start_timeout",
        "use_sim_time",
    ] {
        assert!(listed.iter().any(|n| n == p), "{p} not listed: {listed:?}");
    }
    let before = &seen["before"];
    assert_eq!(before["bundle"], bundle.to_str().unwrap());
    assert_eq!(before["slot"], "rover_1");
    assert_eq!(before["idle_timeout"], 9.0, "-p idle_timeout:=9.0");
    assert_eq!(before["use_sim_time"], false);
    assert_eq!(seen["set_idle_timeout"]["successful"], true);
    assert_eq!(seen["set_slot"]["successful"], false);
    assert!(
        seen["set_slot"]["reason"]
            .as_str()
            .unwrap()
            .contains("read-only")
    );
    assert_eq!(seen["after"]["idle_timeout"], 42.5);
    assert_eq!(seen["after"]["slot"], "rover_1");
    // Each of its endpoints announces its type's hash in USER_DATA, as rmw reads it: what
    // `ros2 topic info -v` prints.
    let announced = &seen["type_hashes"];
    for (topic, type_name) in [
        ("/robot7/observation", "mcaa_msgs/msg/AgentObservation"),
        ("/robot7/action", "mcaa_msgs/msg/AgentAction"),
        ("/rosout", "rcl_interfaces/msg/Log"),
        ("/parameter_events", "rcl_interfaces/msg/ParameterEvent"),
    ] {
        let want = msgs::type_hash::type_hash_of(type_name)
            .or_else(|| {
                msgs::type_hash::CLIENT_TYPE_HASHES
                    .iter()
                    .find(|(n, _)| *n == type_name)
                    .map(|(_, h)| *h)
            })
            .unwrap();
        assert_eq!(announced[topic]["type"], type_name, "{announced}");
        assert_eq!(announced[topic]["hash"], want, "{topic}: {announced}");
    }
    // Its log on /rosout, under rcl's logger name of the node, at INFO (20).
    let logs = seen["rosout"].as_array().unwrap();
    assert!(
        logs.iter().any(|l| l["name"] == "robot7.mcaa_agent"
            && l["level"] == 20
            && l["msg"].as_str().unwrap().contains("serving rover_1")),
        "{logs:?}"
    );
}

/// `mcaa launch --rate 10 --watchers 1`, one episode, watched by rclpy from its first state:
/// every state's `/clock` arrives, and the states come 100 ms apart (within 5 %).
#[test]
fn rclpy_watches_a_paced_run_from_its_first_state_at_the_rate() {
    use std::io::BufRead;
    let dir = common::temp_dir("rclpy-rate");
    let bundle = crate::launch::bundle_file(&dir);
    let py = rclpy_python();
    let domain = crate::domain::lease();
    let mut watcher = Command::new(&py);
    watcher
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/python/rclpy_clock.py"
        ))
        .args(["60", "90"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    fast_dds_loopback(&mut watcher, &domain.env());
    let mut watcher = watcher.spawn().unwrap();
    let mut lines = std::io::BufReader::new(watcher.stdout.take().unwrap()).lines();
    assert_eq!(lines.next().unwrap().unwrap(), "ready");
    let out = common::launch_loose(&bundle)
        .args([
            "--episodes",
            "1",
            "--seed",
            "5",
            "--agents",
            "host",
            "--rate",
            "10",
        ])
        .args(["--watchers", "1", "--step-timeout", "60", "--json"])
        .env("ROS_DOMAIN_ID", domain.env())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let seen: Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
    assert!(watcher.wait().unwrap().success());
    let clock: Vec<f64> = seen["clock"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let at: Vec<f64> = seen["at"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let expected: Vec<f64> = (0..=60).map(f64::from).collect();
    assert_eq!(
        clock,
        expected,
        "every state's clock, from the first; launch said: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // From state 1 on (state 0 went out once the team had answered it).
    let gaps: Vec<f64> = at.windows(2).skip(1).map(|w| w[1] - w[0]).collect();
    let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
    eprintln!(
        "--rate 10 as rclpy saw it: mean step period {mean:.4} s over {} steps",
        gaps.len()
    );
    assert!(
        (mean - 0.1).abs() < 0.005,
        "mean step period {mean:.4} s, not 0.1 s within 5 %"
    );
}

/// A managed agent (`mcaa agent --managed`), driven by rclpy through `lifecycle_msgs`' services
/// while a team plays: a configure whose bundle is missing fails and leaves it unconfigured
/// (the reason on `/rosout`); configure, activate; the simulator applies the policy's actions,
/// then after deactivate the rest action, then after shutdown nothing (the process has exited
/// cleanly). Every transition's two events arrive. The peer deactivates at simulation time 40
/// (episode 0, state 40) and shuts down at 100 (episode 1, state 39: each episode is 61 s).
#[test]
fn rclpy_drives_a_managed_agent_through_configure_activate_deactivate_and_shutdown() {
    use std::io::BufRead;
    let dir = common::temp_dir("rclpy-lifecycle");
    let bundle = crate::launch::bundle_file(&dir);
    let py = rclpy_python();
    let domain = crate::domain::lease();
    let mut agent = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "agent",
            "--managed",
            "--slot",
            "rover_0",
            "--bundle",
            bundle.to_str().unwrap(),
        ])
        .env("ROS_DOMAIN_ID", domain.env())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut peer = Command::new(&py);
    peer.arg(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/python/rclpy_lifecycle.py"
    ))
    .args(["/rover_0/mcaa_agent", bundle.to_str().unwrap(), "40", "100"])
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    fast_dds_loopback(&mut peer, &domain.env());
    let mut peer = peer.spawn().unwrap();
    let mut lines = std::io::BufReader::new(peer.stdout.take().unwrap()).lines();
    let first = lines.next().unwrap().unwrap();
    assert_eq!(first, r#"{"active": true}"#);
    let dump = dir.join("lifecycle.jsonl");
    let out = common::launch_loose(&bundle)
        .args(["--episodes", "3", "--seed", "11", "--agents", "host"])
        .args(["--external", "rover_0", "--rate", "20", "--dump"])
        .arg(&dump)
        .env("ROS_DOMAIN_ID", domain.env())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let seen: Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
    assert!(peer.wait().unwrap().success());
    let status = agent.wait().unwrap();
    assert!(status.success(), "the agent did not exit cleanly: {status}");

    assert_eq!(seen["initial"], "unconfigured");
    assert_eq!(seen["set_missing"], true);
    assert_eq!(seen["configure_missing"], false);
    assert_eq!(seen["after_failed_configure"], "unconfigured");
    assert_eq!(seen["configure"], true);
    assert_eq!(seen["after_configure"], "inactive");
    assert_eq!(seen["offered_inactive"], serde_json::json!([2, 3, 6]));
    assert_eq!(seen["activate"], true);
    assert_eq!(
        seen["activate_twice"], false,
        "activate is not offered when active"
    );
    assert_eq!(seen["after_activate"], "active");
    assert_eq!(seen["deactivate"], true);
    assert_eq!(seen["after_deactivate"], "inactive");
    assert_eq!(seen["shutdown"], true);
    // [transition, start state, goal state]: into the transition state, then out of it.
    assert_eq!(
        seen["events"],
        serde_json::json!([
            [1, 1, 10],
            [11, 10, 1],
            [1, 1, 10],
            [10, 10, 2],
            [3, 2, 13],
            [30, 13, 3],
            [4, 3, 14],
            [40, 14, 2],
            [6, 2, 12],
            [50, 12, 4]
        ])
    );
    let logs = seen["rosout"].as_array().unwrap();
    assert!(
        logs.iter().any(|l| l["level"] == 40
            && l["msg"].as_str().unwrap().contains("still unconfigured")
            && l["msg"]
                .as_str()
                .unwrap()
                .contains("/nonexistent/team.safetensors")),
        "the failed configure's reason on /rosout: {logs:?}"
    );

    // rover_0's applied actions, state by state: the policy's, then the rest action (no move,
    // the least radius), then nothing once it has shut down (lost).
    let text = std::fs::read_to_string(&dump).unwrap();
    let mut kinds: Vec<char> = Vec::new();
    for line in text.lines() {
        let v: Value = serde_json::from_str(line).unwrap();
        let Some(actions) = v["actions"].as_array() else {
            continue;
        };
        let active = v["agents"][0]["active"] == true;
        if !active {
            continue; // out of energy (or lost): nothing applied, whoever answered
        }
        let a: Vec<f64> = actions[0]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        kinds.push(match a.as_slice() {
            [0.0, 0.0, 3.0] => 'r',
            [0.0, 0.0, 0.0] => '0',
            _ => 'p',
        });
    }
    // Lost in episode 1, it starts episode 2 inactive.
    let last_start: Value = serde_json::from_str(
        text.lines()
            .find(|l| l.contains("\"episode\":2,\"step\":0,"))
            .expect("episode 2's first state"),
    )
    .unwrap();
    assert_eq!(last_start["agents"][0]["agent_id"], "rover_0");
    assert_eq!(last_start["agents"][0]["active"], false, "lost stays lost");
    let runs: String = kinds.iter().fold(String::new(), |mut acc, &k| {
        if !acc.ends_with(k) {
            acc.push(k);
        }
        acc
    });
    let count = |k: char| kinds.iter().filter(|&&x| x == k).count();
    assert_eq!(
        runs.trim_end_matches('0'),
        "pr",
        "policy, rest, zero: {}\nlaunch: {}",
        kinds.iter().collect::<String>(),
        String::from_utf8_lossy(&out.stderr)
    );
    // Its node gone, DDS tells the simulator at once: a zero action or two at most, then lost.
    assert!(
        count('p') >= 30 && count('r') >= 20 && count('0') <= 3,
        "{kinds:?}"
    );
}
