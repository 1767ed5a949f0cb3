//! The whole loop on a tiny budget: it runs, the mainland improves the best team within the first
//! ecological step, it is deterministic, and a checkpoint resumes it exactly.

use crate::common;

use env_sim::scripted::run_episodes;
use env_sim::{EnvBatch, Scenario};
use learner::EXPORT_SEED;
use learner::config::SpeciesFitness;
use learner::{Mcaa, Metrics, TeamBalance};
use policies::TeamBundle;

use common::without_clock;

/// The exported bundle played through its own controller on the export episodes: mean team
/// fitness and fraction of POIs visited, by a path that shares nothing with the mainland's
/// scoring but the simulator.
fn replay(bundle: &TeamBundle, scenario: &Scenario, episodes: usize) -> (f64, f64) {
    let mut batch = EnvBatch::uniform(scenario, bundle.team(), episodes).unwrap();
    let mut controller = bundle.controller(&batch).unwrap();
    let seeds: Vec<u64> = (0..episodes as u64).map(|i| EXPORT_SEED + i).collect();
    run_episodes(&mut batch, &mut controller, &seeds, |_| {}).unwrap();
    let (mut f, mut v) = (0.0, 0.0);
    for e in 0..episodes {
        let sc = batch.episode_score(e);
        f += sc.team_fitness;
        v += sc.fraction_visited();
    }
    (f / episodes as f64, v / episodes as f64)
}

#[test]
fn the_loop_runs_and_the_mainland_improves_on_its_first_step() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let mut run = Mcaa::new(&scenario, cfg.clone(), 11, 2).unwrap();
    // The step's QD, redone on a copy of the islands through the island's own scheduler (on
    // the first step no island has partners yet): what the metrics must report of the archives.
    let mut islands = run.islands.clone();
    for island in &mut islands {
        island.qd_iterations(&scenario, &cfg, 1).unwrap();
    }
    let mut phases = Vec::new();
    let m = run.step(|p| phases.push(p)).unwrap();
    assert_eq!(
        phases.len(),
        5,
        "three islands, the mainland, refinement: {phases:?}"
    );
    assert!(
        m.last_generation_best > m.first_generation_best,
        "G generations must improve the best team: first {} last {}",
        m.first_generation_best,
        m.last_generation_best
    );
    assert_eq!([m.mu_rover, m.mu_drone, m.mu_comms], run.mu()[..]);
    let best_reward = |i: usize| {
        islands[i]
            .archive
            .entries
            .iter()
            .map(|e| e.reward)
            .fold(f64::MIN, f64::max)
    };
    let lambda = cfg.islands.lambda;
    assert_eq!(
        [m.archive_rover, m.archive_drone, m.archive_comms],
        [0, 1, 2].map(|i| islands[i].archive.len())
    );
    assert_eq!(
        [m.coverage_rover, m.coverage_drone],
        [0, 1].map(|i| islands[i].archive.coverage(lambda))
    );
    assert_eq!(
        [
            m.island_reward_rover,
            m.island_reward_drone,
            m.island_reward_comms
        ],
        [0, 1, 2].map(best_reward)
    );
    let (p, j) = (cfg.islands.population, cfg.islands.qd_iterations);
    assert!(
        (p..=p + j).contains(&m.archive_rover) && (p..=p + j).contains(&m.archive_comms),
        "comms search like the others: {m:?}"
    );
    assert_eq!(m.best_team_fitness, m.last_generation_best);
    // Random teams differ: the generation's mean lies strictly below its best.
    assert!(
        m.mean_team_fitness < m.best_team_fitness,
        "mean {} best {}",
        m.mean_team_fitness,
        m.best_team_fitness
    );
    // The step's best team, kept to partner the islands, is what the metrics describe.
    let partners = run.partners.as_ref().expect("the step's best team");
    assert_eq!(
        (partners.fitness, partners.visited),
        (m.best_team_fitness, m.pois_visited)
    );
    let bundle = run
        .best_bundle()
        .unwrap()
        .expect("a best team after one step");
    assert_eq!(bundle.meta.slots.len(), cfg.mainland.team_size);
    bundle.check_fits(&scenario).unwrap();
    // The bundle is the exported team: replayed on the export episodes it gives their figures.
    let (f, v) = replay(&bundle, &scenario, cfg.mainland.export_episodes);
    assert!(m.export_fitness > 0.0, "{m:?}");
    assert!(
        (f - m.export_fitness).abs() < 1e-9 * m.export_fitness
            && (v - m.export_visited).abs() < 1e-9,
        "replayed ({f}, {v}), metrics say ({}, {})",
        m.export_fitness,
        m.export_visited
    );
}

