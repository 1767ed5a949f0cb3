//! `mcaa experiment` through the same code path as the real runs, at a tiny budget: every method
//! trains on two seeds, the exported teams and the scripted ones are scored on unseen episodes,
//! and the curves, figures and summary agree with the runs; a second invocation keeps what the
//! first finished.

use std::path::Path;

use crate::common::{mcaa, temp_dir};
use crate::train::TINY;

/// `mcaa experiment EXPERIMENT` at the tiny budget into `dir/exp`, two seeds, with `extra`.
fn experiment(dir: &Path, experiment: &str, extra: &[&str]) -> std::process::Output {
    let config = dir.join("tiny.toml");
    std::fs::write(&config, TINY).unwrap();
    let out = dir.join("exp");
    let mut args = vec!["experiment", experiment, "--seeds", "2"];
    args.extend(["--config", config.to_str().unwrap(), "--episodes", "4"]);
    args.extend(["--threads", "1", "--out", out.to_str().unwrap()]);
    args.extend_from_slice(extra);
    mcaa(&args)
}

/// [`experiment`], which must succeed: its stderr.
fn run(dir: &Path, name: &str, extra: &[&str]) -> String {
    let o = experiment(dir, name, extra);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{stderr}");
    stderr
}

/// [`experiment`], which must fail: its stderr.
fn refused(dir: &Path, name: &str, extra: &[&str]) -> String {
    let o = experiment(dir, name, extra);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!o.status.success(), "{stderr}");
    stderr
}

fn is_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{} is no PNG",
        path.display()
    );
}

