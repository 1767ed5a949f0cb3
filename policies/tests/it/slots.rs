//! Slot-reading policies (`ppo.slot_input`): the slot code by hand, and an agent's action the
//! same whether it acts alone from its bundle slot (a robot) or in a batch of other teams.

use env_sim::{EnvBatch, PerSpecies, Scenario, Species, TeamSpec};
use policies::TeamBundle;
use policies::{DEFAULT_HIDDEN, PolicySpec};
use policies::{Noise, Partners, Policy, Scratch, SlotIndex, TeamController};

fn plain(scenario: &Scenario, s: Species, seed: u64) -> Policy {
    Policy::new(
        PolicySpec::for_scenario(scenario, s, &DEFAULT_HIDDEN),
        &mut Noise::new(seed),
    )
}

fn slot_reading(scenario: &Scenario, s: Species, seed: u64) -> Policy {
    let mut p = Policy::new(
        PolicySpec::for_scenario(scenario, s, &DEFAULT_HIDDEN).with_slot_input(true),
        &mut Noise::new(seed),
    );
    // Larger last-layer weights than at init, so that the slot input moves the action.
    for w in p.actor.layers.last_mut().unwrap().w.iter_mut() {
        *w *= 100.0;
    }
    p
}

/// (k + 1/2) / n: the first of four stations 0.125, the last 0.875, one alone 0.5.
#[test]
fn the_slot_code_by_hand() {
    let code = |index, count| SlotIndex { index, count }.code();
    assert_eq!(code(0, 4), 0.125);
    assert_eq!(code(3, 4), 0.875);
    assert_eq!(code(0, 1), 0.5);
    assert_eq!(code(2, 5), 0.5);
}

