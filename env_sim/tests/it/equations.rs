//! Every equation of docs/RULES.md on a world laid out by hand, with the arithmetic in comments.

use crate::common::*;
use env_sim::{Species, quadrant};

const ROVER: Species = Species::Rover;
const DRONE: Species = Species::Drone;
const COMMS: Species = Species::Comms;

#[test]
fn quadrants_follow_the_counter_clockwise_rule() {
    assert_eq!(quadrant(0.0, 0.0), 0, "own position belongs to NE");
    assert_eq!(quadrant(1.0, 0.0), 0, "+x axis: NE");
    assert_eq!(quadrant(0.0, 1.0), 1, "+y axis: NW");
    assert_eq!(quadrant(-1.0, 0.0), 2, "-x axis: SW");
    assert_eq!(quadrant(0.0, -1.0), 3, "-y axis: SE");
    assert_eq!(quadrant(1.0, 1.0), 0);
    assert_eq!(quadrant(-1.0, 1.0), 1);
    assert_eq!(quadrant(-1.0, -1.0), 2);
    assert_eq!(quadrant(1.0, -1.0), 3);
}

/// Eq. 4 and 5: the rover's quadrant densities.
#[test]
fn rover_observation_densities() {
    let s = scenario(
        r#"
        name = "obs"
        require_comms = false
        team = { rovers = 2, drones = 1, comms = 1 }
        rover = { initial_radius = 10.0 }
        start = { rovers = [[10.0, 10.0], [13.0, 14.0]], drones = [[10.0, 12.0]], comms = [[9.0, 10.0]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[10.0, 5.0]]
        [[pois]]
        count = 1
        value = 30.0
        timed = true
        positions = [[16.0, 10.0]]
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[7.0, 7.0]]
        [[pois]]
        count = 1
        value = 10.0
        positions = [[30.0, 30.0]]
        "#,
    );
    let (_, out, _) = one_episode(&s);
    let o = &out.obs[ROVER][..27];
    let mut want = [0.0f32; 27];
    // rover_1 at (+3, +4): NE, d = 5, channel rovers: 1/5.
    want[0] = 0.2;
    // drone at (0, +2): on the +y axis, so NW; channel drones: 1/2.
    want[6 + 1] = 0.5;
    // comms at (-1, 0): on the -x axis, so SW; d = 1: 1/1.
    want[2 * 6 + 2] = 1.0;
    // vanilla V=10 at (0, -5): -y axis, SE; 10/5.
    want[3 * 6 + 3] = 2.0;
    // timed V=30 at (+6, 0): +x axis, NE; value 30 - 0 on state 0: 30/6.
    want[4] = 5.0;
    // low-power at (-3, -3): the drone's footprint (h = 5 at dz 1) covers it from (10, 12):
    // |7-10| = 3 <= 5, |7-12| = 5 <= 5, so it is detected on state 0; SW, 10 / sqrt(18).
    want[2 * 6 + 5] = 10.0 / 18f32.sqrt();
    // The vanilla POI at (30, 30) is 28.3 away, outside the radius 10: nothing.
    want[24] = 1.0; // full energy
    want[25] = 10.0 / 50.0;
    want[26] = 10.0 / 50.0;
    for i in 0..27 {
        assert_close(o[i], want[i], &format!("rover_0 obs[{i}]"));
    }
    // Comms at (9, 10), radius 5 while moving: rover_0 at (+1, 0), NE, 1/1; the drone at
    // (+1, +2), NE, 1/sqrt(5); vanilla at (+1, -5): d = 5.099 > 5, unseen; low-power (detected)
    // at (-2, -3): SW, 10/sqrt(13). rover_1 at (+4, +4): d = 5.66 > 5, unseen.
    let c = &out.obs[COMMS][..27];
    assert_close(c[0], 1.0, "comms sees rover_0");
    assert_close(c[1], 1.0 / 5f32.sqrt(), "comms sees the drone");
    assert_close(c[3 * 6 + 3], 0.0, "vanilla out of radius");
    assert_close(c[2 * 6 + 5], 10.0 / 13f32.sqrt(), "detected low-power");
    assert_close(c[24], 1.0, "comms energy is always 1");
    assert_eq!(
        c.iter().filter(|&&v| v != 0.0).count(),
        3 + 1 + 2,
        "nothing else sensed"
    );
}

