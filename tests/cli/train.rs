//! `mcaa train` end to end: outputs, a run killed (from outside, and inside its checkpoint
//! write) and `--resume`d to the same end as an uninterrupted run, refusals.

use learner::{Mcaa, TrainConfig};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common;
use common::{mcaa, temp_dir};

pub const TINY: &str = r#"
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

/// Steps of every run compared with the uninterrupted reference.
const TARGET: usize = 3;

/// `mcaa train` of TINY on loose with seed 7 for `iterations` steps into `out`.
fn train(cfg: &Path, out: &Path, iterations: usize) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mcaa"));
    c.args(["train", "--scenario", "loose", "--config"])
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .args(["--iterations", &iterations.to_string(), "--seed", "7"])
        // After every step, so that a kill lands between known checkpoints.
        .args(["--save-every", "0"]);
    c
}

/// `mcaa train --resume` of the run in `out` to TARGET steps, the scenario taken from the
/// checkpoint (no `--scenario`).
fn resume(out: &Path) {
    let o = mcaa(&[
        "train",
        "--out",
        out.to_str().unwrap(),
        "--iterations",
        &TARGET.to_string(),
        "--resume",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("resuming"));
}

/// A checkpoint without its wall-clock figures: the state a seeded run must reproduce.
fn state(run: &Path) -> Value {
    let mut ckpt: Value =
        serde_json::from_slice(&std::fs::read(run.join("checkpoint.json")).unwrap()).unwrap();
    ckpt.as_object_mut().unwrap().remove("elapsed");
    let history: Vec<Value> = ckpt["history"]
        .as_array()
        .unwrap()
        .iter()
        .map(learned)
        .collect();
    ckpt["history"] = Value::Array(history);
    ckpt
}

/// An interrupted run, resumed, ended exactly as the uninterrupted one: every learned metric,
/// the whole checkpointed state bar clocks, the bundle byte for byte, no temporary file left.
fn assert_ends_as(run: &Path, reference: &Path, what: &str) {
    let got: Vec<Value> = rows(run).iter().map(learned).collect();
    let want: Vec<Value> = rows(reference).iter().map(learned).collect();
    assert_eq!(got.len(), TARGET, "{what}: no step lost or repeated");
    assert!(got == want, "{what}: the resumed run learnt otherwise");
    assert!(state(run) == state(reference), "{what}: another state");
    assert!(
        std::fs::read(run.join("team.safetensors")).unwrap()
            == std::fs::read(reference.join("team.safetensors")).unwrap(),
        "{what}: another bundle"
    );
    assert!(!run.join("checkpoint.json.tmp").exists(), "{what}");
}

/// A run is killed at five points, each resumed (or, with nothing to resume, restarted) to
/// TARGET steps, and each must end exactly as one uninterrupted run: by SIGKILL from outside
/// (in practice mid-step), and through the `MCAA_FAULT_CHECKPOINT` hook inside the atomic
/// checkpoint write itself, where an outside kill almost never lands: half the temporary file
/// written (of the first checkpoint, and of the second), the temporary file complete but not
/// renamed, and the new checkpoint renamed but the metrics not yet written. After each crash
/// the run directory holds no checkpoint or the previous complete one, never a damaged one.
#[test]
fn a_run_killed_anywhere_even_inside_a_checkpoint_write_resumes_as_if_never_interrupted() {
    let dir = temp_dir("train-kill");
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let reference = dir.join("straight");
    let o = train(&cfg, &reference, TARGET).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // SIGKILL from outside, once a first step is on disk.
    let run = dir.join("run");
    let mut child = train(&cfg, &run, 1000)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    while rows(&run).is_empty() {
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
    let done = Mcaa::load_checkpoint(&run.join("checkpoint.json"))
        .unwrap()
        .iteration;
    assert!(
        done >= before.len(),
        "the checkpoint is written before the metrics"
    );
    assert!(done < TARGET, "the kill came after {done} steps");
    resume(&run);
    let after = rows(&run);
    for (a, b) in before.iter().zip(&after) {
        assert_eq!(a, b, "rows written before the kill stand");
    }
    assert_ends_as(&run, &reference, "SIGKILL");

    // Inside the checkpoint write: (point, which checkpoint of the run).
    for (point, n) in [
        ("partial", 1),
        ("partial", 2),
        ("before-rename", 2),
        ("after-rename", 2),
    ] {
        let what = format!("{point}:{n}");
        let out = dir.join(what.replace(':', "-"));
        let o = train(&cfg, &out, TARGET)
            .env(learner::FAULT_CHECKPOINT, &what)
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            None,
            "{what}: the hook must crash the run: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        // Step n's outputs follow its checkpoint, so they never got written.
        let kept = rows(&out);
        assert_eq!(kept.len(), n - 1, "{what}: metrics rows");
        let ckpt = out.join("checkpoint.json");
        let tmp = out.join("checkpoint.json.tmp");
        let renamed = point == "after-rename";
        let steps_on_disk = if renamed { n } else { n - 1 };
        if steps_on_disk == 0 {
            assert!(!ckpt.exists(), "{what}: a checkpoint before the first one");
        } else {
            let c = Mcaa::load_checkpoint(&ckpt)
                .unwrap_or_else(|e| panic!("{what}: the checkpoint left is damaged: {e}"));
            assert_eq!(c.iteration, steps_on_disk, "{what}: the checkpoint left");
        }
        match point {
            "partial" => assert!(
                Mcaa::load_checkpoint(&tmp).is_err(),
                "{what}: the crash came after the whole temporary file"
            ),
            "before-rename" => assert_eq!(
                Mcaa::load_checkpoint(&tmp).unwrap().iteration,
                n,
                "{what}: the temporary file is the complete new checkpoint"
            ),
            _ => assert!(!tmp.exists(), "{what}: renamed"),
        }
        if steps_on_disk == 0 {
            // Nothing to resume: refused, and a new run starts over the debris.
            let err = refused("loose", &out, &["--iterations", "3", "--resume"]);
            assert!(err.contains("checkpoint"), "{what}: {err}");
            let o = train(&cfg, &out, TARGET).output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        } else {
            resume(&out);
            let after = rows(&out);
            assert!(kept.iter().zip(&after).all(|(a, b)| a == b), "{what}");
        }
        assert_ends_as(&out, &reference, &what);
    }

    // The outputs of the resumed run: metrics.csv is metrics.jsonl cell for cell, and both are
    // the checkpoint's history.
    let csv = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), TARGET + 1, "header and one row per step");
    let jsonl = rows(&run);
    let keys: Vec<&str> = jsonl[0]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(lines[0].split(',').collect::<Vec<_>>(), keys);
    for (line, row) in lines[1..].iter().zip(&jsonl) {
        for (cell, key) in line.split(',').zip(&keys) {
            assert_eq!(
                cell.parse::<f64>().unwrap(),
                row[key].as_f64().unwrap(),
                "{key} in {line}"
            );
        }
    }
    let ckpt: Value =
        serde_json::from_slice(&std::fs::read(run.join("checkpoint.json")).unwrap()).unwrap();
    assert_eq!(ckpt["history"], Value::Array(jsonl));
    for f in ["fitness.png", "visited.png", "mu.png", "archive.png"] {
        let png = std::fs::read(run.join(f)).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{f}");
    }
    assert_eq!(
        TrainConfig::load(&run.join("config.toml")).unwrap(),
        TrainConfig::from_toml(TINY, "tiny.toml").unwrap(),
        "config.toml is the run's config"
    );

    // The bundle is the team the run scored for export: replayed on the export episodes it
    // gives the checkpoint's figure.
    let export = ckpt["best"]["export"].as_f64().unwrap();
    let episodes = ckpt["cfg"]["mainland"]["export_episodes"].as_u64().unwrap();
    let o = mcaa(&[
        "simulate",
        "--scenario",
        "loose",
        "--episodes",
        &episodes.to_string(),
        "--seed",
        &learner::EXPORT_SEED.to_string(),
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

/// `--save-every` spaces the writes, never loses a step: a run that writes only after its first
/// and last steps leaves what one writing after every step leaves, and a run its budget stops
/// between writes still writes its last step.
#[test]
fn writes_spaced_by_save_every_lose_no_step() {
    let dir = temp_dir("train-save-every");
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let every = dir.join("every");
    let o = train(&cfg, &every, TARGET).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let spaced = |out: &Path, budget: &[&str]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_mcaa"));
        c.args(["train", "--scenario", "loose", "--config"])
            .arg(&cfg)
            .arg("--out")
            .arg(out)
            .args(["--seed", "7", "--save-every", "3600"])
            .args(budget);
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let end = dir.join("end");
    spaced(&end, &["--iterations", &TARGET.to_string()]);
    assert_ends_as(&end, &every, "written at the end only");
    // A budget of a few steps: it stops the run between writes, an hour before the next was
    // due, and the steps after the first write are written all the same.
    let cut = dir.join("cut");
    // The budget is 20 steps as the first run timed them: a machine busier now than then
    // still fits the two this needs.
    let step = rows(&every)[1]["step_seconds"].as_f64().unwrap();
    spaced(&cut, &["--minutes", &(20.0 * step / 60.0).to_string()]);
    let got = rows(&cut);
    assert!(got.len() >= 2, "{} steps in a budget of 20", got.len());
    let ckpt = Mcaa::load_checkpoint(&cut.join("checkpoint.json")).unwrap();
    assert_eq!(
        ckpt.iteration,
        got.len(),
        "the checkpoint and the metrics agree"
    );
    for (g, w) in got.iter().zip(rows(&every)) {
        assert_eq!(learned(g), learned(&w));
    }
    let o = mcaa(&[
        "train",
        "--scenario",
        "loose",
        "--out",
        dir.join("bad").to_str().unwrap(),
        "--iterations",
        "1",
        "--save-every=-1",
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "a negative --save-every is refused"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("--save-every must be"));
    assert!(!dir.join("bad").exists(), "refused before any work");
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
