//! Frozen team bundles from Python: agent by agent, as a robot's agent node runs a slot, or a
//! whole batch at once, as `mcaa simulate --bundle` does. Both are the Rust code's own paths,
//! so both give its bits.

use crate::batch::Batch;
use crate::{species, value_error};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::HashMap;

/// A team bundle (`team.safetensors`): every slot's frozen policy.
///
/// `act` runs it agent by agent, each agent's memory kept between calls and started again by a
/// state-0 observation: what the ROS agent node does for its slot.
#[pyclass(module = "mcaa._mcaa")]
pub struct TeamBundle {
    pub(crate) bundle: policies::TeamBundle,
    /// Per agent id: its memory and the forward pass's scratch.
    agents: HashMap<String, (policies::AgentMemory, policies::Scratch)>,
}

impl TeamBundle {
    pub(crate) fn wrap(bundle: policies::TeamBundle) -> TeamBundle {
        TeamBundle {
            bundle,
            agents: HashMap::new(),
        }
    }
}

#[pymethods]
impl TeamBundle {
    /// Loads a bundle file, refusing a corrupt, truncated or foreign one with the reason.
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<TeamBundle> {
        Ok(TeamBundle::wrap(
            policies::TeamBundle::load(&path).map_err(value_error)?,
        ))
    }

    /// A bundle from the bytes of a bundle file.
    #[staticmethod]
    fn from_bytes(bytes: &[u8]) -> PyResult<TeamBundle> {
        Ok(TeamBundle::wrap(
            policies::TeamBundle::from_bytes(bytes).map_err(value_error)?,
        ))
    }

    /// The bundle file's bytes.
    fn to_bytes(&self) -> Vec<u8> {
        self.bundle.to_bytes()
    }

    fn save(&self, path: std::path::PathBuf) -> PyResult<()> {
        self.bundle.save(&path).map_err(value_error)
    }

    /// The scenario it was trained on.
    #[getter]
    fn scenario(&self) -> String {
        self.bundle.meta.scenario.clone()
    }

    #[getter]
    fn run_id(&self) -> String {
        self.bundle.meta.run_id.clone()
    }

    /// Its team: (rovers, drones, comms).
    #[getter]
    fn team(&self) -> (usize, usize, usize) {
        let t = self.bundle.team();
        (t.rovers, t.drones, t.comms)
    }

    /// The slots' agent ids, in the bundle's order.
    fn agent_ids(&self) -> Vec<String> {
        self.bundle
            .meta
            .slots
            .iter()
            .map(|s| s.agent_id.clone())
            .collect()
    }

    /// The memory features each species' policies read (empty: none).
    fn memory(&self, s: &str) -> PyResult<Vec<&'static str>> {
        let s = species(s)?;
        Ok(self
            .bundle
            .policies
            .iter()
            .find(|p| p.spec.species == s)
            .map(|p| p.spec.memory.features.iter().map(|f| f.name()).collect())
            .unwrap_or_default())
    }

    /// The deterministic actions of the agents in `obs` (agent id to observation) on state
    /// `step`: one array of 3 an agent. Each agent's memory goes on from its last call; a
    /// state-0 observation starts it again. An agent the bundle has no slot for, or an
    /// observation of the wrong length, is refused with its name.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyDict>,
        step: u32,
    ) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for (id, o) in obs.iter() {
            let id: String = id.extract()?;
            let o: PyReadonlyArray1<f32> = o.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "the observation of {id} is not a 1-D float32 array"
                ))
            })?;
            let slots = &self.bundle.meta.slots;
            let k = slots
                .iter()
                .position(|s| s.agent_id == id)
                .ok_or_else(|| PyKeyError::new_err(format!("the bundle has no slot {id}")))?;
            let policy = &self.bundle.policies[slots[k].policy];
            let slot = self.bundle.slot_index(k);
            let (memory, scratch) = self.agents.entry(id.clone()).or_default();
            let action = policy
                .act(o.as_slice()?, slot, step, memory, scratch)
                .map_err(|e| PyValueError::new_err(format!("{id}: {e}")))?;
            out.set_item(id, PyArray1::from_vec(py, action))?;
        }
        Ok(out)
    }

    /// Forgets every agent's memory (what a state-0 observation also does, agent by agent).
    fn reset(&mut self) {
        self.agents.clear();
    }

    /// A controller for every episode of `batch`, whose team must be this bundle's.
    fn controller(&self, batch: &Batch) -> PyResult<Controller> {
        let c = self.bundle.controller(&batch.batch).map_err(value_error)?;
        Ok(Controller { controller: c })
    }

    fn __repr__(&self) -> String {
        format!(
            "TeamBundle(scenario={:?}, run_id={:?}, team={:?})",
            self.bundle.meta.scenario,
            self.bundle.meta.run_id,
            self.team()
        )
    }
}

/// A bundle's team acting on a whole [`Batch`] at once, as `mcaa simulate --bundle` plays it.
#[pyclass(module = "mcaa._mcaa")]
pub struct Controller {
    controller: policies::TeamController,
}

#[pymethods]
impl Controller {
    /// Writes the team's actions for `batch`'s current state into `batch.actions(s)`.
    fn act(&mut self, py: Python<'_>, batch: &mut Batch) -> PyResult<()> {
        if batch.batch.is_done() {
            return Err(PyRuntimeError::new_err(
                "the episodes are over: reset the batch",
            ));
        }
        let Batch {
            batch: b,
            out,
            actions,
            ..
        } = batch;
        let c = &mut self.controller;
        py.detach(|| c.act(b, out, actions));
        Ok(())
    }
}
