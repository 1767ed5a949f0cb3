//! What recording costs: episodes of `loose` played by the greedy team as `mcaa simulate` plays
//! them (batches of 8), without a bag and with one, and where the recording's time goes.
//! `cargo bench -p bags --bench record` prints the figures; the headline is the ratio.

use bags::{BagOptions, BagWriter, EpisodeRecorder, RunInfo};
use env_sim::scripted::{GreedyTeam, run_episodes_with};
use env_sim::{EnvBatch, Scenario};
use msgs::Frame;
use std::time::Instant;

const EPISODES: usize = 96;

/// Plays `EPISODES` episodes in batches of `batch`; `on_state` gets each state's frame when
/// `frames` asks for them.
fn play(scenario: &Scenario, batch_size: usize, frames: bool, mut on_state: impl FnMut(Frame)) {
    for first in (0..EPISODES).step_by(batch_size) {
        let seeds: Vec<u64> = (first..first + batch_size).map(|s| s as u64).collect();
        let mut batch = EnvBatch::uniform(scenario, scenario.team, batch_size).unwrap();
        let mut policy = GreedyTeam::new(scenario);
        run_episodes_with(&mut batch, &mut policy, &seeds, |p| {
            if frames {
                for e in 0..batch_size {
                    let ep = (first + e) as u32;
                    on_state(Frame::of(p.batch, p.out, e, ep, scenario, p.actions));
                }
            }
        })
        .unwrap();
    }
}

fn best_of(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("record: run with `cargo bench -p bags --bench record`");
        return;
    }
    let scenario = Scenario::load("loose").unwrap();
    let dir = std::env::temp_dir().join(format!("bags-bench-{}", std::process::id()));
    let fresh = || {
        let _ = std::fs::remove_dir_all(&dir);
        dir.clone()
    };
    let info = RunInfo {
        scenario_toml: scenario.to_toml(),
        scenario: "loose".into(),
        ..Default::default()
    };
    let reps = 3;
    // As `mcaa simulate` plays: batches of 64 without a bag, one episode at a time with one.
    let plain = best_of(reps, || play(&scenario, 64, false, |_| {}));
    let framed = best_of(reps, || {
        play(&scenario, 1, true, |f| drop(std::hint::black_box(f)))
    });
    let mut messages = 0;
    let recorded = best_of(reps, || {
        let mut r = EpisodeRecorder::create(&fresh(), &info).unwrap();
        play(&scenario, 1, true, |f| r.record(f.as_ref()).unwrap());
        messages = r.finish().unwrap().message_count;
    });
    let inline = best_of(reps, || {
        let mut w = BagWriter::create(&fresh(), BagOptions::default(), info.to_custom()).unwrap();
        play(&scenario, 1, true, |f| {
            bags::write_frame(&mut w, f.as_ref()).unwrap()
        });
        w.finish().unwrap();
    });
    // The writer's part alone: pre-encoded bytes into a bag.
    let mut encoded: Vec<(String, &'static str, Vec<u8>)> = Vec::new();
    play(&scenario, 1, true, |f| {
        let mut e = Vec::new();
        for o in &f.observations {
            let topic = msgs::topics::observation(&o.agent_id);
            let mut b = Vec::new();
            msgs::cdr::encode_observation_into(&mut b, o);
            e.push((topic, "mcaa_msgs/msg/AgentObservation", b));
        }
        for a in f.actions.iter().flatten() {
            let topic = msgs::topics::action(&a.agent_id);
            e.push((
                topic,
                "mcaa_msgs/msg/AgentAction",
                msgs::cdr::encode(a).unwrap(),
            ));
        }
        e.push((
            "/clock".into(),
            "rosgraph_msgs/msg/Clock",
            msgs::cdr::encode(&f.clock).unwrap(),
        ));
        e.push((
            "/env/state".into(),
            "mcaa_msgs/msg/EnvState",
            msgs::cdr::encode(&f.state).unwrap(),
        ));
        e.push((
            "/env/markers".into(),
            "visualization_msgs/msg/MarkerArray",
            msgs::cdr::encode(&f.markers).unwrap(),
        ));
        encoded.extend(e);
    });
    let bytes: usize = encoded.iter().map(|e| e.2.len()).sum();
    let write = best_of(reps, || {
        let mut w = BagWriter::create(&fresh(), BagOptions::default(), Default::default()).unwrap();
        for (t, ty, d) in &encoded {
            w.write_cdr(t, ty, String::new, None, d, None, 0).unwrap();
        }
        w.finish().unwrap();
    });
    let _ = std::fs::remove_dir_all(&dir);
    println!("{EPISODES} episodes of loose, greedy team, best of {reps}");
    println!("  simulate                      {:>8.1} ms", plain * 1e3);
    println!(
        "  simulate + frames built       {:>8.1} ms  (one episode at a time)",
        framed * 1e3
    );
    println!(
        "  simulate --record             {:>8.1} ms  ({messages} messages)",
        recorded * 1e3
    );
    println!("  the same on one thread, serde  {:>8.1} ms", inline * 1e3);
    println!(
        "  writer's thread: MCAP + zstd  {:>8.1} ms  ({:.0} MB of CDR, {:.0} MB/s)",
        write * 1e3,
        bytes as f64 / 1e6,
        bytes as f64 / 1e6 / write
    );
    println!("recording cost: {:.2}x simulate", recorded / plain);
}
