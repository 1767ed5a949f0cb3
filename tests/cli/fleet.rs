//! `mcaa fleet` driving `mcaa fleet-sim`'s kinematic robots over DDS in wall time: the whole
//! team of `loose` through a recorded episode that `bag eval` scores, a robot that dies mid-run
//! stopped and counted inactive, and bad input refused before anything moves.

use crate::common;
use serde_json::Value;
use std::process::{Command, Stdio};

/// `examples/fleet/loose-lab.yaml`, faster: a step every 0.25 s (15 s an episode) on bases that
/// move 3 m/s.
fn fast_lab(dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/fleet/loose-lab.yaml"
    ))
    .unwrap()
    .replace("step_period: 0.4", "step_period: 0.25")
    .replace("linear: 1.5", "linear: 3.0");
    let path = dir.join("lab.yaml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn greedy_drives_the_wall_time_fleet_through_a_recorded_episode_and_a_dead_robot_stops() {
    let dir = common::temp_dir("fleet-greedy");
    let file = fast_lab(&dir);
    let domain = crate::domain::lease();
    let mut sim = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "fleet-sim",
            "--fleet",
            file.to_str().unwrap(),
            "--seed",
            "31",
        ])
        .args(["--duration", "60", "--kill", "rover3@5"])
        .env("ROS_DOMAIN_ID", domain.env())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let bag = dir.join("run.bag");
    let out = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "fleet",
            "--fleet",
            file.to_str().unwrap(),
            "--policy",
            "greedy",
        ])
        .args(["--seed", "31", "--json", "--record", bag.to_str().unwrap()])
        .env("ROS_DOMAIN_ID", domain.env())
        .output()
        .unwrap();
    let _ = sim.kill();
    let _ = sim.wait();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["steps"], 60, "{summary}");
    // Separation in wall time is logged, not yet promised: at 3 m/s a pose 20 ms old is 6 cm
    // behind, more than this arena's 2 cm (see docs/FLEET.md).
    eprintln!("separation: {summary}");
    // The step period held in wall time (the loop sleeps to its ticks).
    let period = summary["step_period_measured"].as_f64().unwrap();
    assert!((period - 0.25).abs() < 0.0125, "{summary}");
    // rover3 died at 5 s: the watchdog halted it, and the team counts it inactive.
    assert!(summary["watchdog_halts"].as_u64().unwrap() > 0, "{summary}");
    // The recording scores as it ran, state by state.
    let eval = common::mcaa(&["bag", "eval", bag.to_str().unwrap(), "--json"]);
    assert!(
        eval.status.success(),
        "{}",
        String::from_utf8_lossy(&eval.stderr)
    );
    let eval: Value = serde_json::from_slice(&eval.stdout).unwrap();
    assert_eq!(eval["ok"], true, "{eval}");
    let ep = &eval["episodes"][0];
    assert_eq!(ep["states"], 61);
    let fitness = ep["recomputed"].as_f64().unwrap();
    assert!((fitness - summary["team_fitness"].as_f64().unwrap()).abs() < 1e-6);
    // A team that plays: well above the random team's 57 on loose, with one rover lost.
    assert!(fitness > 120.0, "{fitness}");
}

#[test]
fn a_fleet_whose_slots_are_not_the_teams_or_a_bad_file_is_refused_before_anything_moves() {
    let dir = common::temp_dir("fleet-refusals");
    let file = fast_lab(&dir);
    let text = std::fs::read_to_string(&file).unwrap();
    let short = dir.join("short.yaml");
    std::fs::write(
        &short,
        text.replace("  - { name: comms3, slot: comms_3, base: unicycle }\n", ""),
    )
    .unwrap();
    let out = common::mcaa(&[
        "fleet",
        "--fleet",
        short.to_str().unwrap(),
        "--policy",
        "greedy",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("slots without a robot [comms_3]"), "{err}");
    let bad = dir.join("bad.yaml");
    std::fs::write(&bad, text.replace("step_period: 0.25", "step_period: -1")).unwrap();
    let out = common::mcaa(&[
        "fleet",
        "--fleet",
        bad.to_str().unwrap(),
        "--policy",
        "greedy",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("field `step_period`"), "{err}");
}
