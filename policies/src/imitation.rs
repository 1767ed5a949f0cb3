//! Behaviour cloning (beyond the paper): a scripted team's play recorded as a policy's own
//! inputs, and the supervised fit of the policy's actor onto it. The learner's
//! `islands.start = "greedy"` starts its islands from clones of the `greedy` script.
//!
//! A demonstration row is what the learner's network would read in the teacher's place: the
//! agent's observation, its slot input and its memory, the memory recording the teacher's
//! actions as an agent's own memory records the actions it sends. So a clone reads nothing the
//! policy could not read when it plays (the script's team plan is in it only as far as the
//! slot input and memory carry it). The target is the teacher's action clamped into the
//! policy's ranges; the fit lowers the squared error of the squashed mean (what a frozen policy
//! plays) against it, in the squash's [-1, 1] units, so that every action component weighs the
//! same whatever its range.
//!
//! Both halves are pure functions of their inputs (the rows in play order, minibatches in the
//! order `noise` shuffles them, every sum in a fixed order), as PPO's updates are.

use crate::Error;
use crate::backprop::{self, Adam, MlpGrad, Tape};
use crate::memory::AgentMemory;
use crate::noise::Noise;
use crate::policy::{Policy, PolicySpec, SlotIndex};
use env_sim::scripted::TeamPolicy;
use env_sim::{ACTION_DIM, EnvBatch, Scenario, Species, TeamSpec};

/// Targets are kept this far inside the squash's open range, where its inverse is finite: a
/// script's move at its bound (2 on an axis) is a mean of about 3 before the squash, not an
/// infinite one.
const TARGET_LIMIT: f32 = 0.995;

/// One species' rows of a scripted team's play, as a policy of `spec` reads them.
#[derive(Clone, Debug, PartialEq)]
pub struct Demonstrations {
    pub spec: PolicySpec,
    /// Network inputs (after the feature map), row after row, [`PolicySpec::input_dim`] wide.
    inputs: Vec<f32>,
    /// The teacher's actions in the squash's units, row after row, `act_dim` wide.
    targets: Vec<f32>,
}

impl Demonstrations {
    /// Plays one episode of each of `teams` (seeds `seed`, `seed + 1`, ...) with `teacher` and
    /// keeps a row for every active agent of `spec`'s species on every state but the last.
    pub fn record(
        scenario: &Scenario,
        spec: &PolicySpec,
        teacher: &mut dyn TeamPolicy,
        teams: &[TeamSpec],
        seed: u64,
    ) -> Result<Demonstrations, Error> {
        Self::record_driven(scenario, spec, teacher, None, teams, seed)
    }

    /// [`Demonstrations::record`] with `spec`'s species driven by `student` (its deterministic
    /// actions, recorded in its own memory as it plays them) where one is given, the teacher's
    /// actions on those states kept as the targets: DAgger's step (Ross et al., 2011), which
    /// labels the states the clone itself reaches, where plain cloning sees only the teacher's.
    pub fn record_driven(
        scenario: &Scenario,
        spec: &PolicySpec,
        teacher: &mut dyn TeamPolicy,
        student: Option<&Policy>,
        teams: &[TeamSpec],
        seed: u64,
    ) -> Result<Demonstrations, Error> {
        let s = spec.species;
        let mut batch = EnvBatch::new(scenario, teams.to_vec())?;
        let seeds: Vec<u64> = (0..teams.len() as u64).map(|k| seed + k).collect();
        let mut out = batch.new_output();
        let mut actions = batch.new_actions();
        batch.reset(&seeds, &mut out)?;
        teacher.reset(&batch);
        let rows = batch.agent_count(s);
        let dim = batch.obs_dim(s);
        let map = spec.input_map();
        let mut memory = vec![AgentMemory::default(); rows];
        let mut demos = Demonstrations {
            spec: spec.clone(),
            inputs: Vec::new(),
            targets: Vec::new(),
        };
        let mut input = Vec::with_capacity(spec.input_dim());
        let mut scratch = crate::mlp::Scratch::default();
        while !batch.is_done() {
            teacher.act(&batch, &out, &mut actions);
            for row in (0..rows).filter(|&r| batch.agents(s).active[r]) {
                let obs = &out.obs[s][row * dim..(row + 1) * dim];
                input.clear();
                let slot = SlotIndex::of_row(&batch, s, row);
                spec.push_input(obs, slot, batch.t(), &mut memory[row], &mut input);
                map.extend(&mut demos.inputs, &input);
                // What the simulator would take of it: the action clamped into its ranges.
                let mut action = [0.0f32; ACTION_DIM];
                let taught = &mut actions[s][row * ACTION_DIM..(row + 1) * ACTION_DIM];
                for c in 0..spec.act_dim {
                    let (lo, hi) = (spec.low[c], spec.high[c]);
                    action[c] = taught[c].clamp(lo, hi);
                    let t = 2.0 * (action[c] - lo) / (hi - lo) - 1.0;
                    demos.targets.push(t.clamp(-TARGET_LIMIT, TARGET_LIMIT));
                }
                if let Some(student) = student {
                    student.act_batch(&input, &mut action[..spec.act_dim], &mut scratch);
                }
                // What is sent is what the memory records (under `land`, the landed move).
                memory[row].record(spec, obs, &mut action[..spec.act_dim]);
                if student.is_some() || spec.memory.reads(crate::MemoryFeature::Land) {
                    taught[..spec.act_dim].copy_from_slice(&action[..spec.act_dim]);
                }
            }
            batch.step(&actions, &mut out);
        }
        Ok(demos)
    }

