//! Agent-steps per second on one core: random actions, observations and scoring included.
//!
//! `cargo bench -p env_sim --bench step`; the figure is elements (agent-steps) per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use env_sim::EpisodeRng;
use env_sim::{EnvBatch, Scenario, Species};

/// Episodes stepped together, as the learner's rollouts do.
const EPISODES: usize = 32;

fn bench_scenario(c: &mut Criterion, name: &str) {
    let scenario = Scenario::load(name).unwrap().stage(0).unwrap();
    let team = if name == "loose" {
        // A mainland team of 20: every species present.
        env_sim::TeamSpec::new(10, 6, 4)
    } else {
        scenario.team
    };
    let mut batch = EnvBatch::uniform(&scenario, team, EPISODES).unwrap();
    let mut out = batch.new_output();
    let mut actions = batch.new_actions();
    let mut rng = EpisodeRng::new(42);
    let seeds: Vec<u64> = (0..EPISODES as u64).collect();
    let agents = team.total() * EPISODES;
    let mut group = c.benchmark_group("env_step");
    group.throughput(Throughput::Elements(
        (agents as u64) * scenario.steps as u64,
    ));
    group.bench_function(format!("{name}/{}x{}agents", EPISODES, team.total()), |b| {
        b.iter(|| {
            batch.reset(&seeds, &mut out).unwrap();
            while !batch.is_done() {
                for s in Species::ALL {
                    let (lo, hi) = (s.action_low(), s.action_high());
                    for (i, a) in actions[s].iter_mut().enumerate() {
                        *a = rng.uniform(lo[i % 3], hi[i % 3]);
                    }
                }
                batch.step(&actions, &mut out);
            }
            std::hint::black_box(batch.episode_score(0).team_fitness)
        })
    });
    group.finish();
}

fn benches(c: &mut Criterion) {
    bench_scenario(c, "classic");
    bench_scenario(c, "loose");
}

criterion_group!(env, benches);
criterion_main!(env);