/// The drone camera: channel-major, rows from low y, columns from low x, footprint only.
#[test]
fn drone_observation_grid() {
    let s = scenario(
        r#"
        name = "grid"
        require_comms = false
        team = { rovers = 2, drones = 2, comms = 1 }
        start = { rovers = [[27.5, 21.0], [31.0, 25.0]], drones = [[25.0, 25.0], [25.0, 25.0]], comms = [[15.0, 35.0]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[20.0, 30.0]]
        "#,
    );
    let (mut batch, mut out, mut actions) = one_episode(&s);
    let o = &out.obs[DRONE][..903];
    // rover_0 at (+2.5, -4): inside h = 5; column floor((2.5 + 15) / 2) = 8, row floor((-4 + 15) / 2) = 5.
    assert_eq!(o[5 * 15 + 8], 1.0);
    // POI at (-5, +5): on the footprint's edge, inside; column 5, row 10, channel 1.
    assert_eq!(o[225 + 10 * 15 + 5], 1.0);
    // The other drone on the same spot: channel 3, cell (7, 7); the drone never sees itself.
    assert_eq!(o[3 * 225 + 7 * 15 + 7], 1.0);
    // rover_1 at (+6, 0) and the comms at (-10, +10) lie outside the footprint.
    assert_eq!(o[..900].iter().sum::<f32>(), 3.0);
    assert_eq!(o[900], 1.0);
    assert_close(o[901], 0.5, "x / W");
    // Up to dz = 3 (h = 15): now rover_1 (column floor(21/2) = 10, row 7) and the comms
    // (column floor(5/2) = 2, row floor(25/2) = 12) appear.
    for a in actions[DRONE].chunks_mut(3) {
        a.copy_from_slice(&[0.0, 0.0, 3.0]);
    }
    for a in actions[ROVER].chunks_mut(3) {
        a.copy_from_slice(&[0.0, 0.0, 3.0]);
    }
    batch.step(&actions, &mut out);
    let o = &out.obs[DRONE][..903];
    assert_eq!(o[7 * 15 + 10], 1.0);
    assert_eq!(o[2 * 225 + 12 * 15 + 2], 1.0);
    assert_eq!(o[..900].iter().sum::<f32>(), 5.0);
    // Energy: 0.4 * 3 + 0.3 * 0 = 1.2 of 100.
    assert_close(o[900], (100.0 - 1.2) / 100.0, "drone energy fraction");
    assert_eq!(batch.agents(DRONE).radius[0], 15.0);
}

/// Eq. 8 with coupling 2, the comms requirement on its boundary, and the running best score.
#[test]
fn coupled_capture_and_best_score() {
    let s = scenario(
        r#"
        name = "coupled"
        team = { rovers = 3, drones = 0, comms = 1 }
        rover = { initial_radius = 5.0 }
        start = { rovers = [[20.0, 23.0], [24.0, 20.0], [20.0, 14.0]], comms = [[20.0, 25.0]] }
        [[pois]]
        count = 1
        value = 10.0
        coupling = 2
        positions = [[20.0, 20.0]]
        "#,
    );
    let (mut batch, mut out, mut actions) = one_episode(&s);
    // State 0: rovers at d = 3, 4 (inside radius 5) and 6 (outside); the comms at d = 5 covers it
    // (radius 5, boundary included). s = 10 / ((3 + 4) / 2) = 20/7.
    let best0 = batch.pois().best[0];
    assert_close(best0, 20.0 / 7.0, "state 0 score");
    let f = batch.individual_fitness(0);
    assert_eq!(
        f[ROVER],
        vec![(20.0f32 / 7.0) as f64, (20.0f32 / 7.0) as f64, 0.0]
    );
    assert_eq!(f[COMMS], vec![(20.0f32 / 7.0) as f64]);
    // Step 1: rover_0 (0, -2) to d = 1, rover_1 (-2, 0) to d = 2: s = 10 / ((1 + 2) / 2) = 20/3.
    actions[ROVER].copy_from_slice(&[0.0, -2.0, 5.0, -2.0, 0.0, 5.0, 0.0, 0.0, 3.0]);
    batch.step(&actions, &mut out);
    assert_close(batch.pois().best[0], 20.0 / 3.0, "state 1 score");
    assert_eq!(batch.pois().best_step[0], 1);
    // Energy of rover_0: 0.5 * 5 + 0.3 * 2 = 3.1 of 150.
    assert_close(
        batch.energy_fraction(ROVER, 0),
        (150.0 - 3.1) / 150.0,
        "rover energy",
    );
    // Step 2: rover_1 walks away (d = 4 again, s = 10 / 2.5 = 4 < 20/3): the best stays, and so
    // does its step and credit.
    actions[ROVER].copy_from_slice(&[0.0, 0.0, 5.0, 2.0, 0.0, 5.0, 0.0, 0.0, 3.0]);
    batch.step(&actions, &mut out);
    assert_close(batch.pois().best[0], 20.0 / 3.0, "best is a running max");
    assert_eq!(batch.pois().best_step[0], 1);
    assert_close(
        batch.episode_score(0).team_fitness as f32,
        20.0 / 3.0,
        "team fitness",
    );
    assert_eq!(batch.episode_score(0).pois_visited, 1);
    assert_eq!(batch.episode_score(0).fraction_visited(), 1.0);
    assert_eq!(batch.teams(), &[s.team]);
}

/// No comms in reach means no capture, whatever the rovers do.
#[test]
fn capture_needs_comms_coverage() {
    let s = scenario(
        r#"
        name = "nocomms"
        team = { rovers = 1, drones = 0, comms = 1 }
        start = { rovers = [[20.0, 20.0]], comms = [[20.0, 25.1]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[20.0, 20.0]]
        "#,
    );
    let (mut batch, mut out, mut actions) = one_episode(&s);
    assert_eq!(
        batch.pois().best[0],
        0.0,
        "the comms at 5.1 does not cover it"
    );
    // Settling: the station stays where it is on that step and its radius becomes 15.
    actions[COMMS].copy_from_slice(&[2.0, 2.0, 0.5]);
    actions[ROVER].copy_from_slice(&[0.0, 0.0, 3.0]);
    batch.step(&actions, &mut out);
    let c = batch.agents(COMMS);
    assert_eq!(
        (c.x[0], c.y[0], c.radius[0], c.settled[0]),
        (20.0, 25.1, 15.0, true)
    );
    // Rover at d = 0: s = 10 / max(0, 1) = 10.
    assert_close(batch.pois().best[0], 10.0, "captured once covered");
    // Settled for good: later moves are ignored.
    actions[COMMS].copy_from_slice(&[2.0, 2.0, 0.0]);
    batch.step(&actions, &mut out);
    let c = batch.agents(COMMS);
    assert_eq!((c.x[0], c.y[0], c.radius[0]), (20.0, 25.1, 15.0));
}

/// Timed POIs lose one per step; captured late, they are worth less.
#[test]
fn timed_value_decays() {
    let s = scenario(
        r#"
        name = "timed"
        require_comms = false
        team = { rovers = 1, drones = 0, comms = 0 }
        start = { rovers = [[40.0, 40.0]] }
        [[pois]]
        count = 1
        value = 30.0
        timed = true
        positions = [[5.0, 5.0]]
        "#,
    );
    let (mut batch, mut out, mut actions) = one_episode(&s);
    actions[ROVER].copy_from_slice(&[0.0, 0.0, 3.0]);
    for t in 1..=40u32 {
        batch.step(&actions, &mut out);
        assert_eq!(
            batch.pois().value[0],
            (30.0 - t as f32).max(0.0),
            "value on state {t}"
        );
    }
}

/// Eq. 10: the dense reward, with low-power POIs hidden from rovers and comms until detected.
#[test]
fn dense_reward() {
    let s = scenario(
        r#"
        name = "dense"
        team = { rovers = 1, drones = 1, comms = 1 }
        start = { rovers = [[10.0, 10.0]], drones = [[40.0, 40.0]], comms = [[10.0, 12.0]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[10.0, 15.0]]
        [[pois]]
        count = 1
        value = 30.0
        timed = true
        positions = [[20.0, 10.0]]
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[14.0, 10.0]]
        "#,
    );
    let (mut batch, mut out, mut actions) = one_episode(&s);
    // Rover at (10, 10): vanilla 10/5 = 2, timed 30/10 = 3, low-power hidden (it lies at 4, outside
    // the radius 3, so the rover cannot detect it): 3.
    assert_close(out.reward[ROVER][0], 3.0, "rover");
    // Comms at (10, 12): vanilla 10/3, timed 30/sqrt(104): 10/3.
    assert_close(out.reward[COMMS][0], 10.0 / 3.0, "comms");
    // Drone at (40, 40), counting every POI: timed 30/sqrt(1300) beats low-power 10/sqrt(1576)
    // and vanilla 10/sqrt(1525).
    assert_close(out.reward[DRONE][0], 30.0 / 1300f32.sqrt(), "drone");
    // Step: the timed POI is worth 29 now; the rover stays: 29/10 = 2.9.
    actions[ROVER].copy_from_slice(&[0.0, 0.0, 3.0]);
    actions[DRONE].copy_from_slice(&[0.0, 0.0, 1.0]);
    batch.step(&actions, &mut out);
    assert_close(out.reward[ROVER][0], 2.9, "rover on state 1");
}

/// Eq. 1 and 9: credit to the rover, the closest covering comms and the detecting drone.
#[test]
fn credit_goes_to_rover_comms_and_detecting_drone() {
    let s = scenario(
        r#"
        name = "credit"
        team = { rovers = 1, drones = 2, comms = 2 }
        start = { rovers = [[30.0, 31.0]], drones = [[33.0, 30.0], [30.0, 32.0]], comms = [[30.0, 30.0], [31.0, 30.0]] }
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[30.0, 30.0]]
        "#,
    );
    let (batch, _, _) = one_episode(&s);
    // Both drones cover it; drone_1 (d = 2) is closer than drone_0 (d = 3), so drone_1 detects it.
    // Rover at d = 1: s = 10. comms_0 (d = 0) is closer than comms_1 (d = 1).
    let f = batch.individual_fitness(0);
    assert_eq!(f[ROVER], vec![10.0]);
    assert_eq!(f[DRONE], vec![0.0, 10.0]);
    assert_eq!(f[COMMS], vec![10.0, 0.0]);
    let sf = batch.species_fitness(0);
    assert_eq!(sf.0, [10.0, 10.0, 10.0]);
    assert_eq!(batch.episode_score(0).team_fitness, 10.0);
}

#[test]
fn detection_tie_goes_to_the_lowest_index() {
    let s = scenario(
        r#"
        name = "tie"
        team = { rovers = 1, drones = 2, comms = 1 }
        start = { rovers = [[30.0, 30.0]], drones = [[32.0, 30.0], [28.0, 30.0]], comms = [[30.0, 30.0]] }
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[30.0, 30.0]]
        "#,
    );
    let (batch, _, _) = one_episode(&s);
    assert_eq!(batch.individual_fitness(0)[DRONE], vec![10.0, 0.0]);
}

