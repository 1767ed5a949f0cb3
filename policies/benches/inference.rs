//! Inference agent-steps per second per species (a whole mainland generation: 32 teams of
//! loose's default 10 rovers, 6 drones, 4 comms), the fast f32 path against candle's forward on
//! the same rows, the mainland's kernels against each other, and PPO samples per second.
//!
//! `cargo bench -p policies --bench inference` (`-- mainland` for the kernels alone, `-- ppo`
//! for PPO: its fused passes against candle's autograd, then samples per second)

use candle_core::{Device, Tensor};
use criterion::{Criterion, Throughput, criterion_group};
use env_sim::scripted::{GreedyTeam, TeamPolicy};
use env_sim::{EnvBatch, Scenario, Species};
use policies::TrainableMlp;
use policies::{DEFAULT_HIDDEN, PolicySpec};
use policies::{Noise, Policy, PpoConfig, PpoTrainer, Scratch, TeamController};

const TEAMS: usize = 32;

/// Observations of a generation, ten steps into a greedy episode (realistic sparsity).
fn generation_obs(scenario: &Scenario) -> (EnvBatch, env_sim::StepOutput) {
    let mut batch = EnvBatch::uniform(scenario, scenario.team, TEAMS).unwrap();
    let mut out = batch.new_output();
    let mut act = batch.new_actions();
    let seeds: Vec<u64> = (0..TEAMS as u64).collect();
    batch.reset(&seeds, &mut out).unwrap();
    let mut greedy = GreedyTeam::new(scenario);
    greedy.reset(&batch);
    for _ in 0..10 {
        greedy.act(&batch, &out, &mut act);
        batch.step(&act, &mut out);
    }
    (batch, out)
}

fn inference(c: &mut Criterion) {
    let scenario = Scenario::load("loose").unwrap();
    let (batch, out) = generation_obs(&scenario);
    let mut noise = Noise::new(1);
    let mut group = c.benchmark_group("inference");
    for s in Species::ALL {
        let p = Policy::new(
            PolicySpec::for_scenario(&scenario, s, &DEFAULT_HIDDEN),
            &mut noise,
        );
        let rows = batch.agent_count(s);
        let obs = out.obs[s].clone();
        let mut actions = vec![0.0f32; rows * 3];
        let mut scratch = Scratch::default();
        group.throughput(Throughput::Elements(rows as u64));
        group.bench_function(format!("{s}/fast/{rows}rows"), |b| {
            b.iter(|| {
                p.act_batch(&obs, &mut actions, &mut scratch);
                std::hint::black_box(actions[0])
            })
        });
        let net = TrainableMlp::from_mlp(&p.actor, &Device::Cpu).unwrap();
        let dim = p.spec.obs_dim;
        group.bench_function(format!("{s}/candle/{rows}rows"), |b| {
            b.iter(|| {
                let x: Vec<f32> = obs.iter().map(|v| v.ln_1p()).collect();
                let t = Tensor::from_slice(&x, (rows, dim), &Device::Cpu).unwrap();
                let y = net
                    .forward(&t)
                    .unwrap()
                    .flatten_all()
                    .unwrap()
                    .to_vec1::<f32>()
                    .unwrap();
                let mut a = [0.0f32; 3];
                for u in y.chunks(3) {
                    p.squash(u, &mut a);
                }
                std::hint::black_box(a[0])
            })
        });
    }
    group.finish();
}

/// A mainland generation as the mainland runs it: 16 policies per species shared among the rows
/// (each team draws its slots from the islands).
struct Generation {
    batch: EnvBatch,
    out: env_sim::StepOutput,
    policies: Vec<Policy>,
    assignment: env_sim::PerSpecies<Vec<usize>>,
}

