//! Agent memory (`ppo.memory`): each feature against a hand-computed history, a memory-reading
//! team's actions the same in a batch, through `act_all` and one agent at a time (a robot's agent
//! node) over whole episodes, and bundles that record what their policies remember.

use env_sim::{EnvBatch, PerSpecies, Scenario, Species, TeamSpec};
use policies::{
    AgentMemory, DEFAULT_HIDDEN, Memory, MemoryFeature, Noise, Policy, PolicySpec, Scratch,
    SlotIndex, TeamBundle, TeamController,
};

fn rover_spec(scenario: &Scenario, features: &[MemoryFeature]) -> PolicySpec {
    PolicySpec::for_scenario(scenario, Species::Rover, &DEFAULT_HIDDEN)
        .with_features(policies::Features::Log1pSensors)
        .with_memory(Memory::new(features, scenario))
}

/// A rover observation of `loose`: quadrant densities (24), energy, then x / W, y / H.
fn obs(density0: f32, x: f32, y: f32) -> Vec<f32> {
    let mut o = vec![0.0f32; 27];
    o[0] = density0;
    o[24] = 0.5;
    o[25] = x / 50.0;
    o[26] = y / 50.0;
    o
}

/// A rover observation at (x, y) that senses one vanilla POI (worth 10) at `poi`, in the
/// north-east quadrant.
fn vanilla_reading(x: f32, y: f32, poi: [f32; 2]) -> Vec<f32> {
    let (vanilla, ne) = (3, 0);
    let mut o = obs(0.0, x, y);
    let d = ((poi[0] - x).powi(2) + (poi[1] - y).powi(2)).sqrt();
    o[ne * 6 + vanilla] = 10.0 / d;
    o
}

#[test]
fn each_memory_feature_is_what_the_agent_saw_and_did() {
    let scenario = Scenario::load("loose").unwrap();
    let spec = rover_spec(&scenario, &MemoryFeature::ALL[..4]);
    // 27 observed, clock 1, last action 3, previous sensors 24, trail 5 (`locate` has a test
    // of its own).
    assert_eq!(spec.memory_dim(), 1 + 3 + 24 + 5);
    assert_eq!(spec.input_dim(), 27 + 33);
    let mut m = AgentMemory::default();
    let inputs = |m: &mut AgentMemory, step: u32, o: &[f32]| {
        let mut v = Vec::new();
        m.push_inputs(&spec, step, o, &mut v);
        v
    };

    // State 0: clock 0, nothing remembered: no last action (0, the low end), no densities
    // sensed (0.5, the stored form of a zero density: the network reads log(1 + 0)), no trail.
    let nothing: Vec<f32> = [vec![0.0; 4], vec![0.5; 24], vec![0.0; 5]].concat();
    let o0 = obs(2.0, 20.0, 20.0);
    let v = inputs(&mut m, 0, &o0);
    assert_eq!(v, nothing);
    // Rover actions: dx, dy in [-2, 2], radius in [3, 10].
    m.record(&spec, &o0, &mut [1.0, -2.0, 6.5]);

    // State 1, one step east (21, 20): its last action scaled onto [0, 1], the density it read
    // on state 0 (stored so that the input map gives log(1 + 2)), and state 0's position
    // 1 away: "here".
    let o1 = obs(0.0, 21.0, 20.0);
    let v = inputs(&mut m, 1, &o1);
    assert_eq!(v[0], 1.0 / 60.0);
    assert_eq!(&v[1..4], &[0.75, 0.0, 0.5]);
    assert!((v[4] - 0.5 * (3f32.ln() + 1.0)).abs() < 1e-6, "{}", v[4]);
    assert!(v[5..28].iter().all(|&x| x == 0.5));
    // One visit reads 1 - 0.8.
    assert_eq!(&v[28..], &[1.0 - 0.8f32, 0.0, 0.0, 0.0, 0.0]);
    let input_map = spec.input_map();
    // Through the input map (2x - 1 past the observation): the network reads log(1 + 2).
    assert!((input_map.apply(27 + 4, v[4]) - 3f32.ln()).abs() < 1e-6);
    m.record(&spec, &o1, &mut [0.0, 0.0, 3.0]);

    // State 2 at (26, 24): state 0's (20, 20) and state 1's (21, 20) are 7.2 and 6.4 away to the
    // south-west (quadrant 2), so two there, none here; the radius action 3 is the low end.
    let o2 = obs(0.0, 26.0, 24.0);
    let v = inputs(&mut m, 2, &o2);
    assert_eq!(v[0], 2.0 / 60.0);
    assert_eq!(&v[1..4], &[0.5, 0.5, 0.0]);
    // State 1's sensors were all zero.
    assert!(v[4..28].iter().all(|&x| x == 0.5 * (0.0 + 1.0)));
    let two = 1.0 - 0.8f32 * 0.8;
    assert_eq!(&v[28..], &[0.0, 0.0, 0.0, two, 0.0]);
    m.record(&spec, &o2, &mut [0.0, 0.0, 3.0]);

    // A far-away state counts nothing; a step-0 observation forgets the episode.
    let v = inputs(&mut m, 3, &obs(0.0, 45.0, 45.0));
    assert_eq!(&v[28..], &[0.0; 5]);
    let v = inputs(&mut m, 0, &o2);
    assert_eq!(v, nothing);
}

