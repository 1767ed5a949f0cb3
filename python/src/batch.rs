//! Episodes stepped together, their buffers shown to numpy as views, and the built-in teams
//! that act on them.

use crate::{load_stage, species, value_error};
use env_sim::scripted::TeamPolicy;
use env_sim::{
    ACTION_DIM, EnvBatch, PerSpecies, RewardKind, Scenario, Species, StepOutput, TeamSpec,
};
use numpy::ndarray::{ArrayView2, ArrayView3};
use numpy::{PyArray2, PyArray3};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `episodes` episodes of one scenario stepped together: `env_sim::EnvBatch`, every episode
/// with the same team.
///
/// `obs(s)`, `actions(s)` and `reward(s)` are numpy views of the batch's own buffers, shaped
/// (episodes, agents of the species, width): `reset` and `step` write into them in place, so a
/// view taken once stays current, and what must outlive a step is copied by the caller
/// (`np.array(v)`). `step` reads the actions from `actions(s)`; write them there.
#[pyclass(module = "mcaa._mcaa")]
pub struct Batch {
    pub(crate) scenario: Scenario,
    pub(crate) batch: EnvBatch,
    pub(crate) out: StepOutput,
    pub(crate) actions: PerSpecies<Vec<f32>>,
    pub(crate) team: TeamSpec,
    /// Whether `reset` has run, so that `step` has a state to step from.
    started: bool,
}

fn reward_kind(name: &str) -> PyResult<RewardKind> {
    match name {
        "dense" => Ok(RewardKind::Dense),
        "increment" => Ok(RewardKind::Increment),
        "difference" => Ok(RewardKind::Difference),
        _ => Err(PyValueError::new_err(format!(
            "`{name}` is no reward (dense, increment, difference)"
        ))),
    }
}

impl Batch {
    /// The buffer `v` of species `s`, `width` values an agent, as a numpy view owned by `this`.
    fn view<'py, T: numpy::Element>(
        this: &Bound<'py, Self>,
        v: &[T],
        s: Species,
        width: usize,
    ) -> Bound<'py, PyArray3<T>> {
        let b = this.borrow();
        let shape = (b.batch.episodes(), b.team.count(s), width);
        let view =
            ArrayView3::from_shape(shape, v).expect("a species' buffer has one row an agent");
        // SAFETY: the buffers are allocated once, by `new`, and never grown, shrunk or moved
        // (reset and step write into them); `this` owns them and is the view's base object, so
        // they live as long as the view.
        unsafe { PyArray3::borrow_from_array(&view, this.clone().into_any()) }
    }
}

#[pymethods]
impl Batch {
    /// `episodes` episodes of `scenario` (a preset or a TOML file), stage `stage` (1-based) of
    /// a staged one, with the scenario's team or `team` = (rovers, drones, comms), and the
    /// `reward` agents get on each state: `"dense"` (eq. 10) or `"increment"`.
    #[new]
    #[pyo3(signature = (scenario, episodes, stage = 1, team = None, reward = "dense"))]
    fn new(
        scenario: &str,
        episodes: usize,
        stage: usize,
        team: Option<(usize, usize, usize)>,
        reward: &str,
    ) -> PyResult<Batch> {
        let scenario = load_stage(scenario, stage)?;
        if episodes == 0 {
            return Err(PyValueError::new_err("episodes must be at least 1"));
        }
        let team = match team {
            Some((r, d, c)) => TeamSpec::new(r, d, c),
            None => scenario.team,
        };
        let mut batch = EnvBatch::uniform(&scenario, team, episodes).map_err(value_error)?;
        batch.set_reward(reward_kind(reward)?);
        let out = batch.new_output();
        let actions = batch.new_actions();
        Ok(Batch {
            scenario,
            batch,
            out,
            actions,
            team,
            started: false,
        })
    }

    /// Starts every episode again, episode e on `seeds[e]` (one seed an episode).
    fn reset(&mut self, py: Python<'_>, seeds: Vec<u64>) -> PyResult<()> {
        if seeds.len() != self.batch.episodes() {
            return Err(PyValueError::new_err(format!(
                "{} seeds for {} episodes: one seed an episode",
                seeds.len(),
                self.batch.episodes()
            )));
        }
        let (batch, out) = (&mut self.batch, &mut self.out);
        py.detach(|| batch.reset(&seeds, out))
            .map_err(value_error)?;
        self.started = true;
        Ok(())
    }