#[test]
fn every_method_runs_and_the_summary_agrees_with_the_runs() {
    let dir = temp_dir("experiment-loose");
    run(&dir, "loose", &["--iterations", "2", "--eval-seed", "777"]);
    let exp = dir.join("exp");
    let summary = std::fs::read_to_string(exp.join("summary.md")).unwrap();
    // The scripted rows, played again on the unseen seeds (--eval-seed 777 on), and the oracle's
    // mean every fraction is taken of.
    let sim = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["simulate", "--scenario", "loose", "--episodes", "4"];
        args.extend(["--seed", "777", "--json"]);
        args.extend_from_slice(extra);
        let o = mcaa(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let oracle = sim(&["--policy", "oracle"])["team_fitness"]["mean"]
        .as_f64()
        .unwrap();
    for scripted in ["random", "greedy-basic", "greedy", "oracle"] {
        let r = sim(&["--policy", scripted]);
        let (f, sd) = (
            r["team_fitness"]["mean"].as_f64().unwrap(),
            r["team_fitness"]["std"].as_f64().unwrap(),
        );
        let v = r["fraction_visited"]["mean"].as_f64().unwrap();
        let row = format!(
            "| {scripted} (scripted) | - | {f:.1} ± {sd:.1} (over episodes) | - | {:.2} | {v:.3} | default | - |",
            f / oracle
        );
        assert!(summary.contains(&row), "{row}\n{summary}");
    }
    for method in ["mcaa", "paper", "merl", "merl-mu", "malthusian", "icm"] {
        for seed in 0..2 {
            let run = exp.join(format!("loose/{method}-s{seed}"));
            let eval: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(run.join("eval.json")).unwrap())
                    .unwrap();
            assert_eq!(eval["steps"], 2);
            assert!(run.join("team.safetensors").exists());
        }
        // The summary row's mean is the mean of the two runs' held-out scores.
        let f = |seed: u64| -> f64 {
            let text =
                std::fs::read_to_string(exp.join(format!("loose/{method}-s{seed}/eval.json")))
                    .unwrap();
            serde_json::from_str::<serde_json::Value>(&text).unwrap()["team_fitness"]
                .as_f64()
                .unwrap()
        };
        let row = summary
            .lines()
            .find(|l| l.starts_with(&format!("| {method} |")))
            .unwrap_or_else(|| panic!("no {method} row in\n{summary}"));
        assert!(
            row.contains(&format!("| 2 | {:.1} ±", (f(0) + f(1)) / 2.0)),
            "{row}"
        );
        // Each run's score is its exported team's on the unseen seeds; the row's numbers are
        // the two runs': mean ± sample sd, the worst seed, the fraction of the oracle, the POIs
        // visited, the teams and the steps.
        let evals: Vec<serde_json::Value> = (0..2)
            .map(|seed| {
                let run = exp.join(format!("loose/{method}-s{seed}"));
                let e: serde_json::Value =
                    serde_json::from_str(&std::fs::read_to_string(run.join("eval.json")).unwrap())
                        .unwrap();
                let bundle = run.join("team.safetensors");
                let again = sim(&["--bundle", bundle.to_str().unwrap()]);
                assert_eq!(
                    e["team_fitness"].as_f64(),
                    again["team_fitness"]["mean"].as_f64(),
                    "{method}-s{seed}: not its team's score on the unseen seeds"
                );
                assert_eq!(
                    e["visited"].as_f64(),
                    again["fraction_visited"]["mean"].as_f64()
                );
                e
            })
            .collect();
        let fit: Vec<f64> = evals
            .iter()
            .map(|e| e["team_fitness"].as_f64().unwrap())
            .collect();
        let mean = (fit[0] + fit[1]) / 2.0;
        let sd = ((fit[0] - mean).powi(2) + (fit[1] - mean).powi(2)).sqrt();
        let worst = fit[0].min(fit[1]);
        let visited = evals
            .iter()
            .map(|e| e["visited"].as_f64().unwrap())
            .sum::<f64>()
            / 2.0;
        let team = |e: &serde_json::Value| {
            let t: Vec<String> = e["team"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.to_string())
                .collect();
            t.join("/")
        };
        let want = format!(
            "| {method} | 2 | {mean:.1} ± {sd:.1} | {worst:.1} | {:.2} | {visited:.3} | {}, {} | 2, 2 |",
            mean / oracle,
            team(&evals[0]),
            team(&evals[1])
        );
        assert_eq!(row, want);
    }
    for scripted in ["random", "greedy-basic", "greedy", "oracle"] {
        assert!(
            summary.contains(&format!("| {scripted} (scripted) |")),
            "{summary}"
        );
    }
    // Every step of every run is a row of the curves: 6 methods x 2 seeds x 2 steps.
    let curves = std::fs::read_to_string(exp.join("loose/curves.csv")).unwrap();
    assert_eq!(curves.lines().count(), 1 + 24, "{curves}");
    let heldout = std::fs::read_to_string(exp.join("loose/heldout.csv")).unwrap();
    assert_eq!(heldout.lines().count(), 1 + 12 + 4, "{heldout}");
    // MERL with MCAA's composition runs at the mean last mu of the two mcaa runs.
    let mu = |seed: u64| -> Vec<f64> {
        let last = curves
            .lines()
            .filter(|l| l.starts_with(&format!("mcaa,{seed},")))
            .last()
            .unwrap()
            .split(',')
            .map(|c| c.parse::<f64>().unwrap_or(f64::NAN))
            .collect::<Vec<_>>();
        last[10..13].to_vec()
    };
    let (a, b) = (mu(0), mu(1));
    let merl_mu = std::fs::read_to_string(exp.join("configs/loose-merl-mu.toml")).unwrap();
    let cfg: toml::Value = toml::from_str(&merl_mu).unwrap();
    let got: Vec<f64> = cfg["balance"]["initial_mu"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_float().unwrap())
        .collect();
    for k in 0..3 {
        // The curves hold mu to 5 decimals.
        assert!(
            (got[k] - (a[k] + b[k]) / 2.0).abs() < 1e-4,
            "{got:?} {a:?} {b:?}"
        );
    }
    is_png(&exp.join("loose/fitness-time.png"));
    is_png(&exp.join("loose/fitness-steps.png"));
    // Run again: every run is kept, nothing retrained, the same summary.
    let again = run(&dir, "loose", &["--iterations", "2", "--eval-seed", "777"]);
    assert_eq!(again.matches("finished before").count(), 12, "{again}");
    assert_eq!(
        std::fs::read_to_string(exp.join("summary.md")).unwrap(),
        summary
    );
    // Again on other unseen episodes: nothing retrained, every run scored again on them (a
    // summary never mixes scores of two episode sets).
    let other = run(&dir, "loose", &["--iterations", "2", "--eval-seed", "778"]);
    assert_eq!(other.matches("scored again").count(), 12, "{other}");
    assert!(!other.contains("finished before"), "{other}");
    let run0 = exp.join("loose/mcaa-s0");
    let e: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run0.join("eval.json")).unwrap()).unwrap();
    assert_eq!(e["steps"], 2, "retrained");
    let o = mcaa(&[
        "simulate",
        "--scenario",
        "loose",
        "--episodes",
        "4",
        "--seed",
        "778",
        "--json",
        "--bundle",
        run0.join("team.safetensors").to_str().unwrap(),
    ]);
    let again: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        e["team_fitness"].as_f64(),
        again["team_fitness"]["mean"].as_f64()
    );
}