/// `locate` on hand-computed readings. `loose`'s vanilla POIs are worth 10 and its timed ones 30
/// less one a state; a rover's sensors are 4 quadrants of 6 channels (rovers, drones, comms,
/// then vanilla, timed and low-power POIs).
#[test]
fn locate_finds_a_poi_from_two_readings_as_the_greedy_script_does() {
    let scenario = Scenario::load("loose").unwrap();
    let spec = rover_spec(&scenario, &[MemoryFeature::Locate]);
    assert_eq!(spec.memory_dim(), 9);
    let (vanilla, timed) = (3, 4);
    let ne = 0;
    // One vanilla POI at (13, 14) and one timed POI at (24, 26), read from (10, 10) on state 4
    // and from (12, 10) on state 5: both in the north-east quadrant each time.
    let reading = |x: f32, y: f32, t: u32| {
        let mut o = obs(0.0, x, y);
        let d = ((13.0 - x).powi(2) + (14.0 - y).powi(2)).sqrt();
        o[ne * 6 + vanilla] = 10.0 / d;
        let d = ((24.0 - x).powi(2) + (26.0 - y).powi(2)).sqrt();
        o[ne * 6 + timed] = (30.0 - t as f32) / d;
        o
    };
    // A memory that read `first` on state 0 and then moved by `moved`; and what it reads next.
    let after = |first: &[f32], moved: [f32; 3]| {
        let mut m = AgentMemory::default();
        let mut v = Vec::new();
        m.push_inputs(&spec, 0, first, &mut v);
        // Nothing found on an episode's first reading (state 0 starts the memory afresh).
        assert_eq!(v, [0.0, 0.5, 0.5].repeat(3));
        m.record(&spec, first, &mut moved.clone());
        m
    };
    let next = |m: &mut AgentMemory, step: u32, o: &[f32]| {
        let mut v = Vec::new();
        m.push_inputs(&spec, step, o, &mut v);
        v
    };
    let close = |a: f32, b: f32| (a - b).abs() < 1e-4;
    let east = [2.0, 0.0, 10.0];

    let mut m = after(&reading(10.0, 10.0, 4), east);
    let v = next(&mut m, 1, &reading(12.0, 10.0, 5));
    // Vanilla: found at (13, 14), offset (1, 4) from (12, 10): 0.5 (1 + 1 / 10), 0.5 (1 + 4 / 10).
    // (The timed densities were built with states 4 and 5's values and are read as states 0
    // and 1's, so whatever they give is not checked.)
    assert_eq!(v[0], 1.0);
    assert!(close(v[1], 0.55) && close(v[2], 0.7), "{v:?}");
    // Low-power: none sensed.
    assert_eq!(&v[6..9], &[0.0, 0.5, 0.5]);

    // With densities as the rules give them on states 0 and 1 (values 30 and 29), the timed POI
    // is found too: (24, 26) is offset (12, 16) from (12, 10), beyond 10 on both axes, so both
    // read the edge.
    let as_state = |o: &mut Vec<f32>, then: f32, now: f32| o[ne * 6 + timed] *= now / then;
    let mut o0 = reading(10.0, 10.0, 4);
    as_state(&mut o0, 26.0, 30.0);
    let mut o1 = reading(12.0, 10.0, 5);
    as_state(&mut o1, 25.0, 29.0);
    let v = next(&mut after(&o0, east), 1, &o1);
    assert_eq!(v[3], 1.0, "{v:?}");
    assert!(close(v[4], 1.0) && close(v[5], 1.0), "{v:?}");

    // Standing still finds nothing (one circle twice).
    let v = next(&mut after(&o0, [0.0, 0.0, 10.0]), 1, &o0);
    assert_eq!(v[0], 0.0);
    // Nor do two POIs in one quadrant here: their summed density reads as one nearer POI, and
    // these two readings' circles (1.43 from (10, 10), 3.62 from (12, 10)) do not meet.
    let mut two0 = reading(10.0, 10.0, 4);
    two0[ne * 6 + vanilla] += 10.0 / 2.0;
    let mut two1 = reading(12.0, 10.0, 5);
    two1[ne * 6 + vanilla] += 10.0 / 30.0;
    let mut m = after(&two0, east);
    let v = next(&mut m, 1, &two1);
    assert_eq!(v[0], 0.0, "{v:?}");
    // On the POI (density at least its value), it is where the rover stands.
    let mut on = reading(12.0, 10.0, 5);
    on[ne * 6 + vanilla] = 10.0;
    m.record(&spec, &two1, &mut east.clone());
    let v = next(&mut m, 2, &on);
    assert_eq!(&v[..3], &[1.0, 0.5, 0.5]);
}