    /// One step of every episode, on the actions in `actions(s)` (each clamped into its
    /// species' ranges, as the simulator clamps them), without the GIL.
    fn step(&mut self, py: Python<'_>) -> PyResult<()> {
        if !self.started {
            return Err(PyRuntimeError::new_err(
                "reset the batch before stepping it",
            ));
        }
        if self.batch.is_done() {
            return Err(PyRuntimeError::new_err(format!(
                "the episodes are over (state {} of {}): reset the batch",
                self.batch.t(),
                self.scenario.steps
            )));
        }
        let (batch, out, actions) = (&mut self.batch, &mut self.out, &self.actions);
        py.detach(|| batch.step(actions, out));
        Ok(())
    }

    /// Species `s`'s observations: a view shaped (episodes, agents, observation size).
    fn obs<'py>(this: &Bound<'py, Self>, s: &str) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let s = species(s)?;
        let b = this.borrow();
        let (ptr, len, dim) = (
            b.out.obs[s].as_ptr(),
            b.out.obs[s].len(),
            b.batch.obs_dim(s),
        );
        drop(b);
        // SAFETY: as `view`'s: the buffer is `this`'s and never reallocated.
        let v = unsafe { std::slice::from_raw_parts(ptr, len) };
        Ok(Self::view(this, v, s, dim))
    }

    /// Species `s`'s actions, which `step` reads: a writable view shaped (episodes, agents, 3).
    fn actions<'py>(this: &Bound<'py, Self>, s: &str) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let s = species(s)?;
        let b = this.borrow();
        let (ptr, len) = (b.actions[s].as_ptr(), b.actions[s].len());
        drop(b);
        // SAFETY: as `view`'s.
        let v = unsafe { std::slice::from_raw_parts(ptr, len) };
        Ok(Self::view(this, v, s, ACTION_DIM))
    }

    /// Species `s`'s rewards on the current state: a view shaped (episodes, agents).
    fn reward<'py>(this: &Bound<'py, Self>, s: &str) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let s = species(s)?;
        let b = this.borrow();
        let (ptr, len) = (b.out.reward[s].as_ptr(), b.out.reward[s].len());
        let shape = (b.batch.episodes(), b.team.count(s));
        drop(b);
        // SAFETY: as `view`'s.
        let v = unsafe { std::slice::from_raw_parts(ptr, len) };
        let view = ArrayView2::from_shape(shape, v).expect("one reward an agent");
        Ok(unsafe { PyArray2::borrow_from_array(&view, this.clone().into_any()) })
    }

    /// Which of species `s`'s agents are still active (a copy, shaped (episodes, agents)): an
    /// agent out of energy is inactive for the rest of its episode and its actions are ignored.
    fn active<'py>(&self, py: Python<'py>, s: &str) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let s = species(s)?;
        let on = &self.batch.agents(s).active;
        let shape = (self.batch.episodes(), self.team.count(s));
        let view = ArrayView2::from_shape(shape, on.as_slice()).expect("one flag an agent");
        Ok(PyArray2::from_array(py, &view))
    }

    /// The current state's index, 0 after `reset`; the episodes end at `steps`.
    #[getter]
    fn t(&self) -> u32 {
        self.batch.t()
    }

    /// Whether the episodes are over.
    #[getter]
    fn done(&self) -> bool {
        self.started && self.batch.is_done()
    }

    /// The episodes' length T.
    #[getter]
    fn steps(&self) -> u32 {
        self.scenario.steps
    }

    #[getter]
    fn episodes(&self) -> usize {
        self.batch.episodes()
    }

    /// The team every episode plays: (rovers, drones, comms).
    #[getter]
    fn team(&self) -> (usize, usize, usize) {
        (self.team.rovers, self.team.drones, self.team.comms)
    }

    /// The scenario's name.
    #[getter]
    fn scenario(&self) -> String {
        self.scenario.name.clone()
    }

    /// The width of species `s`'s observation.
    fn obs_dim(&self, s: &str) -> PyResult<usize> {
        Ok(self.batch.obs_dim(species(s)?))
    }

    /// Species `s`'s action bounds (low, high), three values each: the move's x and y, then
    /// the rover's radius, the drone's height or the station's settle.
    fn action_bounds(&self, s: &str) -> PyResult<([f32; 3], [f32; 3])> {
        let s = species(s)?;
        Ok((s.action_low(), s.action_high()))
    }

    /// The agents' ids in agent order (`rover_0`, ..., `drone_0`, ..., `comms_0`, ...), as
    /// `mcaa simulate --dump` and the ROS nodes name them.
    fn agent_ids(&self) -> Vec<String> {
        Species::ALL
            .iter()
            .flat_map(|&s| (0..self.team.count(s)).map(move |i| env_sim::agent_id(s, i)))
            .collect()
    }

    /// Episode `e`'s current state as JSON, the fields of a line of `mcaa simulate --dump`
    /// but the per-agent actions, rewards and credit; `episode` is the number written into it.
    #[pyo3(signature = (e, episode = 0))]
    fn state_json(&self, e: usize, episode: u32) -> PyResult<String> {
        self.check_episode(e)?;
        serde_json::to_string(&self.batch.snapshot(e, episode)).map_err(value_error)
    }

    /// Episode `e`'s score so far: team fitness (eq. 8), POIs visited and their total.
    fn score<'py>(&self, py: Python<'py>, e: usize) -> PyResult<Bound<'py, PyDict>> {
        self.check_episode(e)?;
        let s = self.batch.episode_score(e);
        let d = PyDict::new(py);
        d.set_item("team_fitness", s.team_fitness)?;
        d.set_item("pois_visited", s.pois_visited)?;
        d.set_item("pois_total", s.pois_total)?;
        Ok(d)
    }

    /// Episode `e`'s credit so far (eq. 9), per agent in agent order.
    fn credit(&self, e: usize) -> PyResult<Vec<f64>> {
        self.check_episode(e)?;
        let f = self.batch.individual_fitness(e);
        Ok(Species::ALL.iter().flat_map(|&s| f[s].clone()).collect())
    }

    fn __repr__(&self) -> String {
        format!(
            "Batch(scenario={:?}, episodes={}, team={:?}, t={})",
            self.scenario.name,
            self.batch.episodes(),
            self.team(),
            self.batch.t()
        )
    }
}

