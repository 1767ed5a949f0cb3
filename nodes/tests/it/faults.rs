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
        ..Lockstep::default()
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

/// A raw rover_0 node on `domain` (the rest of the team is an [`AgentHost`]): every
/// observation it takes (re-sent ones included) goes to `answer`, which says what to send back,
/// if anything; it stops, dropping its node, when `answer` returns `Err(())` or on `stop`.
fn scripted_rover0(
    domain: u16,
    stop: Arc<AtomicBool>,
    mut answer: impl FnMut(&AgentObservation) -> Result<Option<AgentAction>, ()> + Send + 'static,
) -> std::thread::JoinHandle<()> {
    let mut node = topics::new_node(&context(domain), "/", "scripted_rover_0").unwrap();
    let obs = topics::subscription::<AgentObservation>(&mut node, &topics::observation("rover_0"))
        .unwrap();
    let act = topics::publisher::<AgentAction>(&mut node, &topics::action("rover_0")).unwrap();
    std::thread::spawn(move || {
        let _node = node;
        while !stop.load(Ordering::Relaxed) {
            match obs.take() {
                Ok(Some((o, _))) if !o.done => match answer(&o) {
                    Ok(Some(a)) => {
                        topics::publish(&act, a, Duration::from_secs(5)).unwrap();
                    }
                    Ok(None) => {}
                    Err(()) => return,
                },
                Ok(_) => std::thread::sleep(Duration::from_micros(200)),
                Err(_) => {}
            }
        }
    })
}

/// A valid action of rover_0 for `o`, stamped `stamp`: a diagonal step, two out and two back
/// (it moves, stays near where it began, far from the walls' clamp), at the smallest radius (it
/// never runs dry in an episode).
fn moving(o: &AgentObservation, stamp: msgs::builtin_interfaces::Time) -> AgentAction {
    let d = if (o.step / 2).is_multiple_of(2) {
        1.0
    } else {
        -1.0
    };
    let mut a = AgentAction {
        agent_id: "rover_0".into(),
        step: o.step,
        data: vec![d, d, 3.0],
        ..Default::default()
    };
    a.header.stamp = stamp;
    a
}

/// rover_0 plays an episode with `answer` (the rest of the team, random policies, on a host):
/// rover_0's (active, x, y) on every state.
fn play_with_scripted_rover0(
    seed: u64,
    lockstep: Lockstep,
    answer: impl FnMut(&AgentObservation) -> Result<Option<AgentAction>, ()> + Send + 'static,
) -> Vec<(bool, f32, f32)> {
    play_episodes_with_scripted_rover0(seed, lockstep, 1, answer).remove(0)
}

/// As [`play_with_scripted_rover0`], `episodes` episodes one after another on one simulator.
fn play_episodes_with_scripted_rover0(
    seed: u64,
    lockstep: Lockstep,
    episodes: u64,
    answer: impl FnMut(&AgentObservation) -> Result<Option<AgentAction>, ()> + Send + 'static,
) -> Vec<Vec<(bool, f32, f32)>> {
    let scenario = Scenario::load("loose").unwrap();
    let team = small_team();
    let bundle = random_bundle(&scenario, team, 4);
    let lease = crate::domain::lease();
    let domain = lease.id();
    let stop = Arc::new(AtomicBool::new(false));
    let mut others =
        AgentHost::new(&context(domain), &bundle, &slots_but(&bundle, "rover_0")).unwrap();
    let s1 = stop.clone();
    let t1 = std::thread::spawn(move || others.run(&s1, AgentTimeouts::default()));
    let t2 = scripted_rover0(domain, stop.clone(), answer);
    let mut sim = SimulatorNode::new(&context(domain), &scenario, team, lockstep).unwrap();
    let mut traces = Vec::new();
    for e in 0..episodes {
        let mut trace = Vec::new();
        sim.run_episode(seed + e, &stop, |p| {
            let r = p.batch.agents(env_sim::Species::Rover);
            trace.push((r.active[0], r.x[0], r.y[0]));
        })
        .unwrap();
        assert_eq!(trace.len(), 61, "the episode completes");
        traces.push(trace);
    }
    stop.store(true, Ordering::Relaxed);
    // Stopped, or gone on its own once the episode ended: either way without an error.
    t1.join().unwrap().unwrap();
    t2.join().unwrap();
    traces
}

/// The episode of an observation, from its stamp (episode e, state t is e (T + 1) + t seconds).
fn episode_of(o: &AgentObservation) -> u32 {
    o.header.stamp.sec as u32 / 61
}