#[test]
fn drones_remember_no_camera_and_features_come_in_one_order() {
    let scenario = Scenario::load("loose").unwrap();
    let drone = PolicySpec::for_scenario(&scenario, Species::Drone, &DEFAULT_HIDDEN)
        .with_memory(Memory::new(&MemoryFeature::ALL, &scenario));
    assert_eq!(drone.memory_dim(), 1 + 3 + 5);
    let a = Memory::new(
        &[
            MemoryFeature::Trail,
            MemoryFeature::Clock,
            MemoryFeature::Trail,
        ],
        &scenario,
    );
    assert_eq!(a.features, [MemoryFeature::Clock, MemoryFeature::Trail]);
    assert_eq!((a.steps, a.world), (60, [50.0, 50.0]));
    // No memory is the default whatever the scenario, so memoryless specs compare equal.
    assert_eq!(Memory::new(&[], &scenario), Memory::default());
}

/// Without the own position (`observe_position = false`) an agent dead-reckons it from its own
/// moves, from the world's centre: a rover's trail by hand, a wall that stops the estimate, and
/// a station whose reckoning stops when it settles.
#[test]
fn without_the_position_the_agent_reckons_it_from_its_moves() {
    let mut blind = Scenario::load("loose").unwrap();
    blind.observe_position = false;
    let rover = rover_spec(&blind, &[MemoryFeature::Trail]);
    assert_eq!(rover.obs_dim, 25);
    let mut o = vec![0.0f32; 25];
    o[24] = 1.0;
    let mut m = AgentMemory::default();
    let trail = |m: &mut AgentMemory, step: u32| {
        let mut v = Vec::new();
        m.push_inputs(&rover, step, &o, &mut v);
        v
    };
    let close = |v: &[f32], want: [f32; 5]| {
        assert!(
            v.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-6),
            "{v:?}, {want:?}"
        );
    };
    // Trail inputs: here (within 2), then NE, NW, SW, SE out to 10; a count n reads 1 - 0.8^n.
    close(&trail(&mut m, 0), [0.0; 5]);
    // East at full speed (beyond the bound, clamped to 2): (25, 25) -> (27, 25) -> (29, 25).
    m.record(&rover, &o, &mut [3.0, 0.0, 3.0]);
    close(&trail(&mut m, 1), [0.2, 0.0, 0.0, 0.0, 0.0]);
    m.record(&rover, &o, &mut [2.0, 0.0, 3.0]);
    // (27, 25) is 2 west: here; (25, 25), 4 west on the axis, lies in SW.
    close(&trail(&mut m, 2), [0.2, 0.0, 0.0, 0.2, 0.0]);
    // Twelve more steps east from (29, 25): the estimate stops at the wall, x = 50, so the
    // earlier 49 and 50 lie within 2 of it (unclamped it would stand at 53, by 51 alone), and
    // 41 to 47 in SW.
    for _ in 0..12 {
        m.record(&rover, &o, &mut [2.0, 0.0, 3.0]);
    }
    close(
        &trail(&mut m, 14),
        [0.36, 0.0, 0.0, 1.0 - 0.8f32.powi(4), 0.0],
    );
    // A new episode starts again from the centre.
    close(&trail(&mut m, 0), [0.0; 5]);

    // A station that settles on its first step stays where it was: both earlier positions lie
    // here, whatever it asks to move after.
    let comms = PolicySpec::for_scenario(&blind, Species::Comms, &DEFAULT_HIDDEN)
        .with_memory(Memory::new(&[MemoryFeature::Trail], &blind));
    let mut m = AgentMemory::default();
    let mut v = Vec::new();
    m.push_inputs(&comms, 0, &o, &mut v);
    m.record(&comms, &o, &mut [2.0, 0.0, 0.7]);
    m.push_inputs(&comms, 1, &o, &mut v);
    m.record(&comms, &o, &mut [2.0, 2.0, 0.0]);
    v.clear();
    m.push_inputs(&comms, 2, &o, &mut v);
    assert!(
        (v[0] - 0.36).abs() < 1e-6 && v[1..].iter().all(|&x| x == 0.0),
        "{v:?}"
    );
}