/// Energy runs out: the agent stops, senses nothing, earns nothing and captures nothing.
#[test]
fn exhausted_rover_becomes_inactive() {
    let s = scenario(
        r#"
        name = "energy"
        team = { rovers = 1, drones = 0, comms = 1 }
        rover = { start_energy = 5.0 }
        start = { rovers = [[10.0, 10.0]], comms = [[11.0, 10.0]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[40.0, 40.0]]
        "#,
    );
    let (mut batch, mut out, mut actions) = one_episode(&s);
    // o = 10, v = 0: cost 5, exactly the energy left: paid, 0 left, still active.
    actions[ROVER].copy_from_slice(&[0.0, 0.0, 10.0]);
    batch.step(&actions, &mut out);
    assert!(batch.agents(ROVER).active[0]);
    assert_eq!(batch.energy_fraction(ROVER, 0), 0.0);
    // The comms at (11, 10) senses it at (-1, 0): SW, rovers channel, 1/1.
    assert_eq!(out.obs[COMMS][2 * 6], 1.0);
    // The next action costs 0.5 * 3 + 0.3 * 2 = 2.1 > 0: inactive, stays put.
    actions[ROVER].copy_from_slice(&[2.0, 0.0, 3.0]);
    batch.step(&actions, &mut out);
    let r = batch.agents(ROVER);
    assert!(!r.active[0]);
    assert_eq!((r.x[0], r.y[0]), (10.0, 10.0));
    assert!(out.obs[ROVER].iter().all(|&v| v == 0.0));
    assert_eq!(out.reward[ROVER][0], 0.0);
    // Comms never sense an inactive rover.
    assert_eq!(out.obs[COMMS][2 * 6], 0.0);
}

/// A rover's chance to detect a low-power POI in its radius is o / 100 per draw.
#[test]
fn rover_detection_rate_is_radius_over_100() {
    let s = scenario(
        r#"
        name = "lowpower"
        team = { rovers = 1, drones = 0, comms = 1 }
        start = { rovers = [[30.0, 30.0]], comms = [[30.0, 30.0]] }
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[31.0, 30.0]]
        "#,
    );
    let n = 20_000;
    let mut batch = env_sim::EnvBatch::uniform(&s, s.team, n).unwrap();
    let mut out = batch.new_output();
    let seeds: Vec<u64> = (0..n as u64).collect();
    batch.reset(&seeds, &mut out).unwrap();
    // State 0: radius 3, so p = 0.03; the standard error over 20000 draws is 0.0012.
    let hits = (0..n).filter(|&e| batch.pois().detected[e]).count() as f64 / n as f64;
    assert!((hits - 0.03).abs() < 0.005, "detection rate {hits}");
    // A detected POI is captured at once: s = 10 / max(1, 1).
    let e = (0..n).find(|&e| batch.pois().detected[e]).unwrap();
    assert_eq!(batch.pois().best[e], 10.0);
}

