//! Agents that die, go silent, send garbage or outlive the simulator; slots a bundle lacks.

use crate::common::*;
use env_sim::Scenario;
use msgs::mcaa_msgs::{AgentAction, AgentObservation};
use nodes::{AgentExit, AgentHost, AgentTimeouts, Lockstep, SimulatorNode, topics};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

fn quick() -> Lockstep {
    Lockstep {
        start_timeout: Duration::from_secs(20),
        step_timeout: Duration::from_millis(300),
        resend: Duration::from_millis(30),
        max_missed: 2,
    }
}

fn slots_but(bundle: &policies::TeamBundle, skip: &str) -> Vec<String> {
    bundle
        .meta
        .slots
        .iter()
        .map(|s| s.agent_id.clone())
        .filter(|s| s != skip)
        .collect()
}

/// rover_0's node is stopped on state 10: after `max_missed` silent steps it is inactive, and
/// the episode plays to its end.
#[test]
fn an_agent_killed_mid_episode_goes_inactive_and_the_episode_completes() {
    let scenario = Scenario::load("loose").unwrap();
    let team = small_team();
    let bundle = random_bundle(&scenario, team, 4);
    const DOMAIN: u16 = 62;
    let stop = Arc::new(AtomicBool::new(false));
    let rover0_stop = Arc::new(AtomicBool::new(false));
    let mut others =
        AgentHost::new(&context(DOMAIN), &bundle, &slots_but(&bundle, "rover_0")).unwrap();
    let mut rover0 = AgentHost::new(&context(DOMAIN), &bundle, &["rover_0".into()]).unwrap();
    let (s1, s2) = (stop.clone(), rover0_stop.clone());
    let t1 = std::thread::spawn(move || others.run(&s1, AgentTimeouts::default()));
    let t2 = std::thread::spawn(move || rover0.run(&s2, AgentTimeouts::default()));
    let mut sim = SimulatorNode::new(&context(DOMAIN), &scenario, team, quick()).unwrap();
    let mut active = Vec::new();
    let mut x = Vec::new();
    sim.run_episode(5, &stop, |p| {
        let r = p.batch.agents(env_sim::Species::Rover);
        active.push(r.active[0]);
        x.push(r.x[0]);
        if p.batch.t() == 10 {
            rover0_stop.store(true, Ordering::Relaxed);
        }
    })
    .unwrap();
    assert_eq!(active.len(), 61, "the episode completes");
    // Random policies may run dry on their own; this one lasts past state 10.
    assert!(active[..=10].iter().all(|&a| a), "{active:?}");
    let lost = active
        .iter()
        .position(|&a| !a)
        .expect("rover_0 goes inactive");
    assert!((11..=14).contains(&lost), "inactive from state {lost}");
    assert!(
        x[lost..].iter().all(|&v| v == x[lost]),
        "an inactive rover stays put"
    );
    stop.store(true, Ordering::Relaxed);
    assert_eq!(t1.join().unwrap().unwrap(), AgentExit::Stopped);
    assert_eq!(t2.join().unwrap().unwrap(), AgentExit::Stopped);
}