/// Random policies of every species reading every memory feature (stations their slot too),
/// their heads scaled up so that what they remember moves what they do.
pub fn remembering_policies(scenario: &Scenario, seed: u64) -> Vec<Policy> {
    scaled_remembering_policies(scenario, seed, 30.0)
}

/// [`remembering_policies`] with the action head's weights times `head`.
fn scaled_remembering_policies(scenario: &Scenario, seed: u64, head: f32) -> Vec<Policy> {
    let mut noise = Noise::new(seed);
    Species::ALL
        .iter()
        .map(|&s| {
            let spec = PolicySpec::for_scenario(scenario, s, &DEFAULT_HIDDEN)
                .with_features(policies::Features::Log1pSensors)
                .with_slot_input(s == Species::Comms)
                .with_memory(Memory::new(&MemoryFeature::ALL, scenario));
            let mut p = Policy::new(spec, &mut noise);
            for w in p.actor.layers.last_mut().unwrap().w.iter_mut() {
                *w *= head;
            }
            p
        })
        .collect()
}

/// A batch of `teams`, each species played by its policy of `policies` (by species index)
/// through a team controller, with its output and action buffers.
fn controlled(
    scenario: &Scenario,
    policies: &[Policy],
    teams: Vec<TeamSpec>,
) -> (
    EnvBatch,
    TeamController,
    env_sim::StepOutput,
    PerSpecies<Vec<f32>>,
) {
    let batch = EnvBatch::new(scenario, teams).unwrap();
    let assignment = PerSpecies::from_fn(|s| vec![s.index(); batch.agent_count(s)]);
    let controller = TeamController::new(policies.to_vec(), assignment);
    let (out, actions) = (batch.new_output(), batch.new_actions());
    (batch, controller, out, actions)
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Two episodes of different teams in one batch, played by the team controller: every agent's
/// action on every state equals what its policy gives it alone with its own memory (the agent
/// node's call), and what `act_all` gives its species' rows; the memory changes the actions.
#[test]
fn a_remembering_agent_acts_alone_as_in_a_batch_over_whole_episodes() {
    let scenario = Scenario::load("loose").unwrap();
    let policies = remembering_policies(&scenario, 5);
    let teams = vec![TeamSpec::new(3, 1, 2), TeamSpec::new(2, 2, 3)];
    let (mut batch, mut controller, mut out, mut actions) = controlled(&scenario, &policies, teams);
    let mut alone: PerSpecies<Vec<AgentMemory>> =
        PerSpecies::from_fn(|s| vec![AgentMemory::default(); batch.agent_count(s)]);
    let mut all: PerSpecies<Vec<AgentMemory>> = PerSpecies::from_fn(|_| Vec::new());
    let mut forgetful: PerSpecies<Vec<AgentMemory>> =
        PerSpecies::from_fn(|s| vec![AgentMemory::default(); batch.agent_count(s)]);
    let mut scratch = Scratch::default();
    let mut differs = 0;
    // Two rounds of the same seeds: every memory must start again at state 0, so the second
    // round's actions are the first's.
    let mut rounds: Vec<Vec<u32>> = vec![Vec::new(), Vec::new()];
    for round in 0..2 {
        batch.reset(&[31, 32], &mut out).unwrap();
        while !batch.is_done() {
            let t = batch.t();
            controller.act(&batch, &out, &mut actions);
            for s in Species::ALL {
                let p = &policies[s.index()];
                let dim = batch.obs_dim(s);
                let mut by_all = vec![0.0; batch.agent_count(s) * 3];
                p.act_all(&batch, &out, &mut all[s], &mut by_all, &mut scratch);
                for r in 0..batch.agent_count(s) {
                    if !batch.agents(s).active[r] {
                        continue;
                    }
                    let o = &out.obs[s][r * dim..(r + 1) * dim];
                    let slot = SlotIndex::of_row(&batch, s, r);
                    let a = p.act(o, slot, t, &mut alone[s][r], &mut scratch).unwrap();
                    let got = &actions[s][r * 3..(r + 1) * 3];
                    assert_eq!(bits(&a), bits(got), "round {round} state {t} {s} row {r}");
                    assert_eq!(bits(&by_all[r * 3..(r + 1) * 3]), bits(got), "act_all");
                    // The same agent with its memory wiped each step acts otherwise.
                    forgetful[s][r].reset();
                    let f = p
                        .act(o, slot, t, &mut forgetful[s][r], &mut scratch)
                        .unwrap();
                    differs += usize::from(t > 0 && bits(&f) != bits(got));
                }
            }
            rounds[round].extend(Species::ALL.iter().flat_map(|&s| bits(&actions[s])));
            batch.step(&actions, &mut out);
        }
    }
    assert!(
        rounds[0] == rounds[1],
        "the second episode remembered the first"
    );
    assert!(differs > 100, "memory moved only {differs} actions");
}

/// `land` over whole episodes: rovers whose moves follow what they sense land on located POIs
/// on many states, and each landed move is what the team controller sends for that agent, as
/// `act` gives it alone (the robot's agent node). The same agent with a copy of its memory and
/// a policy without `land` sends another move exactly where its move was landed.
#[test]
fn landed_moves_are_the_same_alone_as_in_a_batch() {
    let scenario = Scenario::load("loose").unwrap();
    // Rovers that head east at 1.8 a step, a little aside as their inputs vary, so that their
    // paths pass POIs.
    let mut policies = scaled_remembering_policies(&scenario, 7, 0.5);
    let head = policies[Species::Rover.index()]
        .actor
        .layers
        .last_mut()
        .unwrap();
    head.b[0] = 0.9f32.atanh();
    let rover = &policies[Species::Rover.index()];
    let mut unlanded = rover.clone();
    unlanded
        .spec
        .memory
        .features
        .retain(|&f| f != MemoryFeature::Land);
    let teams = vec![TeamSpec::new(8, 1, 2), TeamSpec::new(6, 2, 3)];
    let (mut batch, mut controller, mut out, mut actions) = controlled(&scenario, &policies, teams);
    let rows = batch.agent_count(Species::Rover);
    let mut alone = vec![AgentMemory::default(); rows];
    let mut scratch = Scratch::default();
    let (mut landed, mut moves) = (0, 0);
    for seeds in [[41, 42], [43, 44]] {
        batch.reset(&seeds, &mut out).unwrap();
        while !batch.is_done() {
            let t = batch.t();
            controller.act(&batch, &out, &mut actions);
            let dim = batch.obs_dim(Species::Rover);
            for r in (0..rows).filter(|&r| batch.agents(Species::Rover).active[r]) {
                let o = &out.obs[Species::Rover][r * dim..(r + 1) * dim];
                let slot = SlotIndex::of_row(&batch, Species::Rover, r);
                let mut copy = alone[r].clone();
                let a = rover.act(o, slot, t, &mut alone[r], &mut scratch).unwrap();
                let got = &actions[Species::Rover][r * 3..(r + 1) * 3];
                assert_eq!(bits(&a), bits(got), "state {t} row {r}");
                let free = unlanded.act(o, slot, t, &mut copy, &mut scratch).unwrap();
                // The radius is the network's either way.
                assert_eq!(free[2].to_bits(), a[2].to_bits());
                landed += usize::from(bits(&free) != bits(&a));
                moves += 1;
            }
            batch.step(&actions, &mut out);
        }
    }
    assert!(landed >= 10, "{landed} of {moves} moves landed");
}

#[test]
fn a_bundle_records_what_its_policies_remember_and_old_bundles_read_none() {
    let scenario = Scenario::load("loose").unwrap();
    let policies = remembering_policies(&scenario, 9);
    let team = TeamSpec::new(2, 1, 2);
    let slots = PerSpecies::from_fn(|s| vec![s.index(); team.count(s)]);
    let b = TeamBundle::new("loose", "memory", policies, slots).unwrap();
    let again = TeamBundle::from_bytes(&b.to_bytes()).unwrap();
    assert_eq!(again.policies, b.policies);
    for p in &again.policies {
        assert_eq!(p.spec.memory.features, MemoryFeature::ALL);
        assert_eq!(p.spec.memory.steps, 60);
    }
    let json = serde_json::to_string(&again.meta).unwrap();
    assert!(
        json.contains(
            r#""features":["clock","last-action","previous-sensors","trail","locate","reach","served","land"]"#
        ),
        "{json}"
    );
    // A memoryless bundle writes no memory field, so its bytes are those of the bundles before
    // it, which load as reading none.
    let plain = TeamBundle::untrained(&scenario, team, 9);
    let json = serde_json::to_string(&plain.meta).unwrap();
    assert!(!json.contains("memory"), "{json}");
    let old = TeamBundle::from_bytes(&plain.to_bytes()).unwrap();
    assert!(old.policies.iter().all(|p| p.spec.memory.is_empty()));
    assert!(!old.policies[0].spec.reads_beyond_observation());
}

/// `reach` reads what `locate` finds as the move onto it: the offset over the move's bound (2)
/// on each axis, clamped. The readings are `locate`'s test's first: a vanilla POI at (13, 14),
/// read from (10, 10) and then from (12, 10).
#[test]
fn reach_reads_the_located_poi_as_the_move_onto_it() {
    let scenario = Scenario::load("loose").unwrap();
    let spec = rover_spec(&scenario, &[MemoryFeature::Locate, MemoryFeature::Reach]);
    assert_eq!(spec.memory_dim(), 18);
    let reading = vanilla_reading;
    let inputs = |poi: [f32; 2]| {
        let mut m = AgentMemory::default();
        let mut v = Vec::new();
        let first = reading(10.0, 10.0, poi);
        m.push_inputs(&spec, 0, &first, &mut v);
        m.record(&spec, &first, &mut [2.0, 0.0, 10.0]);
        v.clear();
        m.push_inputs(&spec, 1, &reading(12.0, 10.0, poi), &mut v);
        v
    };
    let close = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-4);
    // Offset (1, 4) from (12, 10): locate 0.5 (1 + 1/10), 0.5 (1 + 4/10); reach 0.5 (1 + 1/2),
    // and 4/2 clamped to 1.
    let v = inputs([13.0, 14.0]);
    assert!(close(&v[..3], &[1.0, 0.55, 0.7]), "{v:?}");
    assert!(close(&v[9..12], &[1.0, 0.75, 1.0]), "{v:?}");
    // A POI within one move, offset (0.5, 1.5): the move that lands on it is (0.5, 1.5), read
    // 0.5 (1 + 0.25), 0.5 (1 + 0.75).
    let v = inputs([12.5, 11.5]);
    assert!(close(&v[9..12], &[1.0, 0.625, 0.875]), "{v:?}");
    // The other kinds: none sensed, as in locate.
    assert_eq!(&v[12..18], &[0.0, 0.5, 0.5, 0.0, 0.5, 0.5]);
}