    /// Adds `other`'s rows (of the same spec) after this one's.
    pub fn extend(&mut self, other: Demonstrations) {
        assert_eq!(self.spec, other.spec, "demonstrations of another spec");
        self.inputs.extend(other.inputs);
        self.targets.extend(other.targets);
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.targets.len() / self.spec.act_dim.max(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The mean squared error, over rows and action components, of `policy`'s squashed means
    /// against the targets, in the squash's units (0: the policy plays the teacher's actions).
    pub fn error(&self, policy: &Policy) -> f64 {
        let rows = self.len();
        if rows == 0 {
            return 0.0;
        }
        let mut tape = Tape::default();
        backprop::forward(&policy.actor, &self.inputs, rows, &mut tape);
        tape.output()
            .iter()
            .zip(&self.targets)
            .map(|(&m, &t)| {
                let e = (crate::mlp::tanh(m) - t) as f64;
                e * e
            })
            .sum::<f64>()
            / self.targets.len() as f64
    }
}

/// How a policy is fitted to demonstrations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloneConfig {
    /// Passes over the rows.
    pub epochs: usize,
    pub minibatch: usize,
    /// Adam's step size.
    pub lr: f64,
}

impl Default for CloneConfig {
    fn default() -> Self {
        CloneConfig {
            epochs: 60,
            minibatch: 256,
            lr: 1e-3,
        }
    }
}

/// Fits `policy`'s actor (not its log std) to `demos` by Adam on the squared error of the
/// squashed means; returns the mean error of each epoch's minibatches, as they were seen.
///
/// # Panics
/// If `demos` were recorded for another spec than `policy`'s.
pub fn fit(
    policy: &mut Policy,
    demos: &Demonstrations,
    cfg: &CloneConfig,
    noise: &mut Noise,
) -> Vec<f64> {
    assert_eq!(policy.spec, demos.spec, "demonstrations of another spec");
    let (dim, a) = (policy.spec.input_dim(), policy.spec.act_dim);
    let rows = demos.len();
    let mut adam = Adam::new(
        cfg.lr,
        policy
            .actor
            .layers
            .iter()
            .flat_map(|l| [l.w.len(), l.b.len()]),
    );
    let mut order: Vec<usize> = (0..rows).collect();
    let (mut tape, mut grad) = (Tape::default(), MlpGrad::zeros(&policy.actor));
    let (mut x, mut d_out) = (Vec::new(), Vec::new());
    let mut curve = Vec::with_capacity(cfg.epochs);
    for _ in 0..cfg.epochs {
        noise.shuffle(&mut order);
        let (mut sum, mut count) = (0.0f64, 0usize);
        for mb in order.chunks(cfg.minibatch.max(1)) {
            x.clear();
            for &r in mb {
                x.extend_from_slice(&demos.inputs[r * dim..(r + 1) * dim]);
            }
            backprop::forward(&policy.actor, &x, mb.len(), &mut tape);
            // d/dm of mean((tanh(m) - t)^2) = 2 (tanh(m) - t) (1 - tanh(m)^2) / n.
            let n = (mb.len() * a) as f32;
            d_out.clear();
            for (j, &m) in tape.output().iter().enumerate() {
                let (r, c) = (mb[j / a], j % a);
                let th = crate::mlp::tanh(m);
                let e = th - demos.targets[r * a + c];
                sum += (e * e) as f64;
                d_out.push(2.0 * e * (1.0 - th * th) / n);
            }
            count += mb.len() * a;
            grad.clear();
            backprop::backward(&policy.actor, &tape, &mut d_out, &mut grad);
            adam.step(
                policy
                    .actor
                    .layers
                    .iter_mut()
                    .flat_map(|l| [l.w.as_mut_slice(), l.b.as_mut_slice()]),
                grad.w
                    .iter()
                    .zip(&grad.b)
                    .flat_map(|(w, b)| [w.as_slice(), b.as_slice()]),
            );
        }
        curve.push(sum / count.max(1) as f64);
    }
    curve
}

/// A policy of `spec` cloned from `teacher`'s play on one episode of each of `teams`: a fresh
/// network (from `noise`) fitted by [`fit`]. Returns it with its error on the demonstrations.
pub fn clone_policy(
    scenario: &Scenario,
    spec: &PolicySpec,
    teacher: &mut dyn TeamPolicy,
    teams: &[TeamSpec],
    seed: u64,
    cfg: &CloneConfig,
    noise: &mut Noise,
) -> Result<(Policy, f64), Error> {
    let demos = Demonstrations::record(scenario, spec, teacher, teams, seed)?;
    let mut policy = Policy::new(spec.clone(), noise);
    fit(&mut policy, &demos, cfg, noise);
    let error = demos.error(&policy);
    Ok((policy, error))
}

/// The teams a species' clone learns from: the scenario's own team and, so that a station
/// learns the cells of teams of other sizes (the mainland samples compositions from mu), the
/// teams with one to three agents of each other species moved to or from it. Teams without
/// an agent of `s`, or with no rover, are left out.
pub fn demonstration_teams(scenario: &Scenario, s: Species) -> Vec<TeamSpec> {
    let base = scenario.team;
    let mut teams = vec![base];
    for other in Species::ALL.into_iter().filter(|&o| o != s) {
        for k in 1..=3usize {
            for (from, to) in [(other, s), (s, other)] {
                if base.count(from) < k {
                    continue;
                }
                let mut n = [base.rovers, base.drones, base.comms];
                n[from.index()] -= k;
                n[to.index()] += k;
                let t = TeamSpec::new(n[0], n[1], n[2]);
                if t.count(s) > 0 && t.rovers > 0 {
                    teams.push(t);
                }
            }
        }
    }
    teams
}

#[cfg(test)]
mod tests {
    use super::*;
    use env_sim::{PerSpecies, StepOutput};