/// rover_0 answers episode 0 up to state 9, is silent through episode 1 until its state 30,
/// then answers everything. Lost in episode 0 (from state 12), it starts episode 1 inactive,
/// where before it started active and was waited for again; its answer in episode 1 brings it
/// back, active from state 0 of episode 2, and moving.
#[test]
fn a_lost_agent_stays_lost_in_later_episodes_until_it_answers() {
    let lockstep = quick();
    let traces = play_episodes_with_scripted_rover0(11, lockstep, 3, |o| {
        let silent = match episode_of(o) {
            0 => o.step > 9,
            1 => o.step < 30,
            _ => false,
        };
        Ok((!silent).then(|| moving(o, o.header.stamp)))
    });
    let first_inactive = |t: &Vec<(bool, f32, f32)>| t.iter().position(|s| !s.0);
    assert_eq!(
        first_inactive(&traces[0]),
        Some(10 + lockstep.max_missed as usize)
    );
    assert!(
        traces[1].iter().all(|s| !s.0),
        "episode 1: inactive from state 0, {:?}",
        traces[1].iter().map(|s| s.0).collect::<Vec<_>>()
    );
    assert_eq!(first_inactive(&traces[2]), None, "episode 2: back");
    assert_ne!(
        (traces[2][1].1, traces[2][1].2),
        (traces[2][0].1, traces[2][0].2),
        "episode 2: its action moves it"
    );
}

/// rover_0 acts at the largest radius, runs dry in episode 0 (by state 28: 150 energy at 5.4 a
/// step), answers on while nothing waits for it, and dies at state 40. Its departure is seen
/// though it was not waited for: it starts episode 1 inactive (lost), where before it started
/// active and was waited for until the miss count caught it.
#[test]
fn an_agent_that_leaves_while_out_of_energy_starts_the_next_episode_lost() {
    let lockstep = quick();
    let traces = play_episodes_with_scripted_rover0(12, lockstep, 2, |o| {
        if episode_of(o) > 0 || o.step > 40 {
            return Err(()); // killed: its node goes away
        }
        let mut a = moving(o, o.header.stamp);
        a.data[2] = 10.0;
        Ok(Some(a))
    });
    let dry = traces[0]
        .iter()
        .position(|s| !s.0)
        .expect("rover_0 runs dry in episode 0");
    assert!((20..=28).contains(&dry), "dry from state {dry}");
    assert!(
        traces[1].iter().all(|s| !s.0),
        "episode 1: inactive from state 0, {:?}",
        traces[1].iter().map(|s| s.0).collect::<Vec<_>>()
    );
}

/// rover_0 answers states 0..=9 (state 9 once only, so no late repeat of it can arrive) and
/// dies. The episode plays to its end, rover_0 inactive from the state after the one DDS says
/// its writer is gone, or by the miss count (the silent rover of
/// `a_lost_agent_stays_lost_in_later_episodes_until_it_answers` pins that rule exactly).
#[test]
fn an_agent_killed_mid_episode_goes_inactive_and_the_episode_completes() {
    let lockstep = quick();
    let mut answered_9 = false;
    let trace = play_with_scripted_rover0(5, lockstep, move |o| match o.step {
        0..=8 => Ok(Some(moving(o, o.header.stamp))),
        9 if !answered_9 => {
            answered_9 = true;
            Ok(Some(moving(o, o.header.stamp)))
        }
        9 => Ok(None),
        _ => Err(()), // killed: its node goes away
    });
    let active: Vec<bool> = trace.iter().map(|t| t.0).collect();
    let lost = active
        .iter()
        .position(|&a| !a)
        .expect("rover_0 goes inactive");
    // Its action writer goes with its node: once DDS has told the simulator, it is lost on the
    // first state it leaves unanswered (10, so inactive from 11); at the latest, by the miss
    // count, inactive from 10 + max_missed = 12.
    assert!(
        (11..=10 + lockstep.max_missed as usize).contains(&lost),
        "inactive from state {lost}: {active:?}"
    );
    assert!(active[lost..].iter().all(|&a| !a), "{active:?}");
    assert!(
        trace[lost..]
            .iter()
            .all(|t| (t.1, t.2) == (trace[lost].1, trace[lost].2)),
        "an inactive rover stays put"
    );
}

