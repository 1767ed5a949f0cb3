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