    /// Every agent sends the same action on every state.
    struct Constant([f32; ACTION_DIM]);

    impl TeamPolicy for Constant {
        fn reset(&mut self, _: &EnvBatch) {}
        fn act(&mut self, _: &EnvBatch, _: &StepOutput, actions: &mut PerSpecies<Vec<f32>>) {
            for s in Species::ALL {
                for a in actions[s].chunks_exact_mut(ACTION_DIM) {
                    a.copy_from_slice(&self.0);
                }
            }
        }
    }

    fn rover_spec(scenario: &Scenario) -> PolicySpec {
        crate::PpoConfig::default()
            .new_spec(scenario, Species::Rover)
            .unwrap()
    }

    /// loose: 60 states of 10 rovers, each of which lasts at radius 4 (2.42 energy a step of
    /// 150): 600 rows. Rover ranges are [-2, 2], [-2, 2] and [3, 10]: the move (1, -1) is
    /// (0.5, -0.5) in the squash's units, the radius 4 is 2 (4 - 3) / 7 - 1 = -5/7, and a move
    /// of 5, beyond the range, is held at the limit.
    #[test]
    fn the_targets_by_hand() {
        let scenario = Scenario::load("loose").unwrap();
        let spec = rover_spec(&scenario);
        let record = |action| {
            Demonstrations::record(&scenario, &spec, &mut Constant(action), &[scenario.team], 5)
                .unwrap()
        };
        let demos = record([1.0, -1.0, 4.0]);
        assert_eq!(demos.len(), 10 * 60);
        assert_eq!(demos.inputs.len(), 600 * spec.input_dim());
        for t in demos.targets.chunks_exact(3) {
            assert_eq!(t, [0.5, -0.5, -5.0 / 7.0]);
        }
        let beyond = record([5.0, -1.0, 4.0]);
        assert!(beyond.targets.chunks_exact(3).all(|t| t[0] == TARGET_LIMIT));
    }