impl Generation {
    fn new() -> Generation {
        let scenario = Scenario::load("loose").unwrap();
        let (batch, out) = generation_obs(&scenario);
        let mut noise = Noise::new(2);
        let policies: Vec<Policy> = Species::ALL
            .iter()
            .flat_map(|&s| {
                let spec = PolicySpec::for_scenario(&scenario, s, &DEFAULT_HIDDEN)
                    .with_features(policies::Features::Log1pSensors);
                (0..16).map(move |_| spec.clone()).collect::<Vec<_>>()
            })
            .map(|spec| Policy::new(spec, &mut noise))
            .collect();
        let assignment = env_sim::PerSpecies::from_fn(|s| {
            (0..batch.agent_count(s))
                .map(|_| s.index() * 16 + noise.below(16))
                .collect::<Vec<usize>>()
        });
        Generation {
            batch,
            out,
            policies,
            assignment,
        }
    }

    fn rows(&self) -> usize {
        Species::ALL
            .iter()
            .map(|&s| self.batch.agent_count(s))
            .sum()
    }

    /// Every row's action by the first kernel, as the mainland first ran it: one row at a time,
    /// mul then add, libm's log1p and, in the squash, libm's tanh.
    fn first_kernel(&self, scratch: &mut Scratch, actions: &mut env_sim::PerSpecies<Vec<f32>>) {
        for s in Species::ALL {
            let dim = self.batch.obs_dim(s);
            for (r, &p) in self.assignment[s].iter().enumerate() {
                let pol = &self.policies[p];
                let mut u = [0.0f32; 3];
                pol.actor.forward_row_axpy(
                    &self.out.obs[s][r * dim..(r + 1) * dim],
                    pol.spec.input_map(),
                    scratch,
                    &mut u,
                );
                for (c, a) in actions[s][r * 3..(r + 1) * 3].iter_mut().enumerate() {
                    let (lo, hi) = (pol.spec.low[c], pol.spec.high[c]);
                    *a = lo + (hi - lo) * 0.5 * (u[c].tanh() + 1.0);
                }
            }
        }
    }

    fn controller(&self) -> TeamController {
        TeamController::new(self.policies.clone(), self.assignment.clone())
    }
}

/// The first one-row kernel against rows grouped by policy through the blocked kernel
/// (`TeamController`), each timed alone.
fn mainland_rows(c: &mut Criterion) {
    let g = Generation::new();
    let rows = g.rows();
    let mut group = c.benchmark_group("mainland");
    group.throughput(Throughput::Elements(rows as u64));
    let mut actions = g.batch.new_actions();
    group.bench_function(format!("axpy-per-row/{rows}rows"), |b| {
        let mut scratch = Scratch::default();
        b.iter(|| {
            g.first_kernel(&mut scratch, &mut actions);
            std::hint::black_box(actions[Species::Rover][0])
        })
    });
    let mut controller = g.controller();
    group.bench_function(format!("blocked-by-policy/{rows}rows"), |b| {
        b.iter(|| {
            controller.act(&g.batch, &g.out, &mut actions);
            std::hint::black_box(actions[Species::Rover][0])
        })
    });
    group.finish();
}

/// The mainland kernels' ratio measured interleaved: rounds of the one-row kernel and of the
/// blocked one taken turn about, so that a machine whose speed drifts (a shared host) slows
/// both alike; the median and quartiles of the per-round ratios.
fn mainland_ratio() {
    let g = Generation::new();
    let rows = g.rows();
    let mut actions = g.batch.new_actions();
    let mut scratch = Scratch::default();
    let mut controller = g.controller();
    let time = |f: &mut dyn FnMut()| {
        let start = std::time::Instant::now();
        for _ in 0..4 {
            f();
        }
        start.elapsed().as_secs_f64() / 4.0
    };
    let (mut ratios, mut old_rate, mut new_rate) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..400 {
        let a = time(&mut || g.first_kernel(&mut scratch, &mut actions));
        let b = time(&mut || controller.act(&g.batch, &g.out, &mut actions));
        ratios.push(a / b);
        old_rate.push(rows as f64 / a);
        new_rate.push(rows as f64 / b);
    }
    let quartiles = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        (v[n / 4], v[n / 2], v[3 * n / 4])
    };
    let (r1, r2, r3) = quartiles(&mut ratios);
    let (_, o, _) = quartiles(&mut old_rate);
    let (_, n, _) = quartiles(&mut new_rate);
    println!(
        "mainland/ratio: blocked kernel against the first one-row kernel, {rows} rows, 400 \
         interleaved rounds: median {r2:.2}x (quartiles {r1:.2}x to {r3:.2}x); median rates \
         {:.3} M and {:.3} M rows/s",
        o / 1e6,
        n / 1e6
    );
}