/// `land` on hand-computed readings: a vanilla POI (worth 10) at (13, 11.5), read from (10, 10)
/// on state 0 and from (12, 10) on state 1, is located at the offset (1, 1.5). The move the
/// rover then sends lands on it when the POI lies ahead of the move, within 2 of its path and
/// within one move; otherwise it is sent as it is. No inputs are added.
#[test]
fn land_turns_a_move_that_would_pass_a_located_poi_into_the_move_onto_it() {
    let scenario = Scenario::load("loose").unwrap();
    let spec = rover_spec(&scenario, &[MemoryFeature::Land]);
    assert_eq!(spec.memory_dim(), 0);
    let reading = vanilla_reading;
    // What the rover sends on state 1 when its network asks for `asked`.
    let sent = |poi: [f32; 2], asked: [f32; 3]| {
        let mut m = AgentMemory::default();
        let mut v = Vec::new();
        let first = reading(10.0, 10.0, poi);
        m.push_inputs(&spec, 0, &first, &mut v);
        let mut east = [2.0, 0.0, 10.0];
        m.record(&spec, &first, &mut east);
        // Nothing is located on an episode's first reading: the move east is sent unchanged.
        assert_eq!(east, [2.0, 0.0, 10.0]);
        let here = reading(12.0, 10.0, poi);
        m.push_inputs(&spec, 1, &here, &mut v);
        assert!(v.is_empty(), "{v:?}");
        let mut action = asked;
        m.record(&spec, &here, &mut action);
        action
    };
    let close = |a: [f32; 3], b: [f32; 3]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-4);
    let poi = [13.0, 11.5];
    // East at full speed: the POI projects onto the path at 1 (half way) and lies 1.5 off it.
    // The move lands: (1, 1.5), the radius the network's.
    let a = sent(poi, [2.0, 0.0, 6.0]);
    assert!(close(a, [1.0, 1.5, 6.0]), "{a:?}");
    // A short move north-east: the path ends at (0.3, 0.3), 1.39 from the POI.
    assert!(close(sent(poi, [0.3, 0.3, 4.0]), [1.0, 1.5, 4.0]));
    // Sent as asked: away from the POI (west, south) and standing still.
    for asked in [[-2.0, 0.0, 6.0], [0.0, -2.0, 6.0], [0.0, 0.0, 6.0]] {
        assert_eq!(sent(poi, asked), asked);
    }
    // A POI at the offset (1.8, 1.6): the short move (0.2, -0.1) heads a little toward it, but
    // its path ends 2.33 from it, beyond the corridor; east at full speed passes within 1.6.
    let aside = [13.8, 11.6];
    assert_eq!(sent(aside, [0.2, -0.1, 6.0]), [0.2, -0.1, 6.0]);
    assert!(close(sent(aside, [2.0, 0.0, 6.0]), [1.8, 1.6, 6.0]));
    // A POI beyond one move, offset (1, 4): located, but one move cannot land on it.
    assert_eq!(sent([13.0, 14.0], [2.0, 2.0, 6.0]), [2.0, 2.0, 6.0]);
    // Within 1 of the rover (offset (0.6, 0.6)): already scored whole, nothing to land on.
    assert_eq!(sent([12.6, 10.6], [2.0, 0.0, 6.0]), [2.0, 0.0, 6.0]);
    // Only rovers land: a station reading `land` sends what it asked.
    let comms = PolicySpec::for_scenario(&scenario, Species::Comms, &DEFAULT_HIDDEN)
        .with_memory(Memory::new(&[MemoryFeature::Land], &scenario));
    let mut m = AgentMemory::default();
    let mut v = Vec::new();
    let first = reading(10.0, 10.0, poi);
    m.push_inputs(&comms, 0, &first, &mut v);
    m.record(&comms, &first, &mut [2.0, 0.0, 0.0]);
    let here = reading(12.0, 10.0, poi);
    m.push_inputs(&comms, 1, &here, &mut v);
    let mut action = [2.0, 0.0, 0.0];
    m.record(&comms, &here, &mut action);
    assert_eq!(action, [2.0, 0.0, 0.0]);
}

