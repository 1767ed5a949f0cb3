//! The same bundle, scenario and seeds over DDS and in process: every state equal, bit for bit,
//! with stations that read their slot and agents that remember (`ppo.memory`).

use crate::common::*;
use env_sim::scripted::run_episodes;
use env_sim::{EnvBatch, Scenario};
use nodes::{AgentHost, AgentTimeouts, SimulatorNode};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[test]
fn a_team_over_dds_plays_exactly_the_in_process_episode() {
    play_over_dds_equal_to_in_process(false);
}

/// The team host's nodes on the simulator's own participant (`launch --agents in-process`): the
/// samples go through the participant's local delivery, never a socket, and nothing changes.
#[test]
fn a_team_on_the_simulators_participant_plays_exactly_the_in_process_episode() {
    play_over_dds_equal_to_in_process(true);
}

/// `shared`: the agents' nodes on the simulator's participant, else on one of their own.
fn play_over_dds_equal_to_in_process(shared: bool) {
    let scenario = Scenario::load("loose").unwrap();
    let team = small_team();
    // Stations that read their slot: each agent node knows its slot only from the bundle.
    let bundle = slot_reading_bundle(&scenario, team, 3);
    assert!(bundle.policies.iter().any(|p| p.spec.slot_input));
    assert!(bundle.policies.iter().all(|p| !p.spec.memory.is_empty()));
    let seeds = [11u64, 12];

    // In process: the bundle's controller over a batch of both episodes.
    let mut batch = EnvBatch::uniform(&scenario, team, seeds.len()).unwrap();
    let mut controller = bundle.controller(&batch).unwrap();
    let mut want: Vec<Vec<String>> = vec![Vec::new(); seeds.len()];
    run_episodes(&mut batch, &mut controller, &seeds, |b| {
        for (e, w) in want.iter_mut().enumerate() {
            w.push(serde_json::to_string(&b.snapshot(e, e as u32)).unwrap());
        }
    })
    .unwrap();

    // Over DDS: the team host on a thread, the simulator here.
    let lease = crate::domain::lease();
    let domain = lease.id();
    let stop = Arc::new(AtomicBool::new(false));
    let sim_ctx = context(domain);
    let host_ctx = if shared {
        sim_ctx.clone()
    } else {
        context(domain)
    };
    let mut host = AgentHost::new(&host_ctx, &bundle, &[]).unwrap();
    let host_stop = stop.clone();
    let agents = std::thread::spawn(move || host.run(&host_stop, AgentTimeouts::default()));
    // A minute per step: a loaded machine answers late, not never; a lost answer still fails.
    let mut sim = SimulatorNode::new(&sim_ctx, &scenario, team, patient()).unwrap();
    for (e, &seed) in seeds.iter().enumerate() {
        let mut got = Vec::new();
        let mut every = EveryActionArrived::default();
        let score = sim
            .run_episode(seed, &stop, |p| {
                every.check(&p);
                got.push(serde_json::to_string(&p.batch.snapshot(0, e as u32)).unwrap());
                // The message carries the same state.
                assert_eq!(
                    &msgs::state_from_msg(p.frame.state).unwrap(),
                    &p.batch.snapshot(0, e as u32)
                );
            })
            .unwrap();
        assert_eq!(got.len(), 61);
        let first = got.iter().zip(&want[e]).position(|(a, b)| a != b);
        assert_eq!(first, None, "episode {e} differs from state {first:?} on");
        assert_eq!(score, batch.episode_score(e));
    }
    stop.store(true, Ordering::Relaxed);
    agents.join().unwrap().unwrap();
}