/// rover_0 answers every observation with something unusable: each is refused and replaced by
/// the zero action (it never moves), and since it is heard it is not taken for lost.
#[test]
fn malformed_stale_and_out_of_range_actions_become_zero_actions() {
    let scenario = Scenario::load("loose").unwrap();
    let team = small_team();
    let bundle = random_bundle(&scenario, team, 5);
    const DOMAIN: u16 = 63;
    let stop = Arc::new(AtomicBool::new(false));
    let mut others =
        AgentHost::new(&context(DOMAIN), &bundle, &slots_but(&bundle, "rover_0")).unwrap();
    let s1 = stop.clone();
    let t1 = std::thread::spawn(move || others.run(&s1, AgentTimeouts::default()));
    // The rogue rover_0: a raw node answering with garbage.
    let mut node = topics::new_node(&context(DOMAIN), "/", "rogue").unwrap();
    let obs = topics::subscription::<AgentObservation>(&mut node, &topics::observation("rover_0"))
        .unwrap();
    let act = topics::publisher::<AgentAction>(&mut node, &topics::action("rover_0")).unwrap();
    let s2 = stop.clone();
    let rogue = std::thread::spawn(move || {
        let _node = node;
        let mut n = 0usize;
        while !s2.load(Ordering::Relaxed) {
            match obs.take() {
                Ok(Some((o, _))) if !o.done => {
                    let (id, step, data) = match n % 7 {
                        0 => ("rover_0", o.step, vec![f32::NAN, 0.0, 5.0]),
                        1 => ("rover_0", o.step, vec![1.0, f32::INFINITY, 5.0]),
                        2 => ("rover_0", o.step, vec![1.0, 1.0, 20.0]),
                        3 => ("rover_0", o.step, vec![1.0, 1.0]),
                        4 => ("rover_9", o.step, vec![1.0, 1.0, 5.0]),
                        5 => ("rover_0", o.step + 1, vec![1.0, 1.0, 5.0]),
                        _ => ("rover_0", o.step, vec![-2.5, 1.0, 5.0]),
                    };
                    n += 1;
                    let msg = AgentAction {
                        agent_id: id.into(),
                        step,
                        data,
                        ..Default::default()
                    };
                    let _ = topics::publish(&act, msg, Duration::from_millis(100));
                }
                Ok(_) => std::thread::sleep(Duration::from_micros(200)),
                Err(_) => {}
            }
        }
    });
    let mut sim = SimulatorNode::new(&context(DOMAIN), &scenario, team, quick()).unwrap();
    let mut trace = Vec::new();
    sim.run_episode(6, &stop, |p| {
        let r = p.batch.agents(env_sim::Species::Rover);
        trace.push((
            r.x[0],
            r.y[0],
            r.active[0],
            p.batch.energy_fraction(env_sim::Species::Rover, 0),
        ));
    })
    .unwrap();
    stop.store(true, Ordering::Relaxed);
    rogue.join().unwrap();
    t1.join().unwrap().unwrap();
    assert_eq!(trace.len(), 61);
    let (x0, y0, _, _) = trace[0];
    for (t, &(x, y, active, energy)) in trace.iter().enumerate() {
        assert_eq!((x, y), (x0, y0), "state {t}: a zero action does not move");
        assert!(active, "state {t}: a rover that answers is not lost");
        // The zero action: radius 3 (the bottom of its range), speed 0: 1.5 a step of 150.
        let want = (150.0 - 1.5 * t as f32) / 150.0;
        assert!(
            (energy - want).abs() < 1e-5,
            "state {t}: energy {energy}, want {want}"
        );
    }
}

#[test]
fn agents_exit_cleanly_when_the_simulator_goes_away() {
    let scenario = Scenario::load("loose").unwrap();
    let team = small_team();
    let bundle = random_bundle(&scenario, team, 6);
    const DOMAIN: u16 = 64;
    let stop = Arc::new(AtomicBool::new(false));
    let never = Arc::new(AtomicBool::new(false));
    let mut host = AgentHost::new(&context(DOMAIN), &bundle, &[]).unwrap();
    let timeouts = AgentTimeouts {
        start: Duration::from_secs(20),
        idle: Duration::from_millis(700),
    };
    let agents = std::thread::spawn(move || (host.run(&never, timeouts), Instant::now()));
    {
        let mut sim = SimulatorNode::new(&context(DOMAIN), &scenario, team, quick()).unwrap();
        sim.run_episode(7, &stop, |_| {}).unwrap();
    }
    let gone = Instant::now();
    let (exit, at) = agents.join().unwrap();
    assert_eq!(exit.unwrap(), AgentExit::SimulatorGone);
    let waited = at - gone;
    assert!(
        waited < Duration::from_secs(3),
        "exited {waited:?} after the simulator"
    );

    // With no simulator at all: a clear error after the start timeout.
    let mut host = AgentHost::new(&context(65), &bundle, &["rover_1".into()]).unwrap();
    let e = host
        .run(
            &Arc::new(AtomicBool::new(false)),
            AgentTimeouts {
                start: Duration::from_millis(300),
                idle: Duration::from_secs(1),
            },
        )
        .unwrap_err();
    assert!(matches!(e, nodes::Error::NoSimulator(_)), "{e}");
}

#[test]
fn a_slot_the_bundle_lacks_is_refused_by_name() {
    let scenario = Scenario::load("loose").unwrap();
    let bundle = random_bundle(&scenario, small_team(), 7);
    let e = AgentHost::new(&context(66), &bundle, &["rover_9".into()])
        .err()
        .unwrap();
    let msg = e.to_string();
    assert!(
        msg.contains("rover_9") && msg.contains("rover_0, rover_1, rover_2, drone_0"),
        "{msg}"
    );
}