/// Index of POI `k` of episode `e` in the batch's flat POI arrays.
fn poi(batch: &env_sim::EnvBatch, e: usize, k: usize) -> usize {
    batch.poi_range(e).start + k
}

/// `n` episodes of `scenario` on seeds 0..n, reset.
fn many(scenario: &env_sim::Scenario, n: usize) -> (env_sim::EnvBatch, env_sim::StepOutput) {
    let mut batch = env_sim::EnvBatch::uniform(scenario, scenario.team, n).unwrap();
    let mut out = batch.new_output();
    let seeds: Vec<u64> = (0..n as u64).collect();
    batch.reset(&seeds, &mut out).unwrap();
    (batch, out)
}

/// `hits` of `n` Bernoulli draws against chance `p`, within 5 standard deviations.
fn assert_rate(hits: usize, n: usize, p: f64, what: &str) {
    let sd = (p * (1.0 - p) / n as f64).sqrt();
    let rate = hits as f64 / n as f64;
    assert!(
        (rate - p).abs() <= 5.0 * sd,
        "{what}: rate {rate}, want {p} (sd {sd})"
    );
}

/// An undetected low-power POI is absent from rover and comms sensors and rewards, even where it
/// would win the max; drones count it in theirs.
#[test]
fn undetected_low_power_poi_is_hidden_from_rovers_and_comms() {
    let s = scenario(
        r#"
        name = "hidden"
        team = { rovers = 1, drones = 1, comms = 1 }
        start = { rovers = [[10.0, 10.0]], drones = [[40.0, 40.0]], comms = [[12.0, 10.0]] }
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[11.0, 10.0]]
        [[pois]]
        count = 1
        value = 10.0
        positions = [[10.0, 15.0]]
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[40.0, 34.0]]
        "#,
    );
    let (batch, out, _) = one_episode(&s);
    // Seed 0's draw (3 %) for the POI at d = 1 happens to miss: the case under test.
    assert!(!batch.pois().detected[0] && !batch.pois().detected[2]);
    // Rover: the hidden POI at d = 1 would give 10; the vanilla one at d = 5 gives 10 / 5.
    assert_close(out.reward[ROVER][0], 2.0, "rover reward");
    // Comms at (12, 10): hidden at d = 1 (10), vanilla at sqrt(4 + 25): 10 / 5.385.
    assert_close(out.reward[COMMS][0], 10.0 / 29f32.sqrt(), "comms reward");
    // Drone at (40, 40): the low-power POI at (40, 34), d = 6, outside its footprint (6 > 5)
    // and so undetected, still counts for it: 10 / 6.
    assert_close(out.reward[DRONE][0], 10.0 / 6.0, "drone reward");
    // No POI channel of the rover or the comms holds anything: the hidden POI is in both radii,
    // the vanilla one in neither.
    for (who, o) in [("rover", &out.obs[ROVER]), ("comms", &out.obs[COMMS])] {
        for q in 0..4 {
            for ch in 3..6 {
                assert_eq!(o[q * 6 + ch], 0.0, "{who} quadrant {q} channel {ch}");
            }
        }
    }
    // Nor can it be captured, though a rover and a comms station are on it.
    assert_eq!(batch.pois().best[0], 0.0);
}