impl Batch {
    fn check_episode(&self, e: usize) -> PyResult<()> {
        if e >= self.batch.episodes() {
            return Err(PyValueError::new_err(format!(
                "episode {e} of a batch of {}",
                self.batch.episodes()
            )));
        }
        Ok(())
    }
}

/// A built-in team, `random`, `greedy`, `greedy-basic` or `oracle`, acting on a [`Batch`]:
/// the very controller `mcaa simulate --policy` plays. `random` draws from `seed`, as
/// `simulate --seed S` seeds it for a batch that starts at episode S.
#[pyclass(module = "mcaa._mcaa", unsendable)]
pub struct Script {
    kind: learner::BuiltIn,
    seed: u64,
    policy: Option<Box<dyn TeamPolicy>>,
}

#[pymethods]
impl Script {
    #[new]
    #[pyo3(signature = (kind, seed = 0))]
    fn new(kind: &str, seed: u64) -> PyResult<Script> {
        let kind = match kind {
            "random" => learner::BuiltIn::Random,
            "greedy" => learner::BuiltIn::Greedy,
            "greedy-basic" => learner::BuiltIn::GreedyBasic,
            "oracle" => learner::BuiltIn::Oracle,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "`{kind}` is no built-in team (random, greedy, greedy-basic, oracle)"
                )));
            }
        };
        Ok(Script {
            kind,
            seed,
            policy: None,
        })
    }

    /// Starts the team on `batch`'s new episodes (after `batch.reset`): its memory and, for
    /// `random`, its draws start again from the seed.
    fn reset(&mut self, batch: &Batch) {
        let mut p = self.kind.policy(&batch.scenario, self.seed);
        p.reset(&batch.batch);
        self.policy = Some(p);
    }

    /// Writes the team's actions for `batch`'s current state into `batch.actions(s)`.
    fn act(&mut self, batch: &mut Batch) -> PyResult<()> {
        let p = self
            .policy
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("reset the team on the batch before acting"))?;
        p.act(&batch.batch, &batch.out, &mut batch.actions);
        Ok(())
    }

    /// Plays `batch`'s episodes from their current state to the end, acting and stepping in
    /// Rust without the GIL (no Python between steps): how fast the simulator runs natively,
    /// beside a loop that steps it from Python. Returns the steps played.
    fn play(&mut self, py: Python<'_>, batch: &mut Batch) -> PyResult<u32> {
        let p = self
            .policy
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("reset the team on the batch before acting"))?;
        if !batch.started {
            return Err(PyRuntimeError::new_err("reset the batch before playing it"));
        }
        let Batch {
            batch: b,
            out,
            actions,
            ..
        } = batch;
        // The scripts are not Send (boxed trait objects, so `Script` is `unsendable`).
        struct Unshared<'a>(&'a mut dyn TeamPolicy);
        // SAFETY: `detach` runs the closure on this very thread, only without the GIL; the
        // script is never touched from another thread, since an `unsendable` class refuses
        // every other thread's access.
        unsafe impl Send for Unshared<'_> {}
        let policy = Unshared(p.as_mut());
        Ok(py.detach(move || {
            let policy = policy;
            let mut steps = 0;
            while !b.is_done() {
                policy.0.act(b, out, actions);
                b.step(actions, out);
                steps += 1;
            }
            steps
        }))
    }
}
