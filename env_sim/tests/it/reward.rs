//! The increment reward (beyond the paper): worked by hand on laid-out worlds, and its defining
//! property over whole episodes: a rover's rewards add up to what its captures add to the team.

use crate::common::*;
use env_sim::scripted::{RandomTeam, TeamPolicy};
use env_sim::{EnvBatch, RewardKind, Scenario, Species, TeamSpec};

const ROVER: Species = Species::Rover;
const DRONE: Species = Species::Drone;
const COMMS: Species = Species::Comms;

/// A rover 4 from a POI of value 10 (radius 5) captures it at 10/4 = 2.5 on state 0; stepping
/// 2 closer (d = 2) raises the best to 5: reward 2.5; standing still: 0; a step back: 0. A
/// second, idle rover out of range earns nothing.
#[test]
fn rover_gains_by_hand() {
    let s = scenario(
        r#"
        name = "gain"
        require_comms = false
        team = { rovers = 2, drones = 0, comms = 0 }
        rover = { initial_radius = 5.0 }
        start = { rovers = [[10.0, 10.0], [40.0, 40.0]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[14.0, 10.0]]
        "#,
    );
    let mut batch = EnvBatch::uniform(&s, s.team, 1).unwrap();
    assert_eq!(
        batch.reward_kind(),
        RewardKind::Dense,
        "the default is eq. 10"
    );
    batch.set_reward(RewardKind::Increment);
    assert_eq!(batch.reward_kind(), RewardKind::Increment);
    let mut out = batch.new_output();
    let mut act = batch.new_actions();
    batch.reset(&[0], &mut out).unwrap();
    assert_close(out.reward[ROVER][0], 2.5, "state 0: captured at d = 4");
    assert_eq!(out.reward[ROVER][1], 0.0);
    let mut step = |dx: f32, want: f32, what: &str| {
        act[ROVER][..3].copy_from_slice(&[dx, 0.0, 5.0]);
        act[ROVER][3..].copy_from_slice(&[0.0, 0.0, 3.0]);
        batch.step(&act, &mut out);
        assert_close(out.reward[ROVER][0], want, what);
        assert_eq!(out.reward[ROVER][1], 0.0, "{what}: the idle rover");
    };
    step(2.0, 2.5, "d = 2: best 5, gain 2.5");
    step(0.0, 0.0, "no gain standing still");
    step(-1.0, 0.0, "no gain stepping back");
    step(2.0, 5.0, "d = 1: best 10, gain 5");
}

/// A drone is paid a low-power POI's value once, when it first detects it; comms without rovers
/// (a comms island) share each visible POI's value among the stations covering it, every state.
#[test]
fn drone_detection_and_comms_coverage_by_hand() {
    let s = scenario(
        r#"
        name = "cover"
        require_comms = false
        team = { rovers = 1, drones = 1, comms = 2 }
        start = { rovers = [[45.0, 45.0]], drones = [[20.0, 20.0]], comms = [[10.0, 10.0], [12.0, 10.0]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[11.0, 13.0]]
        [[pois]]
        count = 1
        value = 30.0
        timed = true
        positions = [[8.0, 10.0]]
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[23.0, 22.0]]
        "#,
    );
    // The scenario's team has a rover (a default team must be able to capture); the batch has
    // none, as an island of drones and comms would.
    let mut batch = EnvBatch::new(&s, vec![TeamSpec::new(0, 1, 2)]).unwrap();
    batch.set_reward(RewardKind::Increment);
    let mut out = batch.new_output();
    let mut act = batch.new_actions();
    batch.reset(&[0], &mut out).unwrap();
    // Drone at height 1: footprint half-width 5 covers (23, 22) (|3|, |2| <= 5): detected on
    // state 0, value 10.
    assert_close(out.reward[DRONE][0], 10.0, "first detection");
    // Comms radius 5 (moving). POI (11, 13): d = 3.16 from station 0, 3.16 from station 1: both
    // cover it, 5 each. Timed POI (8, 10), value 30 on state 0: d = 2 from station 0, 4 from
    // station 1: both, 15 each. Low-power POI: far away. Each station: 20.
    assert_close(out.reward[COMMS][0], 20.0, "station 0");
    assert_close(out.reward[COMMS][1], 20.0, "station 1");
    // Station 1 moves 2 east (d to (11,13) = 4.24, to (8,10) = 6): only the first still covered
    // by it. State 1: the timed POI is worth 29, all station 0's; (11, 13) shared.
    act[COMMS][3..].copy_from_slice(&[2.0, 0.0, 0.0]);
    batch.step(&act, &mut out);
    assert_eq!(
        out.reward[DRONE][0], 0.0,
        "no second payment for the same POI"
    );
    assert_close(out.reward[COMMS][0], 29.0 + 5.0, "station 0 on state 1");
    assert_close(out.reward[COMMS][1], 5.0, "station 1 on state 1");
}

/// Over whole random episodes, the rovers' increment rewards sum to the team fitness times the
/// coupling (each of the c capturers is paid every gain), with or without comms required.
#[test]
fn rover_increments_add_up_to_the_team_fitness() {
    for (preset, c) in [("loose", 1.0), ("tight-3", 3.0)] {
        let s = Scenario::load(preset).unwrap();
        let n = 16;
        let mut batch = EnvBatch::uniform(&s, s.team, n).unwrap();
        batch.set_reward(RewardKind::Increment);
        let mut out = batch.new_output();
        let mut act = batch.new_actions();
        let seeds: Vec<u64> = (0..n as u64).map(|i| 900 + i).collect();
        batch.reset(&seeds, &mut out).unwrap();
        let mut team = RandomTeam::new(4);
        team.reset(&batch);
        let mut paid = vec![0.0f64; n];
        let add = |batch: &EnvBatch, out: &env_sim::StepOutput, paid: &mut Vec<f64>| {
            for (e, p) in paid.iter_mut().enumerate() {
                *p += batch
                    .range(ROVER, e)
                    .map(|i| out.reward[ROVER][i] as f64)
                    .sum::<f64>();
            }
        };
        add(&batch, &out, &mut paid);
        while !batch.is_done() {
            team.act(&batch, &out, &mut act);
            batch.step(&act, &mut out);
            add(&batch, &out, &mut paid);
        }
        let mut scored = 0.0;
        for (e, p) in paid.iter().enumerate() {
            let phi = batch.episode_score(e).team_fitness;
            scored += phi;
            assert!(
                (p - c * phi).abs() < 1e-3 * phi.max(1.0),
                "{preset} episode {e}: rovers paid {p}, team fitness {phi}"
            );
        }
        assert!(scored > 0.0, "{preset}: random teams capture something");
    }
}

/// With rovers present, every gain is paid to each agent eq. 9 credits: the capturing rover, the
/// closest covering station, and for a low-power POI the drone that detected it (besides its
/// detection payment).
#[test]
fn gains_go_to_every_credited_agent() {
    let s = scenario(
        r#"
        name = "credit"
        team = { rovers = 1, drones = 1, comms = 2 }
        rover = { initial_radius = 5.0 }
        start = { rovers = [[20.0, 22.0]], drones = [[20.0, 20.0]], comms = [[10.0, 10.0], [19.0, 19.0]] }
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[22.0, 22.0]]
        "#,
    );
    let mut batch = EnvBatch::uniform(&s, s.team, 1).unwrap();
    batch.set_reward(RewardKind::Increment);
    let mut out = batch.new_output();
    batch.reset(&[0], &mut out).unwrap();
    // The drone (footprint 5) detects (22, 22) on state 0: 10 for the detection. The rover at
    // d = 2 captures it (score 5), station 1 at d = 4.24 covers it (station 0 at 16.97 does
    // not): the gain of 5 goes to the rover, station 1 and the detecting drone.
    assert_close(out.reward[ROVER][0], 5.0, "rover");
    assert_close(out.reward[COMMS][1], 5.0, "covering station");
    assert_eq!(out.reward[COMMS][0], 0.0, "station out of range");
    assert_close(
        out.reward[DRONE][0],
        10.0 + 5.0,
        "drone: detection and credited gain",
    );
}