/// The cell of slot k of n (`ppo.slot_encoding = "cell"`): a near-square grid over the world, round(sqrt(n
/// H / W)) rows from low y, each row's cells spread over the width, the last row holding what is
/// left; read as (x / W, y / H).
#[test]
fn the_slot_cell_by_hand() {
    let square = [50.0, 50.0];
    let cell = |index, count, world| SlotIndex { index, count }.cell(world);
    let near = |a: [f32; 2], b: [f32; 2]| (a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6;
    // 6 on 50 x 50: 2 rows (sqrt 6 = 2.45) of 3, at y = 12.5 and 37.5, x = 50 (c + 1/2) / 3.
    assert!(near(cell(0, 6, square), [1.0 / 6.0, 0.25]));
    assert!(near(cell(4, 6, square), [0.5, 0.75]));
    // 7: 3 rows (sqrt 7 = 2.65) of 3, 3 and the last alone, in the middle.
    assert!(near(cell(6, 7, square), [0.5, 2.5 / 3.0]));
    assert_eq!(cell(3, 7, square)[1], 0.5);
    // One alone: the centre; 4 on a world twice as wide as high: 1 row (sqrt 2 = 1.41) of 4.
    assert!(near(cell(0, 1, square), [0.5, 0.5]));
    assert!(near(cell(3, 4, [100.0, 50.0]), [0.875, 0.5]));

    // A cell-reading spec takes two inputs after the observation, from the config's
    // `slot_encoding`; the code one; without `slot_input` none.
    let scenario = Scenario::load("loose").unwrap();
    let mut cfg = policies::PpoConfig {
        slot_input: vec![Species::Comms],
        slot_encoding: policies::SlotEncoding::Cell,
        ..Default::default()
    };
    let spec = cfg.new_spec(&scenario, Species::Comms).unwrap();
    assert_eq!(spec.input_dim(), 27 + 2);
    let mut row = Vec::new();
    let obs = vec![0.25f32; 27];
    let mut memory = policies::AgentMemory::default();
    spec.push_input(
        &obs,
        SlotIndex { index: 4, count: 6 },
        0,
        &mut memory,
        &mut row,
    );
    assert_eq!(&row[..27], &obs[..]);
    assert_eq!(&row[27..], &[0.5, 0.75]);
    assert_eq!(
        cfg.new_spec(&scenario, Species::Rover).unwrap().input_dim(),
        27
    );
    cfg.slot_encoding = policies::SlotEncoding::Code;
    assert_eq!(
        cfg.new_spec(&scenario, Species::Comms).unwrap().input_dim(),
        28
    );
}

/// The cell read as the move toward it (`slot_encoding = "offset"`): the offset in world units
/// over max(2, |dx|, |dy|). On 50 x 50: 2 away on x is (1, 0); 1 away on y, within reach, is
/// (0, 0.5), the move that lands on it over 2; from afar the heading, its larger axis at 1; on
/// the cell nothing. A spec reads it from the observation's last two values (the own position),
/// a rover its pack's cell; a scenario without the own position reads the cell itself.
#[test]
fn the_slot_offset_by_hand() {
    let w = [50.0, 50.0];
    let is = |got: [f32; 2], want: [f32; 2]| {
        assert!(
            (got[0] - want[0]).abs() < 1e-5 && (got[1] - want[1]).abs() < 1e-5,
            "{got:?} against {want:?}"
        )
    };
    is(
        SlotIndex::offset([0.5, 0.75], [0.46, 0.75], w, 2.0),
        [1.0, 0.0],
    );
    is(
        SlotIndex::offset([0.5, 0.75], [0.5, 0.73], w, 2.0),
        [0.0, 0.5],
    );
    is(
        SlotIndex::offset([1.0 / 6.0, 0.25], [0.5, 0.5], w, 2.0),
        [-1.0, -0.75],
    );
    assert_eq!(
        SlotIndex::offset([0.5, 0.5], [0.5, 0.5], w, 2.0),
        [0.0, 0.0]
    );

    let mut scenario = Scenario::load("loose").unwrap();
    let cfg = policies::PpoConfig {
        slot_input: vec![Species::Comms, Species::Rover],
        slot_encoding: policies::SlotEncoding::Offset,
        ..Default::default()
    };
    let spec = cfg.new_spec(&scenario, Species::Comms).unwrap();
    assert!(spec.slot_offset);
    assert_eq!(spec.input_dim(), 27 + 2);
    // Station 4 of 6 (cell (0.5, 0.75)) at (0.25, 0.25): 12.5 and 25 away, over 25.
    let mut row = Vec::new();
    spec.push_input(
        &[0.25f32; 27],
        SlotIndex { index: 4, count: 6 },
        0,
        &mut policies::AgentMemory::default(),
        &mut row,
    );
    assert_eq!(&row[27..], &[0.5, 1.0]);
    // A rover of tight-3 in pack 1 of 4 (cell (0.75, 0.25)), at the centre: (12.5, -12.5).
    let rover = cfg
        .new_spec(&Scenario::load("tight-3").unwrap(), Species::Rover)
        .unwrap();
    assert_eq!((rover.slot_pack, rover.slot_offset), (Some(3), true));
    let mut obs = vec![0.0; rover.obs_dim];
    let d = obs.len();
    obs[d - 2..].copy_from_slice(&[0.5, 0.5]);
    let mut row = Vec::new();
    rover.push_input(
        &obs,
        SlotIndex {
            index: 5,
            count: 12,
        },
        0,
        &mut policies::AgentMemory::default(),
        &mut row,
    );
    assert_eq!(&row[d..d + 2], &[1.0, -1.0]);
    // Without the own position in the observation a station reads its cell itself.
    scenario.observe_position = false;
    let blind = cfg.new_spec(&scenario, Species::Comms).unwrap();
    assert!(!blind.slot_offset && blind.slot_cell.is_some());
    let mut row = Vec::new();
    blind.push_input(
        &[0.25f32; 25],
        SlotIndex { index: 4, count: 6 },
        0,
        &mut policies::AgentMemory::default(),
        &mut row,
    );
    assert_eq!(&row[25..], &[0.5, 0.75]);
}

/// Rovers read their pack's cell (`slot_encoding = "cell"` with rovers in `slot_input`): of
/// 12 rovers at coupling 3, 12 / 3 = 4 packs, slot k in pack k % 4, each pack the cell of a
/// grid of 4 (2 rows of 2, centres 12.5 and 37.5 on 50 x 50). Slots 1, 5 and 9 share pack 1's
/// cell (37.5, 12.5); 13 rovers still make 4 packs; packs of 1 are the plain cell. The pack is
/// the scenario's largest coupling over every stage, and only rovers travel in packs.
#[test]
fn rovers_read_their_packs_cell() {
    let square = [50.0, 50.0];
    let pack = |index, count, p| SlotIndex { index, count }.pack_cell(square, p);
    for k in [1, 5, 9] {
        assert_eq!(pack(k, 12, 3), [0.75, 0.25], "slot {k}");
    }
    assert_eq!(pack(2, 12, 3), [0.25, 0.75]);
    assert_eq!(pack(12, 13, 3), [0.25, 0.25]);
    // Fewer rovers than the coupling: one pack, the centre.
    assert_eq!(pack(1, 2, 3), [0.5, 0.5]);
    for k in 0..7 {
        assert_eq!(pack(k, 7, 1), SlotIndex { index: k, count: 7 }.cell(square));
    }

    let cfg = policies::PpoConfig {
        slot_input: vec![Species::Comms, Species::Rover],
        slot_encoding: policies::SlotEncoding::Cell,
        ..Default::default()
    };
    let spec = |name: &str, s| cfg.new_spec(&Scenario::load(name).unwrap(), s).unwrap();
    assert_eq!(spec("tight-3", Species::Rover).slot_pack, Some(3));
    assert_eq!(spec("tight-3", Species::Comms).slot_pack, None);
    assert_eq!(spec("loose", Species::Rover).slot_pack, None);
    // adapt couples 1, then 3, then 1: its rovers pack in threes on every stage.
    let adapt = Scenario::load("adapt").unwrap();
    for stage in 0..3 {
        let staged = adapt.stage(stage).unwrap();
        assert_eq!(staged.max_coupling(), 3, "stage {stage}");
    }
    let mut row = Vec::new();
    let s = spec("tight-3", Species::Rover);
    let d = s.obs_dim;
    s.push_input(
        &vec![0.0; d],
        SlotIndex {
            index: 5,
            count: 12,
        },
        0,
        &mut policies::AgentMemory::default(),
        &mut row,
    );
    assert_eq!(&row[d..d + 2], &[0.75, 0.25]);
}

/// Episode 0 holds 3 stations, episode 1 two: rows 0, 1, 2 are slots 0..3 of 3, rows 3 and 4
/// slots 0 and 1 of 2.
#[test]
fn a_rows_slot_is_its_place_in_its_own_episode() {
    let scenario = Scenario::load("loose").unwrap();
    let batch = EnvBatch::new(
        &scenario,
        vec![TeamSpec::new(2, 0, 3), TeamSpec::new(1, 1, 2)],
    )
    .unwrap();
    let got: Vec<(usize, usize)> = (0..5)
        .map(|r| {
            let s = SlotIndex::of_row(&batch, Species::Comms, r);
            (s.index, s.count)
        })
        .collect();
    assert_eq!(got, [(0, 3), (1, 3), (2, 3), (0, 2), (1, 2)]);
    assert_eq!(
        SlotIndex::of_row(&batch, Species::Rover, 2),
        SlotIndex { index: 0, count: 1 }
    );
}

/// A bundle's slots count per species: comms_0 of 3 is slot 0 of 3, comms_2 slot 2 of 3, and
/// the slot-reading spec survives the round trip; a spec without it writes no such field, so
/// bundles of policies that read no slot are the bytes they were before.
#[test]
fn bundle_slots_and_the_spec_round_trip() {
    let scenario = Scenario::load("loose").unwrap();
    let rover = plain(&scenario, Species::Rover, 1);
    let comms = slot_reading(&scenario, Species::Comms, 2);
    let bundle = TeamBundle::new(
        "loose",
        "slots",
        vec![rover.clone(), comms],
        PerSpecies([vec![0; 2], vec![], vec![1; 3]]),
    )
    .unwrap();
    let at = |k: usize| {
        let s = bundle.slot_index(k);
        (bundle.meta.slots[k].agent_id.clone(), s.index, s.count)
    };
    assert_eq!(at(1), ("rover_1".into(), 1, 2));
    assert_eq!(at(2), ("comms_0".into(), 0, 3));
    assert_eq!(at(4), ("comms_2".into(), 2, 3));
    let again = TeamBundle::from_bytes(&bundle.to_bytes()).unwrap();
    assert!(again.policies[1].spec.slot_input);
    assert_eq!(again.policies[1].spec.input_dim(), 28);
    assert_eq!(again.policies, bundle.policies);
    let json = serde_json::to_string(&rover.spec).unwrap();
    assert!(!json.contains("slot_input"), "{json}");
}

/// Each action of a slot-reading team, from a batch of two teams, equals the one the same policy
/// gives the observation alone at that slot (a robot's agent node), bit for bit; one observation
/// in two slots gets two actions.
#[test]
fn a_slot_reading_team_acts_alone_as_in_a_batch() {
    let scenario = Scenario::load("loose").unwrap();
    let comms = slot_reading(&scenario, Species::Comms, 3);
    let teams = vec![TeamSpec::new(0, 0, 4), TeamSpec::new(0, 0, 3)];
    let mut batch = EnvBatch::new(&scenario, teams).unwrap();
    let mut out = batch.new_output();
    batch.reset(&[11, 12], &mut out).unwrap();
    let rows = batch.agent_count(Species::Comms);
    let mut controller = TeamController::new(
        vec![comms.clone()],
        PerSpecies([vec![], vec![], vec![0; rows]]),
    );
    let mut actions = batch.new_actions();
    controller.act(&batch, &out, &mut actions);
    let dim = batch.obs_dim(Species::Comms);
    let obs = |r: usize| &out.obs[Species::Comms][r * dim..(r + 1) * dim];
    let mut scratch = Scratch::default();
    for r in 0..rows {
        let alone = comms
            .act(
                obs(r),
                SlotIndex::of_row(&batch, Species::Comms, r),
                0,
                &mut Default::default(),
                &mut scratch,
            )
            .unwrap();
        let got = &actions[Species::Comms][r * 3..(r + 1) * 3];
        assert_eq!(
            alone.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            "row {r}"
        );
    }
    let at = |index| {
        comms
            .act(
                obs(0),
                SlotIndex { index, count: 4 },
                0,
                &mut Default::default(),
                &mut Scratch::default(),
            )
            .unwrap()
    };
    assert_ne!(at(0), at(1), "one observation in slots 0 and 1");
}

/// With partners, a slot-reading species trains as many agents as the partners' team has of
/// it (the codes it will see there); a policy that reads no slot keeps the island's own count.
#[test]
fn a_slot_reading_island_plays_the_partner_teams_count() {
    let scenario = Scenario::load("loose").unwrap();
    let rover = plain(&scenario, Species::Rover, 4);
    let comms = slot_reading(&scenario, Species::Comms, 5);
    let partners = Partners {
        policies: vec![rover, comms],
        slots: PerSpecies([vec![0; 3], vec![], vec![1; 7]]),
        respond: None,
    };
    let count = |slot_input| {
        let (batch, _) = policies::island_batch(
            &scenario,
            Species::Comms,
            slot_input,
            env_sim::RewardKind::Increment,
            2,
            Some(&partners),
        )
        .unwrap();
        (batch.team(0).comms, batch.team(0).rovers)
    };
    assert_eq!(count(true), (7, 3));
    assert_eq!(
        count(false),
        (scenario.team.count(Species::Comms).max(4), 3)
    );
}

/// A respond island (`Partners::respond`): the partners' whole team, the trained species'
/// other slots played by their own policies and the responding slot left to the trained
/// policy, in every episode; its rows are the only samples. A slot the team lacks is the
/// island's own world.
#[test]
fn a_respond_island_plays_the_partner_team_and_leaves_one_slot_to_the_trained_policy() {
    let scenario = Scenario::load("loose").unwrap();
    let rover = plain(&scenario, Species::Rover, 4);
    let (c0, c1) = (
        plain(&scenario, Species::Comms, 5),
        plain(&scenario, Species::Comms, 6),
    );
    let partners = Partners {
        policies: vec![rover, c0, c1],
        slots: PerSpecies([vec![0; 3], vec![], vec![1, 2, 2, 1, 2]]),
        respond: Some(3),
    };
    let (mut batch, controller) = policies::island_batch(
        &scenario,
        Species::Comms,
        false,
        env_sim::RewardKind::Increment,
        2,
        Some(&partners),
    )
    .unwrap();
    let mut controller = controller.expect("partners drive");
    assert_eq!((batch.team(1).rovers, batch.team(1).comms), (3, 5));
    let rows: Vec<bool> = (0..10)
        .map(|r| policies::trained_row(&batch, Species::Comms, r, Some(&partners)))
        .collect();
    let want: Vec<bool> = (0..10).map(|r| r % 5 == 3).collect();
    assert_eq!(rows, want, "slot 3 of each episode");

    let mut out = batch.new_output();
    batch.reset(&[40, 41], &mut out).unwrap();
    let mut actions = batch.new_actions();
    actions[Species::Comms].fill(f32::NAN);
    controller.act(&batch, &out, &mut actions);
    let dim = batch.obs_dim(Species::Comms);
    let a = env_sim::ACTION_DIM;
    for r in 0..10 {
        let got = &actions[Species::Comms][r * a..(r + 1) * a];
        if r % 5 == 3 {
            assert!(
                got.iter().all(|x| x.is_nan()),
                "row {r} is the trained policy's"
            );
            continue;
        }
        let p = &partners.policies[partners.slots[Species::Comms][r % 5]];
        let want = p
            .act(
                &out.obs[Species::Comms][r * dim..(r + 1) * dim],
                SlotIndex::of_row(&batch, Species::Comms, r),
                0,
                &mut Default::default(),
                &mut Scratch::default(),
            )
            .unwrap();
        assert_eq!(got, want.as_slice(), "row {r}: its partner policy's action");
    }

    let beyond = Partners {
        respond: Some(5),
        ..partners.clone()
    };
    let (batch, _) = policies::island_batch(
        &scenario,
        Species::Comms,
        false,
        env_sim::RewardKind::Increment,
        2,
        Some(&beyond),
    )
    .unwrap();
    assert_eq!(
        batch.team(0).comms,
        scenario.team.count(Species::Comms).max(4),
        "no slot 5: the island's own count"
    );
    assert!(
        (0..batch.agent_count(Species::Comms)).all(|r| policies::trained_row(
            &batch,
            Species::Comms,
            r,
            Some(&beyond)
        ))
    );
}
