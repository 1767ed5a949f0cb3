//! The whole loop on a tiny budget: it runs, the mainland improves the best team within the first
//! ecological step, it is deterministic, and a checkpoint resumes it exactly.

mod common;

use env_sim::Scenario;
use learner::{Mcaa, Metrics};

fn without_clock(mut m: Metrics) -> Metrics {
    m.island_seconds = 0.0;
    m.mainland_seconds = 0.0;
    m.refine_seconds = 0.0;
    m.pca_seconds = 0.0;
    m.step_seconds = 0.0;
    m.seconds = 0.0;
    m
}

#[test]
fn the_loop_runs_and_the_mainland_improves_on_its_first_step() {
    let scenario = Scenario::load("loose").unwrap();
    let mut run = Mcaa::new(&scenario, common::tiny(), 11, 2).unwrap();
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
    assert!((m.mu_rover + m.mu_drone + m.mu_comms - 1.0).abs() < 1e-12);
    let c = common::tiny();
    let (p, j) = (c.islands.population, c.islands.qd_iterations);
    assert!(
        (p..=p + j).contains(&m.archive_rover) && (p..=p + j).contains(&m.archive_drone),
        "{m:?}"
    );
    assert!(
        (p..=p + j).contains(&m.archive_comms),
        "comms search like the others"
    );
    assert!(m.coverage_rover >= 1 && m.coverage_rover <= m.archive_rover);
    assert!(m.pois_visited > 0.0 && m.pois_visited <= 1.0);
    assert_eq!(m.best_team_fitness, m.last_generation_best);
    assert!(m.export_fitness > 0.0 && m.export_visited > 0.0);
    let bundle = run
        .best_bundle()
        .unwrap()
        .expect("a best team after one step");
    let cfg = common::tiny();
    assert_eq!(bundle.meta.slots.len(), cfg.mainland.team_size);
    bundle.check_fits(&scenario).unwrap();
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

/// Two ecological steps on 1, 2 and 3 threads: the same metrics, bundle and checkpoint.
#[test]
fn a_run_is_the_same_on_any_number_of_threads() {
    let scenario = Scenario::load("loose").unwrap();
    let run = |threads| {
        let mut r = Mcaa::new(&scenario, common::tiny(), 5, threads).unwrap();
        let ms: Vec<Metrics> = (0..2)
            .map(|_| without_clock(r.step(|_| {}).unwrap()))
            .collect();
        r.elapsed = 0.0;
        r.history.clear();
        let state = serde_json::to_string(&r).unwrap();
        (ms, r.best_bundle().unwrap().unwrap().to_bytes(), state)
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.0, two.0, "metrics");
    assert!(one.1 == two.1, "bundles differ");
    assert!(one.2 == two.2, "checkpoints differ");
    let three = run(3);
    assert!(one.2 == three.2, "checkpoints differ at 3 threads");
}