/// The chance is o / 100 at o = 10, drawn anew each step, only within the radius.
#[test]
fn rover_detection_at_radius_10_over_repeated_draws() {
    let s = scenario(
        r#"
        name = "reach"
        team = { rovers = 1, drones = 0, comms = 1 }
        start = { rovers = [[30.0, 30.0]], comms = [[30.0, 30.0]] }
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[39.9, 30.0]]
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[30.0, 40.1]]
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[19.9, 30.0]]
        "#,
    );
    let n = 20_000;
    let (mut batch, mut out) = many(&s, n);
    let detected = |b: &env_sim::EnvBatch, k: usize| {
        (0..n).filter(|&e| b.pois().detected[poi(b, e, k)]).count()
    };
    // State 0: radius 3, the POI at 9.9 lies outside it: no draw at all.
    assert_eq!(detected(&batch, 0), 0);
    let mut actions = batch.new_actions();
    for a in actions[ROVER].chunks_mut(3) {
        a.copy_from_slice(&[0.0, 0.0, 10.0]);
    }
    for t in 1..=5 {
        batch.step(&actions, &mut out);
        // Detected by state t: 1 - 0.9^t.
        let p = 1.0 - 0.9f64.powi(t);
        assert_rate(detected(&batch, 0), n, p, &format!("detected by state {t}"));
        // At 10.1 > o = 10, above or to the left: never.
        assert_eq!(detected(&batch, 1), 0, "outside the radius on state {t}");
        assert_eq!(detected(&batch, 2), 0, "outside the radius on state {t}");
    }
}