    /// A teacher a network can copy exactly: after the fit the clone plays its action (the move
    /// clamped to 2) on an episode it never saw, and its error is a hundredth of a fresh one's.
    #[test]
    fn a_fit_clone_plays_the_teacher_on_new_episodes() {
        let scenario = Scenario::load("loose").unwrap();
        let spec = rover_spec(&scenario);
        let teams = [scenario.team];
        let teacher = [5.0, -1.0, 4.0];
        let demos =
            Demonstrations::record(&scenario, &spec, &mut Constant(teacher), &teams, 5).unwrap();
        let mut noise = Noise::new(1);
        let mut policy = Policy::new(spec.clone(), &mut noise);
        let fresh = demos.error(&policy);
        let cfg = CloneConfig {
            epochs: 400,
            ..CloneConfig::default()
        };
        let curve = fit(&mut policy, &demos, &cfg, &mut noise);
        assert!(curve[curve.len() - 1] < curve[0], "{curve:?}");
        let fitted = demos.error(&policy);
        assert!(fitted < fresh / 100.0, "error {fresh} -> {fitted}");
        let unseen =
            Demonstrations::record(&scenario, &spec, &mut Constant(teacher), &teams, 99).unwrap();
        assert!(unseen.error(&policy) < fresh / 100.0);
        let mut batch = EnvBatch::new(&scenario, teams.to_vec()).unwrap();
        let mut out = batch.new_output();
        batch.reset(&[1234], &mut out).unwrap();
        let dim = batch.obs_dim(Species::Rover);
        let action = policy
            .act(
                &out.obs[Species::Rover][3 * dim..4 * dim],
                SlotIndex {
                    index: 3,
                    count: 10,
                },
                0,
                &mut AgentMemory::default(),
                &mut crate::Scratch::default(),
            )
            .unwrap();
        for (got, want) in action.iter().zip([2.0, -1.0, 4.0]) {
            assert!((got - want).abs() < 0.15, "{action:?}");
        }
    }

    /// Driven by a student, the rows hold the states the student reaches and the teacher's
    /// actions there: the first state (before any move) is the teacher's own, later ones are
    /// not, the targets are the teacher's throughout, and rows end where the student's rovers
    /// run dry (a fresh rover holds radius 6.5, 3.7 energy a step: 41 states of 150).
    #[test]
    fn a_driven_recording_labels_the_students_states() {
        let scenario = Scenario::load("loose").unwrap();
        let spec = rover_spec(&scenario);
        let teams = [scenario.team];
        let student = Policy::new(spec.clone(), &mut Noise::new(2));
        let mut teacher = Constant([1.0, -1.0, 4.0]);
        let own = Demonstrations::record(&scenario, &spec, &mut teacher, &teams, 5).unwrap();
        let driven = Demonstrations::record_driven(
            &scenario,
            &spec,
            &mut teacher,
            Some(&student),
            &teams,
            5,
        )
        .unwrap();
        assert!(
            driven
                .targets
                .chunks_exact(3)
                .all(|t| t == [0.5, -0.5, -5.0 / 7.0])
        );
        assert_eq!(own.len(), 600);
        assert!(driven.len() < 500, "{} rows", driven.len());
        let (d, first) = (spec.input_dim(), 10 * spec.input_dim());
        assert_eq!(driven.inputs[..first], own.inputs[..first]);
        // The own position (the row's last two inputs) of rover 0 on state 1.
        let at = |x: &Demonstrations| x.inputs[first + d - 2..first + d].to_vec();
        assert_ne!(at(&driven), at(&own));
    }

    /// The demonstration teams of loose (10/6/4) for comms: the team itself, then one to three
    /// agents moved from or to each other species, every one with a station and a rover.
    #[test]
    fn the_demonstration_teams_by_hand() {
        let scenario = Scenario::load("loose").unwrap();
        let teams = demonstration_teams(&scenario, Species::Comms);
        let t = |r, d, c| TeamSpec {
            rovers: r,
            drones: d,
            comms: c,
        };
        let want = vec![
            t(10, 6, 4),
            t(9, 6, 5),
            t(11, 6, 3),
            t(8, 6, 6),
            t(12, 6, 2),
            t(7, 6, 7),
            t(13, 6, 1),
            t(10, 5, 5),
            t(10, 7, 3),
            t(10, 4, 6),
            t(10, 8, 2),
            t(10, 3, 7),
            t(10, 9, 1),
        ];
        assert_eq!(teams, want);
    }
}
