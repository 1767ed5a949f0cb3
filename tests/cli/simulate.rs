//! `mcaa simulate` from the outside: its report, its refusals, its determinism.

use serde_json::Value;

use crate::common;
use common::mcaa;

fn report(args: &[&str]) -> Value {
    let mut all = vec!["simulate", "--json"];
    all.extend_from_slice(args);
    let out = mcaa(&all);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn mean(r: &Value, k: &str) -> f64 {
    r[k]["mean"].as_f64().unwrap()
}

#[test]
fn json_report_has_the_figures() {
    let dir = common::temp_dir("sim-figures");
    let dump = dir.join("dump.jsonl");
    let r = report(&[
        "--scenario",
        "loose",
        "--episodes",
        "5",
        "--policy",
        "greedy",
        "--seed",
        "3",
        "--dump",
        dump.to_str().unwrap(),
    ]);
    assert_eq!(r["scenario"], "loose");
    assert_eq!(r["episodes"], 5);
    assert_eq!(r["seed"], 3);
    assert_eq!(r["pois"], 24);
    assert_eq!(
        r["team"],
        serde_json::json!({"rovers": 10, "drones": 6, "comms": 4})
    );
    // Mean and sample standard deviation (n - 1) of each episode's final state, recomputed.
    let text = std::fs::read_to_string(&dump).unwrap();
    let last: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .filter(|v| v["step"] == 60)
        .collect();
    assert_eq!(last.len(), 5);
    let fitness: Vec<f64> = last
        .iter()
        .map(|v| v["team_fitness"].as_f64().unwrap())
        .collect();
    let visited: Vec<f64> = last
        .iter()
        .map(|v| {
            let pois = v["pois"].as_array().unwrap();
            pois.iter()
                .filter(|p| p["best_score"].as_f64().unwrap() > 0.0)
                .count() as f64
                / pois.len() as f64
        })
        .collect();
    for (k, xs) in [("team_fitness", fitness), ("fraction_visited", visited)] {
        let m = xs.iter().sum::<f64>() / 5.0;
        let sd = (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 4.0).sqrt();
        assert!((mean(&r, k) - m).abs() < 1e-9 * m.max(1.0), "{k} mean: {r}");
        assert!(
            (r[k]["std"].as_f64().unwrap() - sd).abs() < 1e-9 * sd.max(1.0),
            "{k} sd: {r}"
        );
        assert!(
            sd > 0.0,
            "five greedy episodes on different seeds score differently"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn same_seed_same_report_and_batching_does_not_matter() {
    let a = report(&[
        "--scenario",
        "tight-3",
        "--episodes",
        "6",
        "--policy",
        "random",
        "--seed",
        "11",
        "--batch",
        "6",
    ]);
    let b = report(&[
        "--scenario",
        "tight-3",
        "--episodes",
        "6",
        "--policy",
        "random",
        "--seed",
        "11",
        "--batch",
        "6",
    ]);
    assert_eq!(a, b);
    let g1 = report(&[
        "--scenario",
        "loose",
        "--episodes",
        "6",
        "--policy",
        "greedy",
        "--seed",
        "11",
        "--batch",
        "1",
    ]);
    let g6 = report(&[
        "--scenario",
        "loose",
        "--episodes",
        "6",
        "--policy",
        "greedy",
        "--seed",
        "11",
        "--batch",
        "6",
    ]);
    assert_eq!(g1, g6, "an episode must not depend on its batch");
    let c = report(&[
        "--scenario",
        "tight-3",
        "--episodes",
        "6",
        "--policy",
        "random",
        "--seed",
        "12",
    ]);
    assert_ne!(a["team_fitness"], c["team_fitness"]);
}

/// The built-in teams frame learning: random < greedy-basic < greedy < oracle where comms and
/// coupling matter; on `classic` (no comms, no energy limit) both greedy scripts sweep almost
/// every POI, so only random < each < oracle holds.
#[test]
fn scripted_teams_are_ordered() {
    for scenario in ["loose", "tight-3", "classic"] {
        let f = |p: &str| {
            mean(
                &report(&["--scenario", scenario, "--episodes", "20", "--policy", p]),
                "team_fitness",
            )
        };
        let (r, b, g, o) = (f("random"), f("greedy-basic"), f("greedy"), f("oracle"));
        let msg = format!("{scenario}: random {r}, greedy-basic {b}, greedy {g}, oracle {o}");
        assert!(r < b.max(g) && b < o && g < o, "{msg}");
        if scenario != "classic" {
            assert!(b < g && r < g, "{msg}");
        }
    }
    let o = report(&[
        "--scenario",
        "loose",
        "--episodes",
        "20",
        "--policy",
        "oracle",
    ]);
    assert!(mean(&o, "fraction_visited") > 0.9, "{o}");
}

#[test]
fn stages_are_selected() {
    let s1 = report(&[
        "--scenario",
        "adapt",
        "--episodes",
        "3",
        "--policy",
        "oracle",
        "--stage",
        "1",
    ]);
    let s2 = report(&[
        "--scenario",
        "adapt",
        "--episodes",
        "3",
        "--policy",
        "oracle",
        "--stage",
        "2",
    ]);
    assert_eq!(
        (s1["stage"].as_u64(), s1["stages"].as_u64()),
        (Some(1), Some(3))
    );
    assert_ne!(s1["team_fitness"], s2["team_fitness"]);
    let out = mcaa(&["simulate", "--scenario", "adapt", "--stage", "4"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("has 3 stages"));
}

#[test]
fn bad_input_is_refused_before_any_work() {
    let dir = std::env::temp_dir().join(format!("mcaa-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "name = \"bad\"\n[world]\nwidth = -1.0\n[[pois]]\ncount = 1\nvalue = 1.0\n",
    )
    .unwrap();
    let dump = dir.join("never.jsonl");
    let out = mcaa(&[
        "simulate",
        "--scenario",
        bad.to_str().unwrap(),
        "--dump",
        dump.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("world.width") && err.contains("positive"),
        "{err}"
    );
    assert!(!dump.exists(), "no work started");
    for args in [
        vec!["simulate", "--scenario", "nowhere"],
        vec!["simulate", "--scenario", "loose", "--episodes", "0"],
        vec!["simulate", "--scenario", "loose", "--policy", "clever"],
    ] {
        let out = mcaa(&args);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(!out.stderr.is_empty());
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn species_played_by_other_teams_mix_exactly() {
    let base = ["--scenario", "loose", "--episodes", "6", "--seed", "31"];
    let run = |extra: &[&str]| {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        report(&args)
    };
    let greedy = run(&["--policy", "greedy"]);
    let random = run(&["--policy", "random"]);
    // Every species swapped to greedy is the greedy team, episode for episode.
    let all = run(&[
        "--policy",
        "random",
        "--species",
        "rover=greedy,drone=greedy,comms=greedy",
    ]);
    assert_eq!(all["team_fitness"], greedy["team_fitness"]);
    assert_eq!(all["fraction_visited"], greedy["fraction_visited"]);
    // Random rovers beside greedy drones and stations: neither team.
    let mixed = run(&["--policy", "greedy", "--species", "rover=random"]);
    assert_eq!(mixed["species"], serde_json::json!(["rover=random"]));
    assert!(greedy.get("species").is_none(), "{greedy}");
    let m = mean(&mixed, "team_fitness");
    assert!(m != mean(&greedy, "team_fitness") && m != mean(&random, "team_fitness"));
    for bad in ["rover", "rovers=greedy", "rover=clever"] {
        let out = mcaa(&["simulate", "--scenario", "loose", "--species", bad]);
        assert_eq!(out.status.code(), Some(2), "{bad} was accepted");
        assert!(String::from_utf8_lossy(&out.stderr).contains(bad.split('=').last().unwrap()));
    }
}

/// `by_kind` splits the report by kind of POI, and every figure in it is recomputed here from the
/// `--dump` of the same episodes: each POI's best score and the first state it was reached on,
/// its value then (a timed POI's is 30 - t on `loose`).
#[test]
fn by_kind_figures_match_the_dump() {
    let dir = common::temp_dir("sim-by-kind");
    let dump = dir.join("dump.jsonl");
    let r = report(&[
        "--scenario",
        "loose",
        "--policy",
        "greedy-basic",
        "--episodes",
        "6",
        "--seed",
        "40",
        "--dump",
        dump.to_str().unwrap(),
    ]);
    // Per episode and POI: (kind, best score, first state with that best, base value).
    let mut pois: std::collections::BTreeMap<(u64, u64), (usize, f64, u64, f64)> =
        Default::default();
    for line in std::fs::read_to_string(&dump).unwrap().lines() {
        let v: Value = serde_json::from_str(line).unwrap();
        let (e, t) = (v["episode"].as_u64().unwrap(), v["step"].as_u64().unwrap());
        for p in v["pois"].as_array().unwrap() {
            let kind = if p["low_power"].as_bool().unwrap() {
                2
            } else if p["timed"].as_bool().unwrap() {
                1
            } else {
                0
            };
            let best = p["best_score"].as_f64().unwrap();
            let base = if kind == 1 { 30.0 } else { 10.0 };
            let entry = pois
                .entry((e, p["id"].as_u64().unwrap()))
                .or_insert((kind, 0.0, 0, base));
            if best > entry.1 {
                entry.1 = best;
                entry.2 = t;
            }
        }
    }
    let kinds = r["by_kind"].as_array().unwrap();
    let names: Vec<&str> = kinds.iter().map(|k| k["kind"].as_str().unwrap()).collect();
    assert_eq!(names, ["vanilla", "timed", "low_power"]);
    let mut fitness_sum = 0.0;
    for (kind, k) in kinds.iter().enumerate() {
        assert_eq!(k["pois"], 8);
        let mine: Vec<_> = pois.values().filter(|p| p.0 == kind).collect();
        let visited: Vec<_> = mine.iter().filter(|p| p.1 > 0.0).collect();
        let fitness = mine.iter().map(|p| p.1).sum::<f64>() / 6.0;
        let closeness = visited
            .iter()
            .map(|p| {
                let value = if kind == 1 { p.3 - p.2 as f64 } else { p.3 };
                p.1 / value
            })
            .sum::<f64>()
            / visited.len() as f64;
        let best_step = visited.iter().map(|p| p.2 as f64).sum::<f64>() / visited.len() as f64;
        let close = |a: f64, b: f64| (a - b).abs() < 1e-4 * b.abs().max(1.0);
        assert!(
            close(k["fitness"]["mean"].as_f64().unwrap(), fitness),
            "{k}: {fitness}"
        );
        assert!(
            close(
                k["visited"].as_f64().unwrap(),
                visited.len() as f64 / mine.len() as f64
            ),
            "{k}"
        );
        assert!(
            close(k["closeness"].as_f64().unwrap(), closeness),
            "{k}: {closeness}"
        );
        assert!(
            close(k["best_step"].as_f64().unwrap(), best_step),
            "{k}: {best_step}"
        );
        assert!(closeness > 0.0 && closeness <= 1.0 + 1e-6, "{k}");
        fitness_sum += k["fitness"]["mean"].as_f64().unwrap();
    }
    let total = mean(&r, "team_fitness");
    assert!(
        (fitness_sum - total).abs() < 1e-3,
        "{fitness_sum} against {total}"
    );

    // `active`: on every tenth state and the last, each species' fraction of active agents,
    // recomputed from the dump's agents.
    let mut on = std::collections::BTreeMap::<(u64, String), (f64, f64)>::new();
    for line in std::fs::read_to_string(&dump).unwrap().lines() {
        let v: Value = serde_json::from_str(line).unwrap();
        let t = v["step"].as_u64().unwrap();
        for a in v["agents"].as_array().unwrap() {
            let e = on
                .entry((t, a["species"].as_str().unwrap().to_string()))
                .or_default();
            e.0 += f64::from(u8::from(a["active"].as_bool().unwrap()));
            e.1 += 1.0;
        }
    }
    let active = r["active"].as_array().unwrap();
    let steps: Vec<u64> = active.iter().map(|a| a["step"].as_u64().unwrap()).collect();
    assert_eq!(steps, [0, 10, 20, 30, 40, 50, 60]);
    let mut before = [1.0f64; 3];
    for a in active {
        let t = a["step"].as_u64().unwrap();
        for s in ["rover", "drone", "comms"] {
            let (n, of) = on[&(t, s.to_string())];
            let got = a[s].as_f64().unwrap();
            assert!(
                (got - n / of).abs() < 1e-12,
                "state {t} {s}: {got} against {}",
                n / of
            );
            if t == 0 {
                assert_eq!(got, 1.0);
            }
        }
        // An agent that ran dry never comes back.
        for (k, s) in ["rover", "drone", "comms"].into_iter().enumerate() {
            let got = a[s].as_f64().unwrap();
            assert!(got <= before[k], "state {t}: {s} rose to {got}");
            before[k] = got;
        }
    }
}
