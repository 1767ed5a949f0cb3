//! A real outside peer: Cyclone DDS for Python, its types built from the `.msg` files, decodes
//! every `/env/state` of `mcaa launch` and drives one rover itself.

use crate::common;
use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// The outside peers, from PyPI, pinned: Cyclone DDS for Python, and the bag readers `rosbags`
/// and `mcap` with `mcap-ros2-support`.
const PEERS: &[&str] = &[
    "cyclonedds==11.0.1",
    "rosbags==0.11.9",
    "mcap==1.6.0",
    "mcap-ros2-support==0.6.0",
];

/// A Python with the peers, in a venv under the target dir, made on first use.
pub fn python() -> PathBuf {
    venv("pyenv", "python3", PEERS)
}

/// A venv `name` under the target dir, made from the Python `base` with `packages` installed,
/// on first use (tests of one binary run in parallel: a lock lets one install while the others
/// wait); its Python.
pub fn venv(name: &str, base: &str, packages: &[&str]) -> PathBuf {
    static ONCE: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = ONCE.lock().unwrap_or_else(|e| e.into_inner());
    let venv = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let py = venv.join("bin/python");
    let ready = venv.join(format!("ready-{}", packages.join("-")));
    if !ready.exists() {
        let ok = Command::new(base)
            .args(["-m", "venv"])
            .arg(&venv)
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        assert!(
            ok,
            "{base} -m venv failed: Python 3 with venv is needed for the peer tests"
        );
        let ok = Command::new(&py)
            .args(["-m", "pip", "install", "-q"])
            .args(packages)
            .status()
            .unwrap()
            .success();
        assert!(ok, "pip install {packages:?} failed");
        std::fs::write(&ready, "").unwrap();
    }
    py
}

/// Cyclone DDS on loopback only: no multicast, the one peer 127.0.0.1.
pub const CYCLONE_LOOPBACK: &str = "<CycloneDDS><Domain id=\"any\"><General><Interfaces>\
    <NetworkInterface address=\"127.0.0.1\"/></Interfaces><AllowMulticast>false</AllowMulticast>\
    </General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>30\
    </MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain>\
    </CycloneDDS>";

#[test]
fn a_cyclone_dds_python_peer_reads_every_state_and_drives_a_rover() {
    let dir = common::temp_dir("python-peer");
    let bundle = crate::launch::bundle_file(&dir);
    let py = python();
    let msg_dir = concat!(env!("CARGO_MANIFEST_DIR"), "/msgs/msg");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/peer.py");
    let domain = crate::domain::lease();
    let peer = Command::new(&py)
        .args([script, msg_dir, "rover_0", "2", "1.0", "0.5", "5.0"])
        .env("ROS_DOMAIN_ID", domain.env())
        .env("CYCLONEDDS_URI", CYCLONE_LOOPBACK)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let dump = dir.join("launch.jsonl");
    let out = common::launch_loose(&bundle)
        .args([
            "--episodes",
            "2",
            "--seed",
            "50",
            "--agents",
            "host",
            "--external",
            "rover_0",
        ])
        .args(["--json", "--dump", dump.to_str().unwrap()])
        // Patient steps: a slow peer on a loaded machine is waited for, never replaced by the
        // zero action (the states are compared with the dump below).
        .args(["--step-timeout", "60"])
        .env("ROS_DOMAIN_ID", domain.env())
        .output()
        .unwrap();
    let peer = peer.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        peer.status.success(),
        "peer: {}",
        String::from_utf8_lossy(&peer.stderr)
    );
    let seen: Value = serde_json::from_slice(&peer.stdout).unwrap();
    let states: Vec<Value> = std::fs::read_to_string(&dump)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let got = seen["states"].as_array().unwrap();
    assert_eq!(
        got.len(),
        122,
        "the peer decoded every state of both episodes"
    );
    for (g, s) in got.iter().zip(&states) {
        let rover = &s["agents"][0];
        assert_eq!(g[0], s["episode"]);
        assert_eq!(g[1], s["step"]);
        assert_eq!(g[2].as_f64(), s["team_fitness"].as_f64());
        // float32 on the wire: Python widens it exactly, the dump prints it shortest.
        let f32_of = |v: &Value| v.as_f64().unwrap() as f32;
        assert_eq!(
            (f32_of(&g[3]), f32_of(&g[4])),
            (f32_of(&rover["x"]), f32_of(&rover["y"]))
        );
        assert_eq!(g[5].as_u64(), Some(8));
        assert_eq!(g[6].as_u64(), Some(24));
    }
    // The peer's fixed action (1, 0.5, o = 5) drove rover_0: every step it was active, it moved
    // by (1, 0.5) unless a wall stopped it, and the simulator applied exactly that action.
    let mut moves = 0;
    for w in states.windows(2) {
        let (a, b) = (&w[0]["agents"][0], &w[1]["agents"][0]);
        if w[1]["step"] == 0 || !b["active"].as_bool().unwrap() {
            continue;
        }
        assert_eq!(w[1]["actions"][0], serde_json::json!([1.0, 0.5, 5.0]));
        let dx = b["x"].as_f64().unwrap() - a["x"].as_f64().unwrap();
        if b["x"].as_f64().unwrap() < 50.0 {
            assert!((dx - 1.0).abs() < 1e-4, "rover_0 moved {dx}");
            moves += 1;
        }
        assert_eq!(b["radius"].as_f64(), Some(5.0));
    }
    assert!(moves >= 20, "only {moves} steps driven");
    assert!(seen["answered"].as_u64().unwrap() >= 100);
    std::fs::remove_dir_all(&dir).ok();
}