/// Eq. 3 as the step applies it: under "credit" species fitness the metrics hold everything
/// the update needs, so mu after the first step is one update from uniform on the reported
/// species fitness; and it has moved, so the check can tell the update from none.
#[test]
fn mu_takes_one_eq_3_step_on_the_reported_species_fitness() {
    let scenario = Scenario::load("loose").unwrap();
    let mut cfg = common::tiny();
    cfg.balance.species_fitness = SpeciesFitness::Credit;
    let mut run = Mcaa::new(&scenario, cfg.clone(), 11, 2).unwrap();
    let m = run.step(|_| {}).unwrap();
    let f = [
        m.species_fitness_rover,
        m.species_fitness_drone,
        m.species_fitness_comms,
    ];
    let mut want = TeamBalance::uniform(3);
    want.update(&f, cfg.balance.alpha, cfg.balance.nu);
    assert_eq!(run.balance, want);
    assert_eq!([m.mu_rover, m.mu_drone, m.mu_comms], want.mu()[..]);
    assert!(
        want.mu().iter().any(|&x| (x - 1.0 / 3.0).abs() > 1e-6),
        "mu moved: {f:?}"
    );
}

#[test]
fn a_seed_fixes_the_run_and_a_checkpoint_resumes_it_bit_for_bit() {
    let scenario = Scenario::load("loose").unwrap();
    let mut a = Mcaa::new(&scenario, common::tiny(), 2, 1).unwrap();
    let a1 = a.step(|_| {}).unwrap();
    let dir = std::env::temp_dir().join(format!("mcaa-learner-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.json");
    a.save_checkpoint(&path).unwrap();
    let a2 = a.step(|_| {}).unwrap();

    let mut b = Mcaa::new(&scenario, common::tiny(), 2, 1).unwrap();
    assert_eq!(
        without_clock(b.step(|_| {}).unwrap()),
        without_clock(a1.clone())
    );
    let mut resumed = Mcaa::load_checkpoint(&path).unwrap();
    assert_eq!(resumed.iteration, 1);
    assert_eq!(
        without_clock(resumed.step(|_| {}).unwrap()),
        without_clock(a2.clone())
    );
    assert_eq!(
        resumed.best_bundle().unwrap().unwrap().to_bytes(),
        a.best_bundle().unwrap().unwrap().to_bytes()
    );

    let mut other = Mcaa::new(&scenario, common::tiny(), 3, 2).unwrap();
    assert_ne!(
        without_clock(other.step(|_| {}).unwrap()).best_team_fitness,
        a1.best_team_fitness,
        "another seed, another run"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_damaged_checkpoint_is_refused_with_its_path() {
    let dir = std::env::temp_dir().join(format!("mcaa-learner-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.json");
    std::fs::write(&path, b"{\"scenario\": 3").unwrap();
    let e = Mcaa::load_checkpoint(&path).unwrap_err().to_string();
    assert!(
        e.contains("checkpoint.json") && e.contains("unreadable"),
        "{e}"
    );
    // A checkpoint of another format version is refused, not resumed under other rules.
    let scenario = Scenario::load("loose").unwrap();
    let mut old = Mcaa::new(&scenario, common::tiny(), 1, 1).unwrap();
    old.format_version = 1;
    old.save_checkpoint(&path).unwrap();
    let e = Mcaa::load_checkpoint(&path).unwrap_err().to_string();
    assert!(
        e.contains("checkpoint format 1") && e.contains("new run"),
        "{e}"
    );
    let e = Mcaa::load_checkpoint(&dir.join("missing.json"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.json"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A version-2 checkpoint predates `mainland.ranking` and ran under the mean ranking: it is
/// read with that ranking whatever the field says, and resumes as it started; a version-3 one
/// keeps the ranking it names.
#[test]
fn a_version_2_checkpoint_resumes_under_the_mean_ranking() {
    use learner::config::Ranking;
    let dir = std::env::temp_dir().join(format!("mcaa-learner-v2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.json");
    let scenario = Scenario::load("loose").unwrap();
    let mut cfg = common::tiny();
    cfg.mainland.ranking = Ranking::Paired;
    let mut old = Mcaa::new(&scenario, cfg.clone(), 1, 1).unwrap();
    old.format_version = 2;
    old.save_checkpoint(&path).unwrap();
    let run = Mcaa::load_checkpoint(&path).unwrap();
    assert_eq!(run.cfg.mainland.ranking, Ranking::Mean);
    assert_eq!(run.format_version, learner::CHECKPOINT_VERSION);
    Mcaa::new(&scenario, cfg, 1, 1)
        .unwrap()
        .save_checkpoint(&path)
        .unwrap();
    let current = Mcaa::load_checkpoint(&path).unwrap();
    assert_eq!(current.cfg.mainland.ranking, Ranking::Paired);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn staged_scenarios_switch_stage_every_stage_length_steps_and_hold_the_last() {
    let mut scenario = Scenario::load("adapt").unwrap();
    scenario.stage_length = 2;
    let mut run = Mcaa::new(&scenario, common::tiny(), 1, 1).unwrap();
    let stages: Vec<usize> = (0..8)
        .map(|i| {
            run.iteration = i;
            run.stage_index()
        })
        .collect();
    assert_eq!(stages, vec![0, 0, 1, 1, 2, 2, 2, 2]);
}

/// A new stage is a new problem: elites kept across a stage switch keep their policies but none
/// of the old stage's episodes (which outranked the new stage's teams for half a stage). Within
/// a stage they go on accumulating episodes, step after step.
#[test]
fn kept_elites_cross_a_stage_switch_without_their_old_episodes() {
    let cfg = common::tiny();
    // The most episodes a team can gather within one step: every generation's evaluation.
    let per_step = cfg.mainland.generations * cfg.mainland.eval_episodes;
    let most_after_two_steps = |scenario: &Scenario| {
        let mut run = Mcaa::new(scenario, common::tiny(), 3, 1).unwrap();
        run.step(|_| {}).unwrap();
        run.step(|_| {}).unwrap();
        assert!(!run.kept.is_empty());
        run.kept.iter().map(|k| k.score.episodes).max().unwrap()
    };
    let within = most_after_two_steps(&Scenario::load("loose").unwrap());
    assert!(
        within > per_step,
        "{within} episodes: elites carried nothing"
    );
    let mut adapt = Scenario::load("adapt").unwrap();
    adapt.stage_length = 1;
    let across = most_after_two_steps(&adapt);
    assert!(
        across <= per_step,
        "{across} episodes kept across the stage switch"
    );
}

/// Two ecological steps on 1, 2 and 3 threads: the same metrics, bundle and checkpoint; and
/// on 1 and 2 with every option beyond the defaults that the trials use (paired ranking, the
/// comms descriptor of place, common island seeds, slot-reading comms, responding comms, the
/// noise cap, the mean penalty, the stations' difference reward), whose exported comms read
/// their slots.
#[test]
fn a_run_is_the_same_on_any_number_of_threads() {
    use learner::config::{CommsDescriptor, EvalSeeds, Ranking};
    let scenario = Scenario::load("loose").unwrap();
    let run_with = |cfg: learner::TrainConfig, threads| {
        let mut r = Mcaa::new(&scenario, cfg, 5, threads).unwrap();
        let ms: Vec<Metrics> = (0..2)
            .map(|_| without_clock(r.step(|_| {}).unwrap()))
            .collect();
        r.elapsed = 0.0;
        r.history.clear();
        let state = serde_json::to_string(&r).unwrap();
        (ms, r.best_bundle().unwrap().unwrap().to_bytes(), state)
    };
    let run = |threads| run_with(common::tiny(), threads);
    let one = run(1);
    let two = run(2);
    assert_eq!(one.0, two.0, "metrics");
    assert!(one.1 == two.1, "bundles differ");
    assert!(one.2 == two.2, "checkpoints differ");
    let three = run(3);
    assert!(one.2 == three.2, "checkpoints differ at 3 threads");
    let mut options = common::tiny();
    options.mainland.ranking = Ranking::Paired;
    options.islands.comms_descriptor = CommsDescriptor::Place;
    options.islands.eval_seeds = EvalSeeds::Common;
    options.ppo.slot_input = vec![env_sim::Species::Comms];
    options.ppo.slot_encoding = policies::SlotEncoding::Cell;
    options.ppo.memory = policies::MemoryFeature::ALL.to_vec();
    options.ppo.critic_time = !options.ppo.critic_time;
    options.ppo.backend = policies::Backend::Candle;
    options.islands.respond = vec![env_sim::Species::Comms];
    options.ppo.max_log_std = Some(-1.0);
    options.ppo.mean_penalty = 0.1;
    options.ppo.reward = env_sim::RewardKind::Difference;
    let (a, b) = (run_with(options.clone(), 1), run_with(options, 2));
    assert_eq!(a.0, b.0, "metrics with the options");
    assert!(
        a.1 == b.1 && a.2 == b.2,
        "bundles or checkpoints differ with the options"
    );
    assert!(a.2 != one.2, "the options change the run");
    let bundle = TeamBundle::from_bytes(&a.1).unwrap();
    for p in &bundle.policies {
        assert_eq!(p.spec.slot_input, p.spec.species == env_sim::Species::Comms);
        assert_eq!(p.spec.slot_cell, Some([50.0, 50.0]));
        assert_eq!(p.spec.memory.features, policies::MemoryFeature::ALL);
    }
}

/// f32 values JSON makes hard: shortest forms that are not exact, the extremes, subnormals (the
/// smallest, the largest, 1e-38), signed zeros, neighbours of 1, 2^24 and the next float.
const AWKWARD_F32: [f32; 15] = [
    0.1,
    -0.1,
    1.0 / 3.0,
    1e-38,
    f32::MIN_POSITIVE,
    1.0 + f32::EPSILON,
    1.0 - f32::EPSILON / 2.0,
    f32::MAX,
    f32::MIN,
    -0.0,
    0.0,
    16_777_216.0,
    16_777_218.0,
    // The smallest and the largest subnormal.
    f32::from_bits(1),
    f32::from_bits(0x007f_ffff),
];

/// The same for f64, with values whose shortest forms are known to trip fast float parsers
/// (1e23, the neighbourhood of the smallest normal), 2^53 and the next float.
const AWKWARD_F64: [f64; 15] = [
    0.1,
    0.1 + 0.2,
    1.0 / 3.0,
    1e23,
    2.225_073_858_507_201e-308,
    f64::MIN_POSITIVE,
    f64::MAX,
    f64::MIN,
    -0.0,
    9_007_199_254_740_992.0,
    9_007_199_254_740_994.0,
    1.0 + f64::EPSILON,
    f64::from_bits(1),
    f64::from_bits(0x000f_ffff_ffff_ffff),
    123_456_789.123_456_79,
];

/// Bit patterns from SplitMix64: finite floats of every exponent and mantissa.
fn random_bits(seed: u64) -> impl Iterator<Item = u64> {
    let mut x = seed;
    std::iter::repeat_with(move || {
        x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = x;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    })
}

/// Every actor weight of every archived policy, in order.
fn weights(run: &mut Mcaa) -> impl Iterator<Item = &mut f32> {
    run.islands.iter_mut().flat_map(|i| {
        i.archive
            .entries
            .iter_mut()
            .flat_map(|e| e.policy.actor.params_mut())
    })
}

/// The f64 fields of a metrics row, in declaration order.
fn floats_of(m: &Metrics) -> Vec<f64> {
    let serde_json::Value::Object(map) = serde_json::to_value(m).unwrap() else {
        unreachable!()
    };
    map.values()
        .filter(|v| v.is_f64())
        .map(|v| v.as_f64().unwrap())
        .collect()
}

/// A metrics row whose f64 fields take the next values of `xs`.
fn with_floats(m: &Metrics, xs: &mut impl Iterator<Item = f64>) -> Metrics {
    let mut v = serde_json::to_value(m).unwrap();
    for field in v.as_object_mut().unwrap().values_mut() {
        if field.is_f64() {
            *field = serde_json::json!(xs.next().unwrap());
        }
    }
    serde_json::from_value(v).unwrap()
}

/// A resumed run continues bit for bit only if every float of the checkpoint comes back with
/// its own bits. Policy weights (f32) and metrics (f64) are set to awkward values and to
/// thousands of random finite bit patterns; saved, loaded and saved again, the file is the same
/// bytes and every value the same bits (-0.0 stays -0.0).
#[test]
fn every_float_of_a_checkpoint_survives_bit_for_bit() {
    let scenario = Scenario::load("loose").unwrap();
    let mut run = Mcaa::new(&scenario, common::tiny(), 4, 1).unwrap();
    let row = run.step(|_| {}).unwrap();
    let f32s: Vec<f32> = AWKWARD_F32
        .into_iter()
        .chain(
            random_bits(1)
                .map(|b| f32::from_bits(b as u32))
                .filter(|x| x.is_finite()),
        )
        .take(weights(&mut run).count())
        .collect();
    assert!(f32s.len() > 5000, "{} weights", f32s.len());
    for (w, &x) in weights(&mut run).zip(&f32s) {
        *w = x;
    }
    let mut f64s = AWKWARD_F64
        .into_iter()
        .chain(random_bits(2).map(f64::from_bits).filter(|x| x.is_finite()));
    let rows: Vec<Metrics> = (0..400).map(|_| with_floats(&row, &mut f64s)).collect();
    run.history.extend(rows.iter().cloned());
    run.elapsed = 1e-300;

    let dir = std::env::temp_dir().join(format!("mcaa-learner-floats-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (first, second) = (dir.join("a.json"), dir.join("b.json"));
    run.save_checkpoint(&first).unwrap();
    let mut back = Mcaa::load_checkpoint(&first).unwrap();
    back.save_checkpoint(&second).unwrap();
    assert!(
        std::fs::read(&first).unwrap() == std::fs::read(&second).unwrap(),
        "saved again, the checkpoint changed"
    );
    let bits32 = |xs: &mut dyn Iterator<Item = f32>| xs.map(f32::to_bits).collect::<Vec<_>>();
    assert_eq!(
        bits32(&mut weights(&mut back).map(|w| *w)),
        bits32(&mut f32s.iter().copied())
    );
    let bits64 = |ms: &[Metrics]| {
        ms.iter()
            .flat_map(floats_of)
            .map(f64::to_bits)
            .collect::<Vec<_>>()
    };
    let loaded = &back.history[back.history.len() - rows.len()..];
    assert!(bits64(&rows).len() > 5000);
    assert_eq!(bits64(loaded), bits64(&rows));
    assert_eq!(back.elapsed.to_bits(), 1e-300f64.to_bits());
    std::fs::remove_dir_all(&dir).ok();
}

/// JSON has no NaN or infinity (serde_json writes `null`, which reads back as no float): a
/// state holding one is refused before anything is written, and the last good checkpoint
/// stays as it was.
#[test]
fn a_state_with_a_nan_or_an_infinity_is_refused_and_the_last_checkpoint_kept() {
    let scenario = Scenario::load("loose").unwrap();
    let run = Mcaa::new(&scenario, common::tiny(), 4, 1).unwrap();
    let dir = std::env::temp_dir().join(format!("mcaa-learner-nan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.json");
    run.save_checkpoint(&path).unwrap();
    let good = std::fs::read(&path).unwrap();
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut broken = run.clone();
        *weights(&mut broken).nth(7).unwrap() = bad;
        let e = broken.save_checkpoint(&path).unwrap_err().to_string();
        assert!(
            e.contains("checkpoint.json") && e.contains("NaN or infinite"),
            "{bad}: {e}"
        );
    }
    let mut broken = run.clone();
    broken.elapsed = f64::NAN;
    assert!(broken.save_checkpoint(&path).is_err());
    assert!(
        std::fs::read(&path).unwrap() == good,
        "the good checkpoint changed"
    );
    assert!(
        !path.with_extension("json.tmp").exists(),
        "nothing was written"
    );
    Mcaa::load_checkpoint(&path).unwrap();
    std::fs::remove_dir_all(&dir).ok();
}

/// The step's work sent through bytes, as a remote executor sends it: the same run bit for bit
/// as on threads, with the options on too; another version's context is refused by name.
#[test]
fn a_run_whose_work_goes_through_bytes_equals_the_threaded_run() {
    use learner::{OverTheWire, Threads, WorkContext, WorkError};
    let scenario = Scenario::load("loose").unwrap();
    let run_on = |cfg: learner::TrainConfig, exec: &dyn learner::Executor| {
        let mut r = Mcaa::new(&scenario, cfg, 9, 2).unwrap();
        for _ in 0..2 {
            r.step_on(exec, |_| {}).unwrap();
        }
        serde_json::to_string(&r.learned_state()).unwrap()
    };
    let threads = run_on(common::tiny(), &Threads(2));
    assert!(
        threads == run_on(common::tiny(), &OverTheWire(1)),
        "1 worker differs"
    );
    assert!(
        threads == run_on(common::tiny(), &OverTheWire(3)),
        "3 workers differ"
    );
    let mut options = common::tiny();
    options.islands.partners = true;
    options.ppo.memory = policies::MemoryFeature::ALL.to_vec();
    assert!(
        run_on(options.clone(), &Threads(1)) == run_on(options, &OverTheWire(2)),
        "with partners and memory"
    );

    let mut ctx = WorkContext::new(&scenario, &common::tiny());
    ctx.version = "0.0.1+work0".into();
    match WorkContext::from_bytes(&ctx.to_bytes()) {
        Err(e @ WorkError::Version { .. }) => assert!(e.to_string().contains("0.0.1+work0"), "{e}"),
        other => panic!("another version's work was taken: {other:?}"),
    }
}

/// `mainland.export_land`: the run trains the same step for step (every metric but the export's
/// equal, to the bit), and exports the same networks with its rovers landing their moves; its
/// export score is the landed bundle's own, replayed through the bundle's controller.
#[test]
fn export_land_trains_the_same_and_exports_landing_rovers() {
    let scenario = Scenario::load("loose").unwrap();
    let run = |export_land| {
        let mut cfg = common::tiny();
        cfg.mainland.export_land = export_land;
        let mut r = Mcaa::new(&scenario, cfg, 5, 2).unwrap();
        let ms: Vec<Metrics> = (0..2)
            .map(|_| without_clock(r.step(|_| {}).unwrap()))
            .collect();
        (ms, r.best_bundle().unwrap().unwrap())
    };
    let (plain, plain_bundle) = run(false);
    let (landed, landed_bundle) = run(true);
    let export_blind = |m: &Metrics| {
        let mut m = m.clone();
        m.export_fitness = 0.0;
        m.export_visited = 0.0;
        m
    };
    for (a, b) in plain.iter().zip(&landed) {
        assert_eq!(export_blind(a), export_blind(b), "step {}", a.iteration);
    }
    let last = landed.last().unwrap();
    assert_ne!(last.export_fitness, plain.last().unwrap().export_fitness);
    let (f, v) = replay(&landed_bundle, &scenario, 64);
    assert!(
        (f - last.export_fitness).abs() < 1e-9 * f && (v - last.export_visited).abs() < 1e-9,
        "replayed ({f}, {v}), metrics say ({}, {})",
        last.export_fitness,
        last.export_visited
    );
    let land = policies::MemoryFeature::Land;
    for p in &landed_bundle.policies {
        let rover = p.spec.species == env_sim::Species::Rover;
        assert_eq!(p.spec.memory.reads(land), rover, "{}", p.spec.species);
    }
    assert!(
        plain_bundle
            .policies
            .iter()
            .all(|p| !p.spec.memory.reads(land))
    );
}