fn ppo(c: &mut Criterion) {
    let scenario = Scenario::load("loose").unwrap();
    let mut group = c.benchmark_group("ppo");
    group.sample_size(10);
    for s in [Species::Rover, Species::Drone] {
        let cfg = PpoConfig::default();
        let mut trainer = PpoTrainer::new(&scenario, s, cfg.clone(), 1).unwrap();
        let rows = policies::island_team(&scenario, s).total() * cfg.envs;
        // Agent-steps rolled out per update; inactive agents' steps yield no sample, so this
        // slightly overstates samples when energy runs out.
        group.throughput(Throughput::Elements(
            (rows * scenario.steps as usize) as u64,
        ));
        group.bench_function(format!("{s}/update"), |b| {
            b.iter(|| trainer.update().unwrap().samples)
        });
        // Where an update goes: the share of the optimisation (forward, backward, Adam over 4
        // epochs of minibatches) against the rollout.
        let (mut roll, mut opt) = (0.0, 0.0);
        for _ in 0..5 {
            let st = trainer.update().unwrap();
            roll += st.rollout_seconds;
            opt += st.optimise_seconds;
        }
        println!(
            "ppo/{s}: rollout {:.1} ms, optimisation {:.1} ms per update ({:.0} % optimisation)",
            roll / 5.0 * 1e3,
            opt / 5.0 * 1e3,
            100.0 * opt / (roll + opt)
        );
    }
    group.finish();
}

/// PPO's optimisation time by gradient source, interleaved as above: a fused and a candle
/// trainer from the same seed, one update each in turn, the median ratio of their
/// optimisation times (the rollouts are the same code in both).
fn ppo_ratio() {
    use policies::Backend;
    let scenario = Scenario::load("loose").unwrap();
    for s in [Species::Rover, Species::Drone, Species::Comms] {
        let trainer = |backend| {
            let cfg = PpoConfig {
                backend,
                ..PpoConfig::default()
            };
            PpoTrainer::new(&scenario, s, cfg, 1).unwrap()
        };
        let (mut fused, mut candle) = (trainer(Backend::Fused), trainer(Backend::Candle));
        let (mut ratios, mut f_ms, mut c_ms) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..12 {
            let c = candle.update().unwrap().optimise_seconds;
            let f = fused.update().unwrap().optimise_seconds;
            ratios.push(c / f);
            f_ms.push(f * 1e3);
            c_ms.push(c * 1e3);
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        println!(
            "ppo/ratio/{s}: candle's autograd against the fused passes, optimisation of one \
             update, 12 interleaved rounds: median {:.2}x ({:.1} ms against {:.1} ms)",
            median(&mut ratios),
            median(&mut c_ms),
            median(&mut f_ms)
        );
    }
}

criterion_group!(benches, inference, mainland_rows, ppo);

fn main() {
    // One thread, as the `mcaa` binary runs candle (see its main).
    // SAFETY: set before any thread starts.
    unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    if filters.is_empty()
        || filters
            .iter()
            .any(|f| "mainland/ratio".contains(f.as_str()))
    {
        mainland_ratio();
    }
    if filters.is_empty() || filters.iter().any(|f| "ppo/ratio".contains(f.as_str())) {
        ppo_ratio();
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