/// A rover that ran dry draws nothing more.
#[test]
fn inactive_rovers_do_not_detect() {
    let s = scenario(
        r#"
        name = "dry"
        team = { rovers = 1, drones = 0, comms = 1 }
        rover = { start_energy = 4.0 }
        start = { rovers = [[30.0, 30.0]], comms = [[30.0, 30.0]] }
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[31.0, 30.0]]
        "#,
    );
    let n = 5_000;
    let (mut batch, mut out) = many(&s, n);
    let on_state_0: Vec<bool> = (0..n).map(|e| batch.pois().detected[e]).collect();
    assert_rate(
        on_state_0.iter().filter(|&&d| d).count(),
        n,
        0.03,
        "state 0 at o = 3",
    );
    // o = 10 costs 5 > 4: the rover goes inactive on step 1 and stays so.
    let mut actions = batch.new_actions();
    for a in actions[ROVER].chunks_mut(3) {
        a.copy_from_slice(&[0.0, 0.0, 10.0]);
    }
    for _ in 0..20 {
        batch.step(&actions, &mut out);
    }
    assert!(batch.agents(ROVER).active.iter().all(|&a| !a));
    let now: Vec<bool> = (0..n).map(|e| batch.pois().detected[e]).collect();
    assert_eq!(now, on_state_0, "an inactive rover detected a POI");
}

/// Within a step drones detect first: a POI under a drone and in a rover's radius is always the
/// drone's, though the rover's draw would have found it 10 % of the time.
#[test]
fn drones_detect_before_rovers_draw() {
    let s = scenario(
        r#"
        name = "first"
        team = { rovers = 1, drones = 1, comms = 1 }
        rover = { initial_radius = 10.0 }
        start = { rovers = [[30.0, 30.0]], drones = [[30.0, 30.0]], comms = [[30.0, 30.0]] }
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[31.0, 30.0]]
        "#,
    );
    let (batch, _) = many(&s, 2_000);
    for e in 0..2_000 {
        assert_eq!(batch.pois().detected_by_drone[e], 0, "episode {e}");
        assert_eq!(batch.individual_fitness(e)[DRONE], vec![10.0]);
    }
}

/// A low-power POI that a rover's draw found gives no drone credit.
#[test]
fn rover_detected_poi_gives_no_drone_credit() {
    let s = scenario(
        r#"
        name = "roverfind"
        team = { rovers = 1, drones = 1, comms = 1 }
        rover = { initial_radius = 10.0 }
        start = { rovers = [[30.0, 30.0]], drones = [[10.0, 10.0]], comms = [[30.0, 30.0]] }
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[31.0, 30.0]]
        "#,
    );
    let n = 2_000;
    let (batch, _) = many(&s, n);
    let found: Vec<usize> = (0..n).filter(|&e| batch.pois().detected[e]).collect();
    assert_rate(found.len(), n, 0.1, "rover draws at o = 10");
    for &e in &found {
        let f = batch.individual_fitness(e);
        assert_eq!((f[ROVER][0], f[DRONE][0], f[COMMS][0]), (10.0, 0.0, 10.0));
    }
}

/// Coupling 2 with four rovers in range: the two closest capture and get the credit; of two at
/// the same distance the lower index counts.
#[test]
fn credit_goes_to_the_c_closest_rovers() {
    let s = scenario(
        r#"
        name = "closest"
        require_comms = false
        team = { rovers = 4, drones = 0, comms = 0 }
        rover = { initial_radius = 3.0 }
        start = { rovers = [[21.0, 20.0], [20.0, 22.0], [17.0, 20.0], [22.0, 20.0]] }
        [[pois]]
        count = 1
        value = 10.0
        coupling = 2
        positions = [[20.0, 20.0]]
        "#,
    );
    let (batch, _, _) = one_episode(&s);
    // Distances 1, 2, 3, 2: rover_0 and rover_1 (rover_3 ties rover_1 and loses on index).
    // s = 10 / ((1 + 2) / 2) = 20/3.
    let want = (20.0f32 / 3.0) as f64;
    assert_close(batch.pois().best[0], 20.0 / 3.0, "score");
    assert_eq!(
        batch.individual_fitness(0)[ROVER],
        vec![want, want, 0.0, 0.0]
    );
}