/// Under `difference` a station is paid a gain only as the one station covering the POI: two
/// stations over a rover's capture earn nothing, and once one of them moves off, the other,
/// alone, is paid the next gain. Rovers and drones are paid as under `increment`. Without
/// rovers, a covered POI's value pays only a sole cover.
#[test]
fn difference_pays_a_station_only_for_cover_no_other_gives() {
    let s = scenario(
        r#"
        name = "difference"
        team = { rovers = 1, drones = 0, comms = 2 }
        rover = { initial_radius = 5.0 }
        start = { rovers = [[20.0, 18.0]], comms = [[19.0, 20.0], [21.0, 20.0]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[20.0, 22.0]]
        "#,
    );
    let mut batch = EnvBatch::uniform(&s, s.team, 1).unwrap();
    batch.set_reward(RewardKind::Difference);
    assert!(RewardKind::Difference.is_increment());
    let mut out = batch.new_output();
    let mut act = batch.new_actions();
    batch.reset(&[0], &mut out).unwrap();
    // Rover at d = 4: score 2.5. Both stations (d = 2.24, radius 5) cover the POI.
    assert_close(out.reward[ROVER][0], 2.5, "the rover, as under increment");
    assert_eq!(out.reward[COMMS][0], 0.0, "station 0 shares the cover");
    assert_eq!(out.reward[COMMS][1], 0.0, "station 1 shares the cover");
    // Station 0 moves 2 west, 2 south to (17, 18): d = sqrt(9 + 16) = 5, still covering; 2 more
    // west to (15, 18): d = 6.4, off. The rover stands at radius 3 (d = 4: out of its range).
    act[COMMS][..3].copy_from_slice(&[-2.0, -2.0, 0.0]);
    batch.step(&act, &mut out);
    act[COMMS][..3].copy_from_slice(&[-2.0, 0.0, 0.0]);
    batch.step(&act, &mut out);
    assert_eq!(out.reward[COMMS][1], 0.0, "no gain, no pay");
    // The rover steps 2 north: d = 2, score 5, gain 2.5, station 1 alone covers it.
    act[COMMS][..3].copy_from_slice(&[0.0, 0.0, 0.0]);
    act[ROVER][..3].copy_from_slice(&[0.0, 2.0, 5.0]);
    batch.step(&act, &mut out);
    assert_close(out.reward[ROVER][0], 2.5, "rover's gain");
    assert_close(out.reward[COMMS][1], 2.5, "the sole cover is paid");
    assert_eq!(out.reward[COMMS][0], 0.0, "the station that left");

    // No rovers: the comms-alone share pays only a sole cover. POI (20, 22): both stations
    // cover it on state 0, neither is paid; under increment each would get 5.
    let mut alone = EnvBatch::new(&s, vec![TeamSpec::new(0, 0, 2)]).unwrap();
    for (kind, each) in [(RewardKind::Increment, 5.0), (RewardKind::Difference, 0.0)] {
        alone.set_reward(kind);
        let mut out = alone.new_output();
        alone.reset(&[0], &mut out).unwrap();
        assert_close(out.reward[COMMS][0], each, "station 0 alone");
        assert_close(out.reward[COMMS][1], each, "station 1 alone");
    }
}
