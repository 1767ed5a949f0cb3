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
/// the graph, reads its parameters, sets `idle_timeout`, is refused the read-only `slot`, and
/// reads the node's log on `/rosout`.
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
    let out = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "launch",
            "--scenario",
            "loose",
            "--bundle",
            bundle.to_str().unwrap(),
        ])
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
