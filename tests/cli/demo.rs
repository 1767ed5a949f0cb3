//! `mcaa demo` end to end on a tiny budget: train, deploy over DDS, record, check, draw,
//! compare; and it refuses to write over an earlier demo.

use crate::common::{self, mcaa};
use std::process::Command;

#[test]
fn the_demo_trains_deploys_records_draws_and_compares() {
    let dir = common::temp_dir("demo");
    let out = dir.join("demo");
    let domain = crate::domain::lease();
    let run = || {
        Command::new(env!("CARGO_BIN_EXE_mcaa"))
            .args([
                "demo",
                "--minutes",
                "0.02",
                "--episodes",
                "4",
                "--agents",
                "host",
            ])
            .arg("--out")
            .arg(&out)
            .env("ROS_DOMAIN_ID", domain.env())
            .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .output()
            .unwrap()
    };
    let r = run();
    let bundle_s = out.join("train/team.safetensors").display().to_string();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr),
    );
    assert!(r.status.success(), "{stdout}\n{stderr}");
    for f in [
        "train/team.safetensors",
        "train/fitness.png",
        "train/metrics.csv",
        "episode/metadata.yaml",
        "episode.png",
        "episode.gif",
    ] {
        assert!(out.join(f).exists(), "{f} missing:\n{stdout}");
    }
    for row in [
        "| MCAA (learned) |",
        "| greedy-basic (scripted) |",
        "| greedy (scripted) |",
        "| oracle (sees everything) |",
    ] {
        assert!(stdout.contains(row), "{row}:\n{stdout}");
    }
    // The table's numbers, recomputed from scratch: each team played again by `simulate --dump`
    // on the same unseen seeds, its episodes' last states read for the team fitness (mean,
    // sample sd), the fraction of the oracle's mean, the POIs visited and the composition.
    let teams = [
        ("MCAA (learned)", vec!["--bundle", bundle_s.as_str()]),
        ("greedy-basic (scripted)", vec!["--policy", "greedy-basic"]),
        ("greedy (scripted)", vec!["--policy", "greedy"]),
        ("oracle (sees everything)", vec!["--policy", "oracle"]),
    ];
    let mut stats = Vec::new();
    for (i, (name, team)) in teams.iter().enumerate() {
        let dump = dir.join(format!("team-{i}.jsonl"));
        let mut args = vec!["simulate", "--scenario", "loose", "--episodes", "4"];
        args.extend(["--seed", "5000000", "--dump", dump.to_str().unwrap()]);
        args.extend(team.iter().copied());
        let o = mcaa(&args);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let last: Vec<serde_json::Value> = std::fs::read_to_string(&dump)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
            .filter(|s| s["step"] == 60)
            .collect();
        assert_eq!(last.len(), 4, "{name}");
        let fit: Vec<f64> = last
            .iter()
            .map(|s| s["team_fitness"].as_f64().unwrap())
            .collect();
        let visited: Vec<f64> = last
            .iter()
            .map(|s| {
                let pois = s["pois"].as_array().unwrap();
                let seen = pois
                    .iter()
                    .filter(|p| p["best_score"].as_f64().unwrap() > 0.0);
                seen.count() as f64 / pois.len() as f64
            })
            .collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let m = mean(&fit);
        let sd = (fit.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 3.0).sqrt();
        let count = |sp: &str| {
            let agents = last[0]["agents"].as_array().unwrap();
            agents.iter().filter(|a| a["species"] == sp).count()
        };
        let team = format!("{}/{}/{}", count("rover"), count("drone"), count("comms"));
        stats.push((name, m, sd, mean(&visited), team));
    }
    let oracle = stats[3].1;
    for (name, m, sd, visited, team) in &stats {
        let row = format!(
            "| {name} | {m:.1} ± {sd:.1} | {:.2} | {visited:.2} | {team} |",
            m / oracle
        );
        assert!(stdout.contains(&row), "{row}:\n{stdout}");
    }
    // The deployed episode is in the bag, scored as the demo said.
    let ev = mcaa(&[
        "bag",
        "eval",
        "--json",
        out.join("episode").to_str().unwrap(),
    ]);
    assert!(ev.status.success());
    let ev: serde_json::Value = serde_json::from_slice(&ev.stdout).unwrap();
    let fitness = ev["episodes"][0]["recomputed"].as_f64().unwrap();
    assert!(
        stdout.contains(&format!("team fitness {fitness:.1} on seed 5000000")),
        "{fitness}:\n{stdout}"
    );
    // No leftovers: no agent process, no temporary file.
    let left = Command::new("pgrep")
        .args(["-f", &format!("agent --bundle {}", out.display())])
        .output()
        .unwrap();
    assert!(left.stdout.is_empty(), "agents left running");
    let tmp: Vec<_> = walk(&out)
        .into_iter()
        .filter(|p| {
            p.rsplit('/')
                .next()
                .is_some_and(|name| name.contains(".tmp"))
        })
        .collect();
    assert!(tmp.is_empty(), "{tmp:?}");
    // A second demo into the same directory is refused before any work.
    let again = run();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("is not empty"));
    std::fs::remove_dir_all(&dir).ok();
}

fn walk(dir: &std::path::Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p.display().to_string());
        }
    }
    out
}
