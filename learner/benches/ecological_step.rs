//! Wall time of one ecological step with the spec's default config, and where it goes.
//!
//! `cargo bench -p learner --bench ecological_step [-- SCENARIO STEPS]` (default: loose 3). The
//! same steps on 1 thread and on every available core, whose results are identical: the ratio of
//! their times is what the threads buy.

use env_sim::Scenario;
use learner::Pca;
use learner::{Mcaa, TrainConfig};
use std::time::Instant;

fn main() {
    // SAFETY: set before any thread starts.
    unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
    // `cargo test --all-targets` runs bench binaries without `--bench`: nothing to measure then.
    if !std::env::args().any(|a| a == "--bench") {
        println!("ecological_step: run with `cargo bench -p learner --bench ecological_step`");
        return;
    }
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let name = args.first().map(String::as_str).unwrap_or("loose");
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3);
    let scenario = Scenario::load(name).expect("a scenario");
    let cfg = TrainConfig::default();

    let cores = learner::available_threads();
    let mut per_threads = Vec::new();
    let mut thread_counts = vec![1];
    if cores > 1 {
        thread_counts.push(cores);
    }
    let mut mainland = 0.0;
    for &threads in &thread_counts {
        let t = Instant::now();
        let mut run = Mcaa::new(&scenario, cfg.clone(), 1, threads).unwrap();
        let setup = t.elapsed().as_secs_f64();
        let rows = (0..steps)
            .map(|_| run.step(|_| {}).unwrap())
            .collect::<Vec<_>>();
        let mean = |f: &dyn Fn(&learner::Metrics) -> f64| {
            rows.iter().map(f).sum::<f64>() / rows.len() as f64
        };
        let islands = mean(&|m| m.island_seconds);
        mainland = mean(&|m| m.mainland_seconds);
        let refine = mean(&|m| m.refine_seconds - m.pca_seconds);
        let pca = mean(&|m| m.pca_seconds);
        let total = mean(&|m| m.step_seconds);
        let other = total - islands - mainland - refine - pca;
        println!(
            "ecological step on `{name}`, default config, {threads} thread(s), mean of {steps} steps (setup {setup:.2} s):"
        );
        println!("  {:<40} {:>8} {:>7}", "phase", "seconds", "share");
        for (what, s) in [
            ("islands (QD: mutate, PPO, rollouts)", islands),
            ("mainland (G generations of |T| teams)", mainland),
            ("refinement rollouts", refine),
            ("PCA refit and re-projection", pca),
            ("validation and export scoring", other),
            ("total", total),
        ] {
            println!("  {what:<40} {s:>8.3} {:>6.1}%", 100.0 * s / total);
        }
        per_threads.push((threads, total, rows.last().unwrap().validation_fitness));
    }
    if let [(1, one, v1), (n, many, vn)] = per_threads[..] {
        println!(
            "  {n} threads: {:.2}x the speed of 1 thread (same results: held-out {v1:.3} and {vn:.3})",
            one / many
        );
    }
    let m = &cfg.mainland;
    let agent_steps =
        (m.teams * m.eval_episodes * m.generations * m.team_size) as f64 * scenario.steps as f64;
    println!(
        "  mainland: {:.2}M agent-steps/s (policy inference, simulation and scoring)",
        agent_steps / mainland / 1e6
    );

    // The PCA alone, on an island's worth of descriptors.
    let d = scenario.steps as usize * learner::FEATURES;
    let rows: Vec<Vec<f32>> = (0..cfg.islands.population)
        .map(|i| {
            (0..d)
                .map(|j| ((i * 31 + j * 7) % 13) as f32 / 13.0)
                .collect()
        })
        .collect();
    let n = 200;
    let t = Instant::now();
    for _ in 0..n {
        std::hint::black_box(Pca::fit(
            std::hint::black_box(&rows),
            cfg.islands.pca_components,
        ));
    }
    println!(
        "  PCA fit of {} x {d} descriptors: {:.3} ms",
        rows.len(),
        t.elapsed().as_secs_f64() / n as f64 * 1e3
    );
}