/// An observation of the wrong length gets no answer (the agent never acts on part of one); the
/// right length gets one.
#[test]
fn a_wrong_length_observation_is_not_answered() {
    let scenario = Scenario::load("loose").unwrap();
    let bundle = random_bundle(&scenario, small_team(), 8);
    const DOMAIN: u16 = 67;
    let stop = Arc::new(AtomicBool::new(false));
    let mut host = AgentHost::new(&context(DOMAIN), &bundle, &["rover_0".into()]).unwrap();
    let s = stop.clone();
    let agent = std::thread::spawn(move || host.run(&s, AgentTimeouts::default()));
    let mut node = topics::new_node(&context(DOMAIN), "/", "probe").unwrap();
    let obs =
        topics::publisher::<AgentObservation>(&mut node, &topics::observation("rover_0")).unwrap();
    let act = topics::subscription::<AgentAction>(&mut node, &topics::action("rover_0")).unwrap();
    let ask = |len: usize, step: u32| {
        let deadline = Instant::now() + Duration::from_millis(1500);
        while Instant::now() < deadline {
            let o = AgentObservation {
                agent_id: "rover_0".into(),
                step,
                data: vec![0.5; len],
                ..Default::default()
            };
            let _ = topics::publish(&obs, o, Duration::from_millis(100));
            std::thread::sleep(Duration::from_millis(50));
            while let Ok(Some((a, _))) = act.take() {
                if a.step == step {
                    return Some(a);
                }
            }
        }
        None
    };
    assert!(ask(26, 1).is_none(), "answered a 26-value observation");
    let a = ask(27, 2).expect("a 27-value observation is answered");
    assert_eq!(a.data.len(), 3);
    let (lo, hi) = (
        env_sim::Species::Rover.action_low(),
        env_sim::Species::Rover.action_high(),
    );
    assert!(
        a.data
            .iter()
            .enumerate()
            .all(|(c, &v)| v >= lo[c] && v <= hi[c])
    );
    stop.store(true, Ordering::Relaxed);
    agent.join().unwrap().unwrap();
}

/// Arbitrary bytes published as an action (on the simulator's subscription) and as an
/// observation (on an agent's) are refused by the decoders and change nothing: the episode
/// equals the in-process one.
#[test]
fn garbage_on_the_subscribed_topics_changes_nothing() {
    #[derive(serde::Serialize, Clone)]
    struct Garbage {
        bytes: Vec<u8>,
    }
    let scenario = Scenario::load("loose").unwrap();
    let team = small_team();
    let bundle = random_bundle(&scenario, team, 9);
    let mut batch = env_sim::EnvBatch::uniform(&scenario, team, 1).unwrap();
    let mut controller = bundle.controller(&batch).unwrap();
    let mut want = Vec::new();
    env_sim::scripted::run_episodes(&mut batch, &mut controller, &[13], |b| {
        want.push(serde_json::to_string(&b.snapshot(0, 0)).unwrap())
    })
    .unwrap();

    const DOMAIN: u16 = 68;
    let stop = Arc::new(AtomicBool::new(false));
    let mut host = AgentHost::new(&context(DOMAIN), &bundle, &[]).unwrap();
    let s1 = stop.clone();
    let agents = std::thread::spawn(move || host.run(&s1, AgentTimeouts::default()));
    let mut node = topics::new_node(&context(DOMAIN), "/", "vandal").unwrap();
    let garbage_pub = |node: &mut ros2_client::Node, topic: &str, ty: &str| {
        let t = node
            .create_topic(
                &ros2_client::Name::parse(topic).unwrap(),
                ros2_client::MessageTypeName::new("mcaa_msgs", ty),
                &topics::qos(),
            )
            .unwrap();
        node.create_publisher::<Garbage>(&t, None).unwrap()
    };
    let on_action = garbage_pub(&mut node, &topics::action("rover_0"), "AgentAction");
    let on_obs = garbage_pub(
        &mut node,
        &topics::observation("rover_1"),
        "AgentObservation",
    );
    let s2 = stop.clone();
    let vandal = std::thread::spawn(move || {
        let _node = node;
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut sent = 0;
        while !s2.load(Ordering::Relaxed) {
            let len = (x % 97) as usize;
            let bytes: Vec<u8> = (0..len)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    x as u8
                })
                .collect();
            let _ = on_action.publish(Garbage {
                bytes: bytes.clone(),
            });
            let _ = on_obs.publish(Garbage { bytes });
            sent += 1;
            std::thread::sleep(Duration::from_millis(2));
        }
        sent
    });
    let mut sim =
        SimulatorNode::new(&context(DOMAIN), &scenario, team, Lockstep::default()).unwrap();
    let mut got = Vec::new();
    sim.run_episode(13, &stop, |p| {
        got.push(serde_json::to_string(&p.batch.snapshot(0, 0)).unwrap())
    })
    .unwrap();
    stop.store(true, Ordering::Relaxed);
    let sent = vandal.join().unwrap();
    agents.join().unwrap().unwrap();
    assert!(sent > 20, "only {sent} garbage messages");
    assert_eq!(got, want);
}