#[test]
fn tight_runs_both_couplings_and_adapt_draws_the_composition() {
    let dir = temp_dir("experiment-tight");
    run(&dir, "tight", &["--iterations", "1", "--methods", "mcaa"]);
    let summary = std::fs::read_to_string(dir.join("exp/summary.md")).unwrap();
    assert!(
        summary.contains("## tight-3") && summary.contains("## tight-5"),
        "{summary}"
    );
    let dir = temp_dir("experiment-adapt");
    run(&dir, "adapt", &["--stage-length", "1", "--methods", "mcaa"]);
    let exp = dir.join("exp");
    // Three stages of one step each; the exported team is scored on the last stage.
    let eval: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(exp.join("adapt/mcaa-s0/eval.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(
        (eval["steps"].as_u64(), eval["stage"].as_u64()),
        (Some(3), Some(3))
    );
    is_png(&exp.join("adapt/mu-mcaa.png"));
    let summary = std::fs::read_to_string(exp.join("summary.md")).unwrap();
    assert!(summary.contains("## adapt (stage 3)"), "{summary}");
}

#[test]
fn a_budgetless_or_empty_experiment_is_refused() {
    let dir = temp_dir("experiment-refused");
    let out = dir.join("exp");
    let o = mcaa(&["experiment", "loose", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--minutes"));
    let o = mcaa(&[
        "experiment",
        "loose",
        "--seeds",
        "0",
        "--minutes",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--seeds"));
    let o = mcaa(&[
        "experiment",
        "loose",
        "--methods",
        "merl-mu",
        "--minutes",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("add mcaa"));
}

#[test]
fn without_the_position_every_team_reads_the_papers_vectors() {
    let dir = temp_dir("experiment-nopos");
    run(
        &dir,
        "loose",
        &["--iterations", "1", "--methods", "mcaa", "--no-position"],
    );
    let exp = dir.join("exp");
    let scenario = std::fs::read_to_string(exp.join("configs/loose.scenario.toml")).unwrap();
    let parsed: toml::Value = toml::from_str(&scenario).unwrap();
    assert_eq!(
        parsed["observe_position"].as_bool(),
        Some(false),
        "{scenario}"
    );
    let summary = std::fs::read_to_string(exp.join("summary.md")).unwrap();
    assert!(summary.contains("without the own position"), "{summary}");
    // The exported team reads 25 values a rover: the preset, with the position, refuses it.
    let bundle = exp.join("loose/mcaa-s0/team.safetensors");
    let o = mcaa(&[
        "simulate",
        "--scenario",
        "loose",
        "--bundle",
        bundle.to_str().unwrap(),
        "--episodes",
        "1",
    ]);
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("reads 25 observation values"), "{stderr}");
}

/// `--shard I/N` on three shards, then `--merge`: the same summary as the experiment run in
/// one go; a merge before every shard finished, and merl-mu in a shard before the mcaa runs
/// it reads, are refused by name.
#[test]
fn three_shards_merged_equal_the_unsharded_experiment() {
    let methods = ["--iterations", "1", "--methods", "mcaa,paper"];
    let whole = temp_dir("experiment-unsharded");
    run(&whole, "loose", &methods);
    let summary = std::fs::read_to_string(whole.join("exp/summary.md")).unwrap();

    let sharded = temp_dir("experiment-sharded");
    let with = |extra: &[&'static str]| -> Vec<&'static str> { [&methods[..], extra].concat() };
    // Four runs (mcaa s0, s1, paper s0, s1) dealt to three shards: 0 takes mcaa s0 and paper s1.
    let stderr = run(&sharded, "loose", &with(&["--shard", "0/3"]));
    assert!(
        stderr.contains("[1/4]") && stderr.contains("[4/4]"),
        "{stderr}"
    );
    assert!(!stderr.contains("[2/4]"), "{stderr}");
    assert!(!sharded.join("exp/summary.md").exists());
    // Merging before shards 1 and 2 ran names what is missing.
    let err = refused(&sharded, "loose", &with(&["--merge"]));
    assert!(
        err.contains("2 of the runs have not finished") && err.contains("mcaa-s1"),
        "{err}"
    );
    run(&sharded, "loose", &with(&["--shard", "1/3"]));
    run(&sharded, "loose", &with(&["--shard", "2/3"]));
    let stderr = run(&sharded, "loose", &with(&["--merge"]));
    assert!(!stderr.contains("/4]"), "a merge trains nothing: {stderr}");
    let merged = std::fs::read_to_string(sharded.join("exp/summary.md")).unwrap();
    assert_eq!(merged, summary);

    // merl-mu in a shard needs every mcaa run: here seed 1's has not run.
    let early = temp_dir("experiment-shard-merl");
    let merl = [
        "--iterations",
        "1",
        "--methods",
        "mcaa,merl-mu",
        "--shard",
        "2/3",
    ];
    let err = refused(&early, "loose", &merl);
    assert!(err.contains("mcaa-s0 has not finished"), "{err}");
    let o = mcaa(&[
        "experiment",
        "loose",
        "--out",
        "x",
        "--iterations",
        "1",
        "--shard",
        "3/3",
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("0 <= I < N"));
}
