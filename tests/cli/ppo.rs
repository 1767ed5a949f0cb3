//! `mcaa ppo` writes its curve, plot and bundle; `mcaa simulate --bundle` runs the bundle and
//! refuses bad ones.

use env_sim::{Scenario, Species};
use policies::{PpoConfig, PpoTrainer};
use serde_json::Value;

use crate::common;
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
        "update,mean_reward_per_step,policy_loss,value_loss,samples,samples_per_second,rollout_seconds,optimise_seconds"
    );
    assert_eq!(lines.len(), 4);
    // The curve is what the same trainer computes in this process from the same scenario, seed
    // and envs, figure for figure (the CSV prints each f64 in a form that parses back to it):
    // the command trains what it says and writes what it trained.
    let scenario = Scenario::load("loose").unwrap().stage(0).unwrap();
    let cfg = PpoConfig {
        envs: 2,
        ..PpoConfig::default()
    };
    let mut ppo = PpoTrainer::new(&scenario, Species::Drone, cfg, 5).unwrap();
    // A drone spends at most 0.4 x 3 + 0.3 x 2 sqrt 2 per step: on its 100 units it lives at
    // least 48 steps of the 60, and is a sample on every step it lives, so 2 episodes of the 6
    // drones of the default team give 576 to 720 samples (4 drones would give at most 480).
    let drones = scenario.team.count(Species::Drone);
    let steps = scenario.steps as usize;
    let max_cost = 0.4 * 3.0 + 0.3 * 2.0 * std::f32::consts::SQRT_2;
    let lifetime = (scenario.start_energy(Species::Drone).unwrap() / max_cost) as usize;
    for (k, l) in lines[1..].iter().enumerate() {
        let cols: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
        assert_eq!(cols.len(), 8);
        let want = ppo.update().unwrap();
        assert_eq!(cols[0], (k + 1) as f64, "{l}");
        assert_eq!(
            cols[1..5],
            [
                want.mean_reward_per_step,
                want.policy_loss,
                want.value_loss,
                want.samples as f64
            ],
            "update {}",
            k + 1
        );
        let samples = want.samples;
        assert!(
            (2 * drones * lifetime..=2 * drones * steps).contains(&samples),
            "{samples} samples from 2 episodes of {drones} drones"
        );
        assert!(cols[5].is_finite() && cols[5] > 0.0, "{l}");
        // The time split: both parts took some time, and neither is the whole update alone.
        assert!(cols[6] > 0.0 && cols[7] > 0.0, "{l}");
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
    weights_script_reads_what_the_bundle_holds(&bundle);
    std::fs::remove_dir_all(&dir).ok();
}

/// `scripts/weights.py` (its own safetensors reader) prints each species' layer sizes as the
/// crate's loader reads them: the trained drone's one policy, layer by layer, to the printed
/// three decimals, and its mean log std.
fn weights_script_reads_what_the_bundle_holds(bundle: &std::path::Path) {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/weights.py");
    let o = std::process::Command::new("python3")
        .arg(script)
        .arg(bundle)
        .output()
        .expect("python3 runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let b = policies::TeamBundle::load(bundle).unwrap();
    let drone = b
        .policies
        .iter()
        .find(|p| p.spec.species == Species::Drone)
        .unwrap();
    let rms =
        |w: &[f32]| (w.iter().map(|&x| x as f64 * x as f64).sum::<f64>() / w.len() as f64).sqrt();
    let layers: Vec<String> = drone
        .actor
        .layers
        .iter()
        .map(|l| format!("{:.3}", rms(&l.w)))
        .collect();
    let log_std = drone.log_std.iter().map(|&x| x as f64).sum::<f64>() / 3.0;
    let want = format!(
        "  drone   1 distinct: layer rms {}, mean log std {:.2}",
        layers.join(" "),
        log_std
    );
    assert!(text.lines().any(|l| l == want), "want {want:?} in\n{text}");
    assert!(text.lines().any(|l| l.starts_with("  rover ")), "{text}");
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

/// docs/LEARNER.md: an island trains "as many agents as the species has in the scenario's default
/// team, at least 4". A team of 2 stations trains 4: stations spend no energy, so every one of
/// them is a sample at every step, and the curve counts 2 episodes x 4 x the scenario's steps.
/// The bundle still holds the scenario's own team of 2.
#[test]
fn ppo_trains_at_least_four_of_a_species_the_team_has_fewer_of() {
    let dir = temp_dir("ppo-two-comms");
    let scenario = dir.join("two-comms.toml");
    std::fs::write(
        &scenario,
        "name = \"two-comms\"\nsteps = 20\n[team]\nrovers = 10\ndrones = 6\ncomms = 2\n[[pois]]\ncount = 4\nvalue = 10.0\n",
    )
    .unwrap();
    let out = dir.join("run");
    let o = mcaa(&[
        "ppo",
        "--scenario",
        scenario.to_str().unwrap(),
        "--species",
        "comms",
        "--updates",
        "1",
        "--envs",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("curve.csv")).unwrap();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(row[4], (2 * 4 * 20).to_string(), "samples of {csv}");
    let o = mcaa(&[
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--episodes",
        "1",
        "--json",
        "--bundle",
        out.join("team.safetensors").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        r["team"],
        serde_json::json!({"rovers": 10, "drones": 6, "comms": 2})
    );
    std::fs::remove_dir_all(&dir).ok();
}