/// rover_0 answers the even states only: never `max_missed` (2) misses in a row, so it is never
/// taken for lost, and it moves on the states its action produced.
#[test]
fn an_agent_answering_every_other_step_stays_active() {
    let lockstep = quick();
    assert_eq!(lockstep.max_missed, 2);
    let trace = play_with_scripted_rover0(6, lockstep, |o| {
        Ok(o.step.is_multiple_of(2).then(|| moving(o, o.header.stamp)))
    });
    for (t, s) in trace.iter().enumerate() {
        assert!(
            s.0,
            "state {t}: inactive, though it answers every other step"
        );
    }
    // States 1, 3, ... come from its action; 2, 4, ... from the zero action (it stays put).
    for t in 1..trace.len() {
        let moved = (trace[t].1, trace[t].2) != (trace[t - 1].1, trace[t - 1].2);
        assert_eq!(
            moved,
            t % 2 == 1,
            "state {t}: {:?} -> {:?}",
            trace[t - 1],
            trace[t]
        );
    }
}

/// A peer that leaves the header empty (zero stamp) is matched on the step alone: its valid
/// action is applied (rover_0 moves on every state).
#[test]
fn a_zero_stamped_valid_action_is_applied() {
    let trace = play_with_scripted_rover0(7, quick(), |o| Ok(Some(moving(o, Default::default()))));
    for t in 1..trace.len() {
        assert!(trace[t].0, "state {t}: inactive");
        assert_ne!(
            (trace[t].1, trace[t].2),
            (trace[t - 1].1, trace[t - 1].2),
            "state {t}: the zero-stamped action was not applied"
        );
    }
}

/// An action for the right step stamped with another episode's time (the next episode's state of
/// the same step, `steps + 1` s later) is not this step's answer: rover_0 acts with the zero
/// action (stays put) on every state, and since it is heard it is not taken for lost.
#[test]
fn the_right_step_with_another_episodes_stamp_is_not_applied() {
    // rover_0 never gives state 0 a usable answer, so the first state waits out the whole start
    // timeout: a short one (the others match in well under a second; a rover_0 not yet matched
    // then is one miss, never the two in a row that deactivate it).
    let lockstep = Lockstep {
        start_timeout: Duration::from_secs(4),
        step_timeout: Duration::from_millis(120),
        ..quick()
    };
    let trace = play_with_scripted_rover0(8, lockstep, |o| {
        let mut other = o.header.stamp;
        other.sec += 61;
        Ok(Some(moving(o, other)))
    });
    for (t, s) in trace.iter().enumerate() {
        assert!(s.0, "state {t}: a rover that answers is not lost");
        assert_eq!(
            (s.1, s.2),
            (trace[0].1, trace[0].2),
            "state {t}: an action stamped for another episode was applied"
        );
    }
}

/// What the simulator checks of one action, on its own: a zero stamp is matched on the step,
/// another episode's stamp is refused, as are a stale step and another agent's id.
#[test]
fn check_action_matches_the_stamp_or_a_zero_stamp() {
    use env_sim::Species::Rover;
    use nodes::Refusal;
    let stamp = msgs::sim_time(2, 5, 60);
    let ok = |stamp| AgentAction {
        header: msgs::std_msgs::Header::world(stamp),
        agent_id: "rover_0".into(),
        step: 5,
        data: vec![1.0, 1.0, 5.0],
    };
    let check = |a: &AgentAction| nodes::check_action(Rover, "rover_0", 5, stamp, a);
    assert_eq!(check(&ok(stamp)), Ok(()));
    assert_eq!(check(&ok(Default::default())), Ok(()), "a zero stamp");
    for episode in [1, 3] {
        let other = msgs::sim_time(episode, 5, 60);
        assert_eq!(check(&ok(other)), Err(Refusal::OtherEpisode(other)));
    }
    let mut stale = ok(stamp);
    stale.step = 4;
    assert_eq!(check(&stale), Err(Refusal::Stale(4)));
    let mut wrong = ok(stamp);
    wrong.agent_id = "rover_1".into();
    assert_eq!(check(&wrong), Err(Refusal::OtherAgent("rover_1".into())));
}