/// A later state that only equals the best score keeps the first t* and its credit.
#[test]
fn an_equal_later_score_keeps_the_first_credit() {
    let s = scenario(
        r#"
        name = "equal"
        require_comms = false
        team = { rovers = 2, drones = 0, comms = 0 }
        start = { rovers = [[20.0, 20.5], [20.0, 22.5]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[20.0, 20.0]]
        "#,
    );
    let (mut batch, mut out, mut actions) = one_episode(&s);
    // State 0: rover_0 at d = 0.5: s = 10 / max(0.5, 1) = 10.
    assert_eq!(batch.pois().best[0], 10.0);
    // Step 1: the two swap places: rover_1 at d = 0.5 scores 10 again.
    actions[ROVER].copy_from_slice(&[0.0, 2.0, 3.0, 0.0, -2.0, 3.0]);
    batch.step(&actions, &mut out);
    assert_eq!(batch.pois().best[0], 10.0);
    assert_eq!(batch.pois().best_step[0], 0);
    assert_eq!(batch.individual_fitness(0)[ROVER], vec![10.0, 0.0]);
}

/// Settle below the threshold: the station moves on, radius 5; at 0.5 it settles where it is.
#[test]
fn settle_below_one_half_keeps_moving() {
    let s = scenario(
        r#"
        name = "settle"
        team = { rovers = 1, drones = 0, comms = 1 }
        start = { rovers = [[10.0, 10.0]], comms = [[20.0, 20.0]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[40.0, 40.0]]
        "#,
    );
    let (mut batch, mut out, mut actions) = one_episode(&s);
    actions[ROVER].copy_from_slice(&[0.0, 0.0, 3.0]);
    actions[COMMS].copy_from_slice(&[1.0, 1.0, 0.49]);
    batch.step(&actions, &mut out);
    let c = batch.agents(COMMS);
    assert_eq!(
        (c.x[0], c.y[0], c.radius[0], c.settled[0]),
        (21.0, 21.0, 5.0, false)
    );
    actions[COMMS].copy_from_slice(&[1.0, 1.0, 0.5]);
    batch.step(&actions, &mut out);
    let c = batch.agents(COMMS);
    assert_eq!(
        (c.x[0], c.y[0], c.radius[0], c.settled[0]),
        (21.0, 21.0, 15.0, true)
    );
}

/// Eq. 7: a drone pays 0.4 dz + 0.3 v; one that cannot pay stops for good, senses nothing and
/// detects nothing.
#[test]
fn drone_energy_and_running_dry() {
    let s = scenario(
        r#"
        name = "droneenergy"
        team = { rovers = 1, drones = 1, comms = 1 }
        start = { rovers = [[10.0, 10.0]], drones = [[30.0, 30.0]], comms = [[10.0, 10.0]] }
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[40.0, 30.0]]
        "#,
    );
    let (mut batch, mut out, mut actions) = one_episode(&s);
    // (2, 0) at height 2: 0.4 * 2 + 0.3 * 2 = 1.4.
    actions[DRONE].copy_from_slice(&[2.0, 0.0, 2.0]);
    actions[ROVER].copy_from_slice(&[0.0, 0.0, 3.0]);
    batch.step(&actions, &mut out);
    let d = batch.agents(DRONE);
    assert_eq!((d.x[0], d.z[0], d.radius[0]), (32.0, 2.0, 10.0));
    assert_close(
        batch.energy_fraction(DRONE, 0),
        (100.0 - 1.4) / 100.0,
        "drone",
    );
    // The POI at dx = 8 lies in the footprint of 10: detected, credited to the drone.
    assert_eq!(batch.pois().detected_by_drone[0], 0);
    // A diagonal rover move pays its Euclidean length: 0.5 * 3 + 0.3 * |(1.5, 2)| = 2.25.
    actions[ROVER].copy_from_slice(&[1.5, 2.0, 3.0]);
    batch.step(&actions, &mut out);
    assert_close(
        batch.energy_fraction(ROVER, 0),
        (150.0 - 1.5 - 2.25) / 150.0,
        "rover",
    );

    let dry = scenario(
        r#"
        name = "dronedry"
        team = { rovers = 1, drones = 1, comms = 1 }
        drone = { start_energy = 1.0 }
        start = { rovers = [[10.0, 10.0]], drones = [[30.0, 30.0]], comms = [[10.0, 10.0]] }
        [[pois]]
        count = 1
        value = 10.0
        low_power = true
        positions = [[38.0, 30.0]]
        "#,
    );
    let (mut batch, mut out, mut actions) = one_episode(&dry);
    // Height 3 costs 1.2 > 1: inactive; it would have covered the POI (h = 15).
    actions[DRONE].copy_from_slice(&[0.0, 0.0, 3.0]);
    actions[ROVER].copy_from_slice(&[0.0, 0.0, 3.0]);
    batch.step(&actions, &mut out);
    let d = batch.agents(DRONE);
    assert!(!d.active[0]);
    assert_eq!(
        (d.x[0], d.y[0], d.z[0], d.radius[0]),
        (30.0, 30.0, 1.0, 5.0)
    );
    assert!(!batch.pois().detected[0]);
    assert!(out.obs[DRONE].iter().all(|&v| v == 0.0));
    assert_eq!(out.reward[DRONE][0], 0.0);
}

/// Distances below 1 count as 1 in eq. 4, 5, 8 and 10.
#[test]
fn distances_below_one_count_as_one() {
    let s = scenario(
        r#"
        name = "near"
        require_comms = false
        team = { rovers = 2, drones = 0, comms = 0 }
        start = { rovers = [[10.0, 10.0], [10.5, 10.0]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[10.0, 10.5]]
        "#,
    );
    let (batch, out, _) = one_episode(&s);
    let o = &out.obs[ROVER][..27];
    // rover_1 at (+0.5, 0): +x axis, NE: 1 / max(0.5, 1).
    assert_eq!(o[0], 1.0);
    // POI at (0, +0.5): +y axis, NW, vanilla channel: 10 / max(0.5, 1).
    assert_eq!(o[6 + 3], 10.0);
    assert_eq!(out.reward[ROVER][0], 10.0);
    assert_eq!(batch.pois().best[0], 10.0);
}

/// The drone camera shows active agents only.
#[test]
fn drone_camera_ignores_inactive_agents() {
    let s = scenario(
        r#"
        name = "camera"
        require_comms = false
        team = { rovers = 1, drones = 1, comms = 0 }
        rover = { start_energy = 1.0 }
        start = { rovers = [[27.0, 25.0]], drones = [[25.0, 25.0]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[40.0, 40.0]]
        "#,
    );
    let (mut batch, mut out, mut actions) = one_episode(&s);
    // rover_0 at (+2, 0): column floor(17 / 2) = 8, row 7.
    assert_eq!(out.obs[DRONE][7 * 15 + 8], 1.0);
    // o = 3 costs 1.5 > 1: the rover goes inactive and leaves the picture.
    actions[ROVER].copy_from_slice(&[0.0, 0.0, 3.0]);
    actions[DRONE].copy_from_slice(&[0.0, 0.0, 1.0]);
    batch.step(&actions, &mut out);
    assert!(!batch.agents(ROVER).active[0]);
    assert_eq!(out.obs[DRONE][..225].iter().sum::<f32>(), 0.0);
}

/// A timed low-power POI: hidden until detected, then sensed on the low-power channel with its
/// decaying value.
#[test]
fn timed_low_power_poi() {
    let s = scenario(
        r#"
        name = "timedlow"
        team = { rovers = 1, drones = 1, comms = 1 }
        start = { rovers = [[30.0, 30.0]], drones = [[30.0, 30.0]], comms = [[10.0, 10.0]] }
        [[pois]]
        count = 1
        value = 30.0
        timed = true
        low_power = true
        positions = [[31.0, 30.0]]
        "#,
    );
    let (mut batch, mut out, mut actions) = one_episode(&s);
    assert!(batch.pois().detected[0], "under the drone on state 0");
    // (+1, 0): NE, low-power channel, 30 / 1; the timed channel stays empty.
    assert_eq!((out.obs[ROVER][5], out.obs[ROVER][4]), (30.0, 0.0));
    actions[ROVER].copy_from_slice(&[0.0, 0.0, 3.0]);
    actions[DRONE].copy_from_slice(&[0.0, 0.0, 1.0]);
    batch.step(&actions, &mut out);
    assert_eq!(batch.pois().value[0], 29.0);
    assert_eq!(out.obs[ROVER][5], 29.0);
}

/// Of two stations only the second covers the POI: the capture counts, and the credit is
/// the second's.
#[test]
fn the_covering_station_is_found_among_several() {
    let s = scenario(
        r#"
        name = "stations"
        team = { rovers = 1, drones = 0, comms = 2 }
        start = { rovers = [[20.0, 20.0]], comms = [[40.0, 40.0], [22.0, 20.0]] }
        [[pois]]
        count = 1
        value = 10.0
        positions = [[20.0, 20.0]]
        [[pois]]
        count = 1
        value = 10.0
        positions = [[45.0, 45.0]]
        "#,
    );
    let (batch, _, _) = one_episode(&s);
    // POI 0: the rover on it, comms_1 at d = 2 covers it (comms_0 is 28 away): 10 / max(0, 1).
    assert_eq!(batch.pois().best[0], 10.0);
    assert_eq!(batch.individual_fitness(0)[COMMS], vec![0.0, 10.0]);
    assert_eq!(batch.episode_score(0).fraction_visited(), 0.5);
}
