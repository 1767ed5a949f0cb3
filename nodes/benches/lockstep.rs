//! Lockstep over loopback DDS: steps per second for a team of 20 (the team host in this
//! process's threads, and one agent process per slot), and one agent node's observation-to-
//! action latency (p50, p99).
//!
//! `cargo bench -p nodes --bench lockstep` (release; builds `mcaa-agent` for the process case).

use env_sim::{Scenario, Species};
use msgs::mcaa_msgs::{AgentAction, AgentObservation};
use nodes::{
    AgentHost, AgentTimeouts, DdsSettings, DiscoveryRange, Lockstep, SimulatorNode, topics,
};
use policies::TeamBundle;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

// The tests' leased DDS domains: a bench run never meets a test run or another bench run.
#[path = "../../tests/support/domain.rs"]
mod domain;

fn bundle(scenario: &Scenario) -> TeamBundle {
    TeamBundle::untrained(scenario, scenario.team, 1)
}

fn ctx(domain: u16) -> ros2_client::Context {
    DdsSettings {
        domain_id: domain,
        range: DiscoveryRange::Localhost,
        security: None,
    }
    .context()
    .unwrap()
}

/// Steps per second over `episodes` episodes after one warm-up episode. Panics unless every
/// active agent answered every state: a team that went quiet would make the steps fast and the figure
/// a lie.
fn steps_per_second(sim: &mut SimulatorNode, episodes: u64, stop: &Arc<AtomicBool>) -> f64 {
    sim.run_episode(0, stop, |_| {}).unwrap();
    let (mut answered, mut asked) = (0usize, 0usize);
    let start = Instant::now();
    for e in 1..=episodes {
        sim.run_episode(e, stop, |p| {
            // The agents the simulator waited for (an agent run dry is inactive).
            if p.batch.t() > 0 {
                for (a, &acting) in p.frame.actions.iter().zip(p.acting) {
                    asked += usize::from(acting);
                    answered += usize::from(acting && a.is_some());
                }
            }
        })
        .unwrap();
    }
    let rate = (episodes * 60) as f64 / start.elapsed().as_secs_f64();
    assert_eq!(
        answered,
        asked,
        "{} of {asked} actions missing",
        asked - answered
    );
    rate
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("lockstep: run with `cargo bench -p nodes --bench lockstep`");
        return;
    }
    // `LOCKSTEP_EPISODES` (default 10) episodes a measure; `LOCKSTEP_ONLY=host` (or `process`,
    // `latency`) runs one part alone, as a profile of it needs.
    let episodes: u64 = std::env::var("LOCKSTEP_EPISODES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10);
    let only = std::env::var("LOCKSTEP_ONLY").ok();
    let part = |name: &str| only.as_deref().is_none_or(|o| o == name);
    let scenario = Scenario::load("loose").unwrap();
    let b = bundle(&scenario);
    let team = b.team();
    println!("team of {} (loose), loopback DDS", team.total());

    // The team host: every slot its own node, on a thread of this process; first on the
    // simulator's participant (one a process, as rcl makes one a context, and as `launch
    // --agents in-process` runs), then on a participant of its own (as the team host process of
    // `launch --agents host` has, here without the process boundary).
    for (label, shared) in [
        ("team host, one participant", true),
        ("team host, two participants", false),
    ] {
        if !part("host") {
            break;
        }
        let stop = Arc::new(AtomicBool::new(false));
        let host_domain = domain::lease();
        let sim_ctx = ctx(host_domain.id());
        let host_ctx = if shared {
            sim_ctx.clone()
        } else {
            ctx(host_domain.id())
        };
        let mut host = AgentHost::new(&host_ctx, &b, &[]).unwrap();
        let s = stop.clone();
        let t = std::thread::spawn(move || host.run(&s, AgentTimeouts::default()));
        let mut sim = SimulatorNode::new(&sim_ctx, &scenario, team, Lockstep::default()).unwrap();
        let host_rate = steps_per_second(&mut sim, episodes, &stop);
        println!("{label:<30}{host_rate:8.0} steps/s");
        stop.store(true, Ordering::Relaxed);
        t.join().unwrap().unwrap();
        drop(sim);
    }

    // One process per slot: the inference-only agent binary.
    let exe = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/release/mcaa-agent");
    if !part("process") {
    } else if exe.exists() {
        let dir = std::env::temp_dir().join(format!("mcaa-bench-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("team.safetensors");
        b.save(&path).unwrap();
        // The simulator's participant first, as `mcaa launch` does: on loopback, RustDDS
        // announces itself to the first 12 participant ids of a domain only, so the node every
        // agent must find has to hold one of them.
        let process_domain = domain::lease();
        let c = ctx(process_domain.id());
        let stop = Arc::new(AtomicBool::new(false));
        let mut sim = SimulatorNode::new(&c, &scenario, team, Lockstep::default()).unwrap();
        let mut children: Vec<std::process::Child> = b
            .meta
            .slots
            .iter()
            .map(|slot| {
                std::process::Command::new(&exe)
                    .args(["--bundle", path.to_str().unwrap(), "--slot", &slot.agent_id])
                    .env("ROS_DOMAIN_ID", process_domain.env())
                    .env("RUST_LOG", "error")
                    .spawn()
                    .unwrap()
            })
            .collect();
        let rate = steps_per_second(&mut sim, episodes, &stop);
        println!("{:<30}{rate:8.0} steps/s", "process per agent");
        for ch in &mut children {
            let _ = ch.kill();
            let _ = ch.wait();
        }
        std::fs::remove_dir_all(&dir).ok();
    } else {
        println!(
            "process per agent:  skipped (build it: cargo build --release -p nodes --bin mcaa-agent)"
        );
    }

    // One agent node's latency: observation published -> action received, on one rover.
    if !part("latency") {
        return;
    }
    let stop = Arc::new(AtomicBool::new(false));
    let probe_domain = domain::lease();
    let mut host = AgentHost::new(&ctx(probe_domain.id()), &b, &["rover_0".into()]).unwrap();
    let s = stop.clone();
    let t = std::thread::spawn(move || host.run(&s, AgentTimeouts::default()));
    let probe = ctx(probe_domain.id());
    let mut node = topics::new_node(&probe, "/", "bench_probe").unwrap();
    let obs =
        topics::publisher::<AgentObservation>(&mut node, &topics::observation("rover_0")).unwrap();
    let act = topics::subscription::<AgentAction>(&mut node, &topics::action("rover_0")).unwrap();
    let data = vec![0.3f32; scenario.obs_dim(Species::Rover)];
    let mut lat = Vec::new();
    let mut step = 0u32;
    let warm = Instant::now();
    while lat.len() < 2000 {
        step += 1;
        let sent = Instant::now();
        let o = AgentObservation {
            agent_id: "rover_0".into(),
            step,
            data: data.clone(),
            ..Default::default()
        };
        topics::publish(&obs, o, Duration::from_millis(100)).unwrap();
        let deadline = sent + Duration::from_millis(200);
        let mut answered = false;
        while Instant::now() < deadline {
            if let Ok(Some((a, _))) = act.take()
                && a.step == step
            {
                answered = true;
                break;
            }
            std::hint::spin_loop();
        }
        // The first answers wait for discovery; time only the settled ones.
        if answered && warm.elapsed() > Duration::from_secs(1) {
            lat.push(sent.elapsed().as_secs_f64() * 1e6);
        }
    }
    lat.sort_by(f64::total_cmp);
    println!(
        "agent latency:      p50 {:.0} us, p99 {:.0} us (observation to action, {} samples)",
        lat[lat.len() / 2],
        lat[lat.len() * 99 / 100],
        lat.len()
    );
    stop.store(true, Ordering::Relaxed);
    t.join().unwrap().unwrap();
}
