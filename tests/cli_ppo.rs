//! `mcaa ppo` writes its curve, plot and bundle; `mcaa simulate --bundle` runs the bundle and
//! refuses bad ones.

use serde_json::Value;

mod common;
use common::{mcaa, temp_dir};

#[test]
fn ppo_writes_curve_plot_and_a_bundle_that_simulate_runs() {
    let dir = temp_dir("ppo");
    let out = dir.join("run");
    let o = mcaa(&[
        "ppo",
        "--scenario",
        "loose",
        "--species",
        "drone",
        "--updates",
        "3",
        "--envs",
        "2",
        "--seed",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("curve.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "update,mean_reward_per_step,policy_loss,value_loss,samples,samples_per_second"
    );
    assert_eq!(lines.len(), 4);
    for l in &lines[1..] {
        let cols: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
        assert_eq!(cols.len(), 6);
        assert!(cols[1] >= 0.0 && cols[4] > 0.0 && cols[5] > 0.0, "{l}");
    }
    let png = std::fs::read(out.join("curve.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let bundle = out.join("team.safetensors");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "simulate",
            "--scenario",
            "loose",
            "--episodes",
            "4",
            "--json",
            "--bundle",
            bundle.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = mcaa(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<Value>(&o.stdout).unwrap()
    };
    let r = run(&[]);
    assert_eq!(r["policy"], "bundle");
    assert_eq!(
        r["team"],
        serde_json::json!({"rovers": 10, "drones": 6, "comms": 4})
    );
    assert!(r["run_id"].as_str().unwrap().contains("drone"));
    assert_eq!(
        r,
        run(&["--batch", "1"]),
        "bundles are deterministic, whatever the batch"
    );
    // Seeds it never saw give other figures.
    assert_ne!(r["team_fitness"], run(&["--seed", "1000"])["team_fitness"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_bundles_and_arguments_are_refused() {
    let dir = temp_dir("badbundle");
    let junk = dir.join("junk.safetensors");
    std::fs::write(&junk, b"definitely not a bundle").unwrap();
    let o = mcaa(&[
        "simulate",
        "--scenario",
        "loose",
        "--bundle",
        junk.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a valid safetensors file"));
    // A bundle trained where observations hold no position does not fit loose.
    let paper = dir.join("paper.toml");
    std::fs::write(
        &paper,
        "name = \"paper\"\nobserve_position = false\n[[pois]]\ncount = 4\nvalue = 10.0\n",
    )
    .unwrap();
    let out = dir.join("paper-run");
    let o = mcaa(&[
        "ppo",
        "--scenario",
        paper.to_str().unwrap(),
        "--species",
        "comms",
        "--updates",
        "1",
        "--envs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = mcaa(&[
        "simulate",
        "--scenario",
        "loose",
        "--bundle",
        out.join("team.safetensors").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("does not fit") && err.contains("25") && err.contains("27"),
        "{err}"
    );
    let o = mcaa(&[
        "ppo",
        "--scenario",
        "loose",
        "--species",
        "tank",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a species"));
    std::fs::remove_dir_all(&dir).ok();
}
