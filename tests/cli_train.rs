//! `mcaa train` end to end: outputs, a SIGKILL after a checkpoint and `--resume`, refusals.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{mcaa, temp_dir};

const TINY: &str = r#"
[islands]
population = 4
qd_iterations = 2
ppo_updates = 1
eval_episodes = 1
max_archive = 8

[mainland]
teams = 8
team_size = 10
generations = 3
eval_episodes = 2

[ppo]
envs = 1
epochs = 2
minibatch = 128
hidden = [16, 16]
"#;

fn rows(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("metrics.jsonl"))
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// A row without its wall-clock fields: what a seeded run must reproduce.
fn learned(row: &Value) -> Value {
    let mut r = row.clone();
    for k in [
        "island_seconds",
        "mainland_seconds",
        "refine_seconds",
        "pca_seconds",
        "step_seconds",
        "seconds",
    ] {
        r.as_object_mut().unwrap().remove(k);
    }
    r
}

#[test]
fn a_killed_run_resumes_from_its_last_checkpoint_and_matches_an_uninterrupted_one() {
    let dir = temp_dir("train-kill");
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let run = dir.join("run");
    let (cfg_s, run_s) = (cfg.to_str().unwrap(), run.to_str().unwrap());

    let mut child = Command::new(env!("CARGO_BIN_EXE_mcaa"))
        .args([
            "train",
            "--scenario",
            "loose",
            "--config",
            cfg_s,
            "--out",
            run_s,
            "--iterations",
            "1000",
            "--seed",
            "7",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    while rows(&run).len() < 2 {
        assert!(
            Instant::now() < deadline,
            "no checkpoint within two minutes"
        );
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL: no chance to clean up
    child.wait().unwrap();
    let before = rows(&run);
    let ckpt: Value =
        serde_json::from_slice(&std::fs::read(run.join("checkpoint.json")).unwrap()).unwrap();
    let done = ckpt["iteration"].as_u64().unwrap() as usize;
    assert!(
        done >= before.len(),
        "the checkpoint is written before the metrics"
    );

    let target = (done + 2).to_string();
    let o = mcaa(&[
        "train",
        "--scenario",
        "loose",
        "--out",
        run_s,
        "--iterations",
        &target,
        "--resume",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("resuming"));
    let after = rows(&run);
    let iterations: Vec<u64> = after
        .iter()
        .map(|r| r["iteration"].as_u64().unwrap())
        .collect();
    assert_eq!(
        iterations,
        (1..=done as u64 + 2).collect::<Vec<_>>(),
        "no step lost or repeated"
    );
    for (a, b) in before.iter().zip(&after) {
        assert_eq!(a, b, "rows written before the kill stand");
    }

    let straight = dir.join("straight");
    let o = mcaa(&[
        "train",
        "--scenario",
        "loose",
        "--config",
        cfg_s,
        "--out",
        straight.to_str().unwrap(),
        "--iterations",
        &target,
        "--seed",
        "7",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let want: Vec<Value> = rows(&straight).iter().map(learned).collect();
    let got: Vec<Value> = after.iter().map(learned).collect();
    assert_eq!(
        got, want,
        "kill + resume learns exactly what an uninterrupted run learns"
    );
    assert_eq!(
        std::fs::read(run.join("team.safetensors")).unwrap(),
        std::fs::read(straight.join("team.safetensors")).unwrap()
    );

    for f in [
        "metrics.csv",
        "fitness.png",
        "visited.png",
        "mu.png",
        "archive.png",
        "config.toml",
    ] {
        assert!(std::fs::metadata(run.join(f)).unwrap().len() > 0, "{f}");
    }
    let csv = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), done + 3, "header and one row per step");
    assert!(
        csv.starts_with(
            "iteration,stage,best_team_fitness,mean_team_fitness,pois_visited,validation_fitness,validation_visited,export_fitness,export_visited,mu_rover"
        )
    );

    // The bundle is the team the run scored for export: replayed on the export episodes it
    // gives the checkpoint's figure.
    let ckpt: Value =
        serde_json::from_slice(&std::fs::read(run.join("checkpoint.json")).unwrap()).unwrap();
    let export = ckpt["best"]["export"].as_f64().unwrap();
    let episodes = ckpt["cfg"]["mainland"]["export_episodes"].as_u64().unwrap();
    let o = mcaa(&[
        "simulate",
        "--scenario",
        "loose",
        "--episodes",
        &episodes.to_string(),
        "--seed",
        &learner::mcaa::EXPORT_SEED.to_string(),
        "--bundle",
        run.join("team.safetensors").to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sim: Value = serde_json::from_slice(&o.stdout).unwrap();
    let replayed = sim["team_fitness"]["mean"].as_f64().unwrap();
    assert!(
        export > 0.0 && (replayed - export).abs() < 1e-6 * export,
        "bundle replays {replayed}, checkpoint says {export}"
    );
    // A run keeps its seed and stage length.
    let err = refused(
        "loose",
        &run,
        &["--iterations", "99", "--resume", "--seed", "8"],
    );
    assert!(err.contains("seed 7"), "{err}");
    let err = refused(
        "loose",
        &run,
        &["--iterations", "99", "--resume", "--stage-length", "4"],
    );
    assert!(err.contains("stages last"), "{err}");
    // The run is loose's: resuming it as another scenario is refused.
    let err = refused("tight-3", &run, &["--iterations", "99", "--resume"]);
    assert!(err.contains("trains scenario `loose`"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `mcaa train --scenario S --out OUT EXTRA...`, expected to be refused: its stderr.
fn refused(scenario: &str, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "train",
        "--scenario",
        scenario,
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = mcaa(&args);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{args:?} must be refused with exit code 2"
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn train_refuses_bad_input_before_any_work_and_never_overwrites_a_run() {
    let dir = temp_dir("train-bad");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[mainland]\ntournament = 0\n").unwrap();
    let out = dir.join("run");
    let one = ["--iterations", "1"];
    let err = refused(
        "loose",
        &out,
        &["--config", bad.to_str().unwrap(), "--iterations", "1"],
    );
    assert!(
        err.contains("mainland.tournament") && err.contains("at least 1"),
        "{err}"
    );
    assert!(!out.join("checkpoint.json").exists());
    assert!(refused("loose", &out, &[]).contains("budget"));
    assert!(refused("nowhere", &out, &one).contains("nowhere"));
    let err = refused("loose", &out, &["--iterations", "1", "--resume"]);
    assert!(err.contains("checkpoint"), "{err}");

    // A run that exists is neither overwritten nor resumed when its checkpoint is damaged.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("checkpoint.json"), b"precious").unwrap();
    assert!(refused("loose", &out, &one).contains("--resume"));
    assert_eq!(
        std::fs::read(out.join("checkpoint.json")).unwrap(),
        b"precious"
    );
    let err = refused("loose", &out, &["--iterations", "1", "--resume"]);
    assert!(err.contains("unreadable"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