/// rover_0 answers every observation with something unusable: each is refused and replaced by
/// the zero action (it never moves), and since it is heard it is not taken for lost.
#[test]
fn malformed_stale_and_out_of_range_actions_become_zero_actions() {
    let scenario = Scenario::load("loose").unwrap();
    let team = small_team();
    let bundle = random_bundle(&scenario, team, 5);
    let lease = crate::domain::lease();
    let domain = lease.id();
    let stop = Arc::new(AtomicBool::new(false));
    let mut others =
        AgentHost::new(&context(domain), &bundle, &slots_but(&bundle, "rover_0")).unwrap();
    let s1 = stop.clone();
    let t1 = std::thread::spawn(move || others.run(&s1, AgentTimeouts::default()));
    // The rogue rover_0: a raw node answering with garbage.
    let mut node = topics::new_node(&context(domain), "/", "rogue").unwrap();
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
    let mut sim = SimulatorNode::new(&context(domain), &scenario, team, quick()).unwrap();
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
    let lease = crate::domain::lease();
    let domain = lease.id();
    let stop = Arc::new(AtomicBool::new(false));
    let never = Arc::new(AtomicBool::new(false));
    let mut host = AgentHost::new(&context(domain), &bundle, &[]).unwrap();
    let timeouts = AgentTimeouts {
        start: Duration::from_secs(20),
        idle: Duration::from_millis(700),
    };
    let agents = std::thread::spawn(move || (host.run(&never, timeouts), Instant::now()));
    {
        let mut sim = SimulatorNode::new(&context(domain), &scenario, team, quick()).unwrap();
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
    let alone = crate::domain::lease();
    let mut host = AgentHost::new(&context(alone.id()), &bundle, &["rover_1".into()]).unwrap();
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
    let lease = crate::domain::lease();
    let e = AgentHost::new(&context(lease.id()), &bundle, &["rover_9".into()])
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
    let probe = RoverProbe::start();
    let (obs, act) = (&probe.obs, &probe.act);
    let ask = |len: usize, step: u32, patience: Duration| {
        let deadline = Instant::now() + patience;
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
    // Matched first (an answer to a right-length observation): a silence after this is the
    // agent's refusal, not a discovery still under way.
    let (long, short) = (Duration::from_secs(30), Duration::from_millis(1500));
    ask(27, 1, long).expect("a 27-value observation is answered (discovery)");
    assert!(
        ask(26, 2, short).is_none(),
        "answered a 26-value observation"
    );
    assert!(
        ask(28, 3, short).is_none(),
        "answered a 28-value observation"
    );
    let a = ask(27, 4, long).expect("a 27-value observation is answered");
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
    probe.finish();
}

/// An observation sent again (same stamp, same step) is answered with the action already sent,
/// whatever it holds now; the same step of another episode (another stamp: that episode's
/// final observation was lost, as a best-effort reader may lose it) is answered afresh.
#[test]
fn a_repeated_observation_gets_the_same_answer_and_another_episodes_a_new_one() {
    let probe = RoverProbe::start();
    let (obs, act) = (&probe.obs, &probe.act);
    let ask = |sec: u32, value: f32| {
        let stamp = msgs::builtin_interfaces::Time::from_secs(sec);
        let deadline = Instant::now() + Duration::from_secs(30);
        while Instant::now() < deadline {
            let mut o = AgentObservation {
                agent_id: "rover_0".into(),
                step: 5,
                data: vec![value; 27],
                ..Default::default()
            };
            o.header.stamp = stamp;
            let _ = topics::publish(&obs, o, Duration::from_millis(100));
            std::thread::sleep(Duration::from_millis(50));
            while let Ok(Some((a, _))) = act.take() {
                if a.header.stamp == stamp {
                    return a.data;
                }
            }
        }
        panic!("no answer to the observation stamped {sec} s");
    };
    let first = ask(65, 0.1);
    assert_eq!(ask(65, 0.9), first, "a repeat was computed again");
    let other = ask(126, 0.9);
    assert_ne!(
        other, first,
        "another episode's step 5 got the cached answer"
    );
    assert_eq!(ask(126, 0.1), other, "a repeat was computed again");
    probe.finish();
}

/// rover_0 of an untrained `loose` bundle served by an agent host on a leased domain, and a
/// probe node that writes its observations and reads its actions.
struct RoverProbe {
    obs: ros2_client::Publisher<AgentObservation>,
    act: ros2_client::Subscription<AgentAction>,
    stop: Arc<AtomicBool>,
    agent: std::thread::JoinHandle<Result<AgentExit, nodes::Error>>,
    _node: ros2_client::Node,
    _lease: crate::domain::Domain,
}

impl RoverProbe {
    fn start() -> RoverProbe {
        let scenario = Scenario::load("loose").unwrap();
        let bundle = random_bundle(&scenario, small_team(), 8);
        let lease = crate::domain::lease();
        let domain = lease.id();
        let stop = Arc::new(AtomicBool::new(false));
        let mut host = AgentHost::new(&context(domain), &bundle, &["rover_0".into()]).unwrap();
        let s = stop.clone();
        let agent = std::thread::spawn(move || host.run(&s, AgentTimeouts::default()));
        let mut node = topics::new_node(&context(domain), "/", "probe").unwrap();
        let obs = topics::publisher::<AgentObservation>(&mut node, &topics::observation("rover_0"))
            .unwrap();
        let act =
            topics::subscription::<AgentAction>(&mut node, &topics::action("rover_0")).unwrap();
        RoverProbe {
            obs,
            act,
            stop,
            agent,
            _node: node,
            _lease: lease,
        }
    }

    /// Stops the agent host; it must have run without an error.
    fn finish(self) {
        self.stop.store(true, Ordering::Relaxed);
        self.agent.join().unwrap().unwrap();
    }
}

/// Arbitrary bytes published as an action (on the simulator's subscription) and as an
/// observation (on an agent's) are refused by the decoders and change nothing: the episode
/// equals the in-process one.
#[test]
fn garbage_on_the_subscribed_topics_changes_nothing() {
    /// The start of every garbage message: what tells the witnesses' count the vandal's sends
    /// from the real messages on the same topics.
    const MARK: &[u8] = b"\xffvandal\xff";
    #[derive(serde::Serialize, serde::Deserialize, Clone)]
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

    let lease = crate::domain::lease();
    let domain = lease.id();
    let stop = Arc::new(AtomicBool::new(false));
    // The simulator's and the agents' participants, each with a witness: a reader of the raw
    // bytes on the topic it subscribes. Discovery is per participant, so garbage the witness
    // receives was offered to the real reader beside it too.
    let (sim_ctx, agents_ctx) = (context(domain), context(domain));
    let mut host = AgentHost::new(&agents_ctx, &bundle, &[]).unwrap();
    let s1 = stop.clone();
    let agents = std::thread::spawn(move || host.run(&s1, AgentTimeouts::default()));
    let playing = Arc::new(AtomicBool::new(false));
    let witness = |ctx: &ros2_client::Context, topic: String, ty: &'static str| {
        let mut node = topics::new_node(ctx, "/", "witness").unwrap();
        let t = node
            .create_topic(
                &ros2_client::Name::parse(&topic).unwrap(),
                ros2_client::MessageTypeName::new("mcaa_msgs", ty),
                &topics::qos(),
            )
            .unwrap();
        let sub = node.create_subscription::<Garbage>(&t, None).unwrap();
        let (stop, playing) = (stop.clone(), playing.clone());
        let arrived = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let counted = arrived.clone();
        let thread = std::thread::spawn(move || {
            let _node = node;
            let mut seen = 0usize;
            while !stop.load(Ordering::Relaxed) {
                match sub.take() {
                    // Only the vandal's own (real messages decode as Garbage too, often).
                    Ok(Some((g, _))) if g.bytes.starts_with(MARK) => {
                        counted.fetch_add(1, Ordering::Relaxed);
                        if playing.load(Ordering::Relaxed) {
                            seen += 1
                        }
                    }
                    Ok(Some(_)) | Err(_) => {}
                    Ok(None) => std::thread::sleep(Duration::from_micros(500)),
                }
            }
            seen
        });
        (thread, arrived)
    };
    let (on_sim, sim_arrived) = witness(&sim_ctx, topics::action("rover_0"), "AgentAction");
    let (on_agent, agent_arrived) = witness(
        &agents_ctx,
        topics::observation("rover_1"),
        "AgentObservation",
    );
    let mut node = topics::new_node(&context(domain), "/", "vandal").unwrap();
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
            let bytes: Vec<u8> = MARK
                .iter()
                .copied()
                .chain((0..len).map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    x as u8
                }))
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
    let mut sim = SimulatorNode::new(&sim_ctx, &scenario, team, patient()).unwrap();
    // The episode starts once the vandal reaches both participants: a fast episode is
    // otherwise over before discovery lets any garbage through.
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    while (sim_arrived.load(Ordering::Relaxed) == 0 || agent_arrived.load(Ordering::Relaxed) == 0)
        && std::time::Instant::now() < deadline
    {
        std::thread::sleep(Duration::from_millis(10));
    }
    let mut got = Vec::new();
    let mut every = EveryActionArrived::default();
    sim.run_episode(13, &stop, |p| {
        playing.store(true, Ordering::Relaxed);
        every.check(&p);
        got.push(serde_json::to_string(&p.batch.snapshot(0, 0)).unwrap())
    })
    .unwrap();
    playing.store(false, Ordering::Relaxed);
    stop.store(true, Ordering::Relaxed);
    let sent = vandal.join().unwrap();
    agents.join().unwrap().unwrap();
    let (at_sim, at_agent) = (on_sim.join().unwrap(), on_agent.join().unwrap());
    assert!(sent > 20, "only {sent} garbage messages");
    // Delivered while the episode played, not only sent.
    assert!(
        at_sim >= 5,
        "{at_sim} garbage actions reached the simulator's participant"
    );
    assert!(
        at_agent >= 5,
        "{at_agent} garbage observations reached the agents' participant"
    );
    assert_eq!(got, want);
}
