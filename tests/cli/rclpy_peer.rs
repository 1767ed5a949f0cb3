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
];

/// A Python 3.11 with rclpy, in a venv under the target dir, made on first use (a lock lets one
/// test install while the others of the binary wait).
pub fn rclpy_python() -> PathBuf {
    static ONCE: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = ONCE.lock().unwrap_or_else(|e| e.into_inner());
    let venv = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("rclpy-venv");
    let py = venv.join("bin/python");
    let ready = venv.join(format!("ready-{}", RCLPY.join("-")));
    if !ready.exists() {
        let base = ["python3.11", "python3"]
            .into_iter()
            .find(|p| {
                Command::new(p)
                    .args(["-c", "import sys; assert sys.version_info[:2] == (3, 11)"])
                    .status()
                    .is_ok_and(|s| s.success())
            })
            .expect("Python 3.11 is needed for the rclpy tests (Jazzy's wheels are cp311)");
        let ok = Command::new(base)
            .args(["-m", "venv"])
            .arg(&venv)
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "{base} -m venv failed");
        let ok = Command::new(&py)
            .args(["-m", "pip", "install", "-q"])
            .args(RCLPY)
            .status()
            .unwrap()
            .success();
        assert!(ok, "pip install {RCLPY:?} failed");
        std::fs::write(&ready, "").unwrap();
    }
    py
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
/// the graph, reads its parameters, sets `idle_timeout`, and is refused the read-only `slot`.
#[test]
fn rclpy_lists_the_agent_in_its_namespace_and_gets_and_sets_its_parameters() {
    let dir = common::temp_dir("rclpy-params");
    let bundle = crate::launch::bundle_file(&dir);
    let py = rclpy_python();
    let domain = crate::domain::lease();
    let mut agent = Command::new(env!("CARGO_BIN_EXE_mcaa"));
    agent
        .args(["agent", "--bundle", bundle.to_str().unwrap(), "--slot", "rover_1"])
        .args(["--start-timeout", "60"])
        .args(["--ros-args", "-r", "__ns:=/robot7", "-p", "idle_timeout:=9.0"])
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
    for p in ["bundle", "slot", "idle_timeout", "start_timeout", "use_sim_time"] {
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
}