/// `served` on hand-computed readings: a rover that stood within 1 of a POI (a kind's density at
/// least its value on the state) reads that kind as 0 in the quadrants the spot may lie in while
/// the spot is within its radius and 1.5, and nothing else changes. `loose`: vanilla POIs worth
/// 10, timed ones 30 less one a state; channels rovers, drones, comms, vanilla, timed, low-power.
#[test]
fn served_hides_what_the_rover_stood_on_and_nothing_else() {
    let scenario = Scenario::load("loose").unwrap();
    let spec = rover_spec(&scenario, &[MemoryFeature::Served]);
    // No inputs added; the rows are built, not read in place.
    assert_eq!(spec.input_dim(), 27);
    assert!(spec.reads_beyond_observation());
    let (rovers, vanilla, timed, low) = (0, 3, 4, 5);
    let (ne, nw, sw, se) = (0, 1, 2, 3);
    let cell = |q: usize, ch: usize| q * 6 + ch;
    let slot = SlotIndex {
        index: 0,
        count: 10,
    };
    let row = |m: &mut AgentMemory, step: u32, o: &[f32]| {
        let mut v = Vec::new();
        spec.push_input(o, slot, step, m, &mut v);
        v
    };
    // Every POI cell sensed, and a rover in every quadrant.
    let reading = |x: f32, y: f32| {
        let mut o = obs(0.0, x, y);
        for q in 0..4 {
            o[cell(q, rovers)] = 0.25;
            o[cell(q, vanilla)] = 1.0 + q as f32;
            o[cell(q, timed)] = 2.0;
            o[cell(q, low)] = 0.5;
        }
        o
    };
    let mut m = AgentMemory::default();
    // State 3 at (20, 20): a vanilla POI within 1 to the north-east (density 10, its value) and
    // the timed one within 1 to the south-east (27, its value on state 3); nothing is hidden on
    // the state that finds them.
    let mut on = reading(20.0, 20.0);
    on[cell(ne, vanilla)] = 10.0;
    on[cell(se, timed)] = 27.0;
    let o = reading(20.0, 20.0);
    assert_eq!(row(&mut m, 0, &o), o);
    m.record(&spec, &o, &mut [1.0, 1.0, 5.0]);
    assert_eq!(row(&mut m, 3, &on), on);
    // Radius 5 chosen: the next readings are taken at 5.
    m.record(&spec, &on, &mut [2.0, -0.5, 5.0]);

    // State 4 at (22, 19.5): the spot (20, 20) is offset (-2, 0.5), north-west and within 1 of
    // the x axis, so the south-west too; vanilla and timed are hidden there, nothing else.
    let o = reading(22.0, 19.5);
    let v = row(&mut m, 4, &o);
    let mut want = o.clone();
    for q in [nw, sw] {
        want[cell(q, vanilla)] = 0.0;
        want[cell(q, timed)] = 0.0;
    }
    assert_eq!(v, want);
    m.record(&spec, &o, &mut [2.0, 2.0, 5.0]);
    // Offset (-3.84, -5.12), 6.4 away (within 5 + 1.5): the south-west alone.
    let o = reading(23.84, 25.12);
    let mut want = o.clone();
    want[cell(sw, vanilla)] = 0.0;
    want[cell(sw, timed)] = 0.0;
    assert_eq!(row(&mut m, 5, &o), want);
    // 6.6 away: nothing hidden.
    m.record(&spec, &o, &mut [0.0, 0.0, 5.0]);
    assert_eq!(row(&mut m, 6, &reading(26.6, 20.0)), reading(26.6, 20.0));
    // A radius of 10 chosen: hidden again from (26.6, 20), now within 10 + 1.5. The spot is on
    // the -x axis, offset (-6.6, 0): quadrant SW (an axis point belongs to the quadrant
    // counter-clockwise of it), and across the axis the same.
    m.record(&spec, &reading(26.6, 20.0), &mut [0.0, 0.0, 10.0]);
    let o = reading(26.6, 20.0);
    let mut want = o.clone();
    want[cell(sw, vanilla)] = 0.0;
    want[cell(sw, timed)] = 0.0;
    assert_eq!(row(&mut m, 7, &o), want);

    // A density below the value (two vanilla POIs 2.5 away read 8) serves nothing; a step-0
    // observation forgets what was served.
    let mut m2 = AgentMemory::default();
    let mut near = reading(20.0, 20.0);
    near[cell(ne, vanilla)] = 8.0;
    row(&mut m2, 0, &near);
    m2.record(&spec, &near, &mut [0.0, 0.0, 5.0]);
    assert_eq!(row(&mut m2, 1, &reading(21.0, 21.0)), reading(21.0, 21.0));
    assert_eq!(row(&mut m, 0, &o), o);

    // Stations read their observation unchanged.
    let comms = PolicySpec::for_scenario(&scenario, Species::Comms, &DEFAULT_HIDDEN)
        .with_memory(Memory::new(&[MemoryFeature::Served], &scenario));
    let mut m3 = AgentMemory::default();
    let mut v = Vec::new();
    comms.push_input(&on, slot, 3, &mut m3, &mut v);
    m3.record(&comms, &on, &mut [0.0, 0.0, 0.0]);
    v.clear();
    comms.push_input(&reading(22.0, 19.5), slot, 4, &mut m3, &mut v);
    assert_eq!(v, reading(22.0, 19.5));
}
