//! The frozen team bundle: one safetensors file with every slot's policy and the metadata that
//! says what it fits. Everything downstream (`simulate --bundle`, the agent nodes) loads this.
//!
//! Layout: tensors `policy.{p}.actor.{l}.weight` (`[in, out]`), `policy.{p}.actor.{l}.bias`
//! (`[out]`), `policy.{p}.log_std` (`[act]`), all f32; the safetensors metadata key
//! `mcaa.bundle` holds [`BundleMeta`] as JSON. Slots name their policy by index, so policies
//! shared by several slots are stored once.

use crate::Error;
use crate::mlp::{Layer, Mlp};
use crate::policy::{Policy, PolicySpec};
use crate::team::TeamController;
use env_sim::{ACTION_DIM, EnvBatch, PerSpecies, Scenario, Species, TeamSpec};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

pub const FORMAT_VERSION: u32 = 1;
pub(crate) const META_KEY: &str = "mcaa.bundle";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BundleMeta {
    pub format_version: u32,
    /// The scenario the team was trained on.
    pub scenario: String,
    /// Names the training run that produced it.
    pub run_id: String,
    pub policies: Vec<PolicyMeta>,
    pub slots: Vec<Slot>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyMeta {
    #[serde(flatten)]
    pub spec: PolicySpec,
    /// Fixed observation transform applied before the first layer.
    pub input_transform: String,
    /// How the Gaussian sample is mapped into the action ranges.
    pub squash: String,
    pub activation: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Slot {
    pub agent_id: String,
    pub species: Species,
    pub policy: usize,
}

/// A bundle that cannot be used, and why: the crate's [`Error`] (its bundle variants), by the
/// name it had before there was one error type.
pub type BundleError = Error;

/// A frozen team: policies and the slot each agent fills.
#[derive(Clone, Debug, PartialEq)]
pub struct TeamBundle {
    pub meta: BundleMeta,
    pub policies: Vec<Policy>,
}

fn invalid<T>(msg: String) -> Result<T, Error> {
    Err(Error::Invalid(msg))
}

impl TeamBundle {
    /// `slot_policy[s]` gives, for each agent of species s in order, its index into `policies`.
    pub fn new(
        scenario: &str,
        run_id: &str,
        policies: Vec<Policy>,
        slot_policy: PerSpecies<Vec<usize>>,
    ) -> Result<TeamBundle, Error> {
        let mut slots = Vec::new();
        for (s, ps) in slot_policy.iter() {
            for (i, &p) in ps.iter().enumerate() {
                slots.push(Slot {
                    agent_id: env_sim::agent_id(s, i),
                    species: s,
                    policy: p,
                });
            }
        }
        let meta = BundleMeta {
            format_version: FORMAT_VERSION,
            scenario: scenario.into(),
            run_id: run_id.into(),
            policies: policies
                .iter()
                .map(|p| PolicyMeta {
                    spec: p.spec.clone(),
                    input_transform: p.spec.features.name().into(),
                    squash: "tanh".into(),
                    activation: "tanh".into(),
                })
                .collect(),
            slots,
        };
        let b = TeamBundle { meta, policies };
        b.validate()?;
        Ok(b)
    }

    /// A team of fresh (untrained) policies, one per species, every slot of `team` on its
    /// species' policy: what training starts from, and a stand-in for wiring and timing tests.
    pub fn untrained(scenario: &Scenario, team: TeamSpec, seed: u64) -> TeamBundle {
        let mut noise = crate::Noise::new(seed);
        let policies = Species::ALL
            .iter()
            .map(|&s| {
                let spec =
                    crate::PolicySpec::for_scenario(scenario, s, &crate::policy::DEFAULT_HIDDEN);
                Policy::new(spec, &mut noise)
            })
            .collect();
        TeamBundle::new(
            &scenario.name,
            "untrained",
            policies,
            PerSpecies::from_fn(|s| vec![s.index(); team.count(s)]),
        )
        .expect("one policy per species fits any team")
    }

    /// The team composition the slots make.
    pub fn team(&self) -> TeamSpec {
        let n = |s: Species| self.meta.slots.iter().filter(|x| x.species == s).count();
        TeamSpec::new(n(Species::Rover), n(Species::Drone), n(Species::Comms))
    }

    /// Where slot `k` of the bundle stands among its species' agents: what a slot-reading
    /// policy sees besides its observation.
    pub fn slot_index(&self, k: usize) -> crate::SlotIndex {
        let s = self.meta.slots[k].species;
        let same = |x: &Slot| x.species == s;
        crate::SlotIndex {
            index: self.meta.slots[..k].iter().filter(|x| same(x)).count(),
            count: self.meta.slots.iter().filter(|x| same(x)).count(),
        }
    }

    /// The policy index of each agent of each species, in agent order.
    pub fn slot_policies(&self) -> PerSpecies<Vec<usize>> {
        PerSpecies::from_fn(|s| {
            self.meta
                .slots
                .iter()
                .filter(|x| x.species == s)
                .map(|x| x.policy)
                .collect()
        })
    }

    fn validate(&self) -> Result<(), Error> {
        let m = &self.meta;
        if m.policies.len() != self.policies.len() {
            return invalid(format!(
                "{} policy entries for {} policies",
                m.policies.len(),
                self.policies.len()
            ));
        }
        if m.slots.is_empty() {
            return invalid("the team has no slots".into());
        }
        for (p, pm) in m.policies.iter().enumerate() {
            let spec = &pm.spec;
            if crate::mlp::Features::from_name(&pm.input_transform) != Some(spec.features)
                || (pm.squash.as_str(), pm.activation.as_str()) != ("tanh", "tanh")
            {
                return invalid(format!(
                    "policy {p}: transform {} / squash {} / activation {} are not the ones this build runs (log1p or log1p-sensors, as `features` says / tanh / tanh)",
                    pm.input_transform, pm.squash, pm.activation
                ));
            }
            if spec.act_dim != ACTION_DIM
                || spec.low.len() != spec.act_dim
                || spec.high.len() != spec.act_dim
            {
                return invalid(format!(
                    "policy {p}: {} action values with {} / {} bounds",
                    spec.act_dim,
                    spec.low.len(),
                    spec.high.len()
                ));
            }
            if spec.obs_dim == 0 || spec.hidden.is_empty() || spec.hidden.contains(&0) {
                return invalid(format!(
                    "policy {p}: network shape {:?}",
                    spec.actor_sizes()
                ));
            }
            // `!(l < h)` rather than `l >= h`: a NaN bound is refused too.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if spec.low.iter().zip(&spec.high).any(|(l, h)| !(l < h)) {
                return invalid(format!(
                    "policy {p}: action ranges {:?} to {:?}",
                    spec.low, spec.high
                ));
            }
            if self.policies[p].spec != *spec
                || self.policies[p].actor.sizes() != spec.actor_sizes()
            {
                return invalid(format!(
                    "policy {p}: weights do not have the shape its metadata names"
                ));
            }
        }
        let mut next = PerSpecies::from_fn(|_| 0usize);
        for (k, slot) in m.slots.iter().enumerate() {
            let Some(pm) = m.policies.get(slot.policy) else {
                return invalid(format!(
                    "slot {k} ({}) names policy {} of {}",
                    slot.agent_id,
                    slot.policy,
                    m.policies.len()
                ));
            };
            if pm.spec.species != slot.species {
                return invalid(format!(
                    "slot {k} ({}) is a {} driven by a {} policy",
                    slot.agent_id, slot.species, pm.spec.species
                ));
            }
            let want = env_sim::agent_id(slot.species, next[slot.species]);
            if slot.agent_id != want {
                return invalid(format!(
                    "slot {k} is `{}`, expected `{want}` (ids run 0.. per species, species by species)",
                    slot.agent_id
                ));
            }
            next[slot.species] += 1;
        }
        let order: Vec<Species> = m.slots.iter().map(|s| s.species).collect();
        if order.windows(2).any(|w| w[0] > w[1]) {
            return invalid("slots must list rovers, then drones, then comms".into());
        }
        Ok(())
    }

    /// Refuses a bundle whose observation or action sizes or ranges differ from the scenario's.
    pub fn check_fits(&self, scenario: &Scenario) -> Result<(), Error> {
        let mismatch = |reason: String| {
            Err(Error::Mismatch {
                scenario: scenario.name.clone(),
                reason,
            })
        };
        for (p, pm) in self.meta.policies.iter().enumerate() {
            let s = pm.spec.species;
            if pm.spec.obs_dim != scenario.obs_dim(s) {
                return mismatch(format!(
                    "policy {p} ({s}) reads {} observation values, the scenario's {s}s give {}",
                    pm.spec.obs_dim,
                    scenario.obs_dim(s)
                ));
            }
            if pm.spec.low != s.action_low() || pm.spec.high != s.action_high() {
                return mismatch(format!(
                    "policy {p} ({s}) acts in {:?}..{:?}, the {s} actions are {:?}..{:?}",
                    pm.spec.low,
                    pm.spec.high,
                    s.action_low(),
                    s.action_high()
                ));
            }
        }
        Ok(())
    }

    /// A controller for `batch`, every episode of which must have this bundle's team.
    pub fn controller(&self, batch: &EnvBatch) -> Result<TeamController, Error> {
        self.check_fits(batch.scenario())?;
        let team = self.team();
        if let Some(e) = (0..batch.episodes()).find(|&e| batch.team(e) != team) {
            return Err(Error::Mismatch {
                scenario: batch.scenario().name.clone(),
                reason: format!(
                    "episode {e} has team {:?}, the bundle {:?}",
                    batch.team(e),
                    team
                ),
            });
        }
        let slots = self.slot_policies();
        let assignment = PerSpecies::from_fn(|s| {
            (0..batch.episodes())
                .flat_map(|_| slots[s].iter().copied())
                .collect::<Vec<_>>()
        });
        Ok(TeamController::new(self.policies.clone(), assignment))
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let mut tensors: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
        let bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        for (p, pol) in self.policies.iter().enumerate() {
            for (l, layer) in pol.actor.layers.iter().enumerate() {
                tensors.push((
                    format!("policy.{p}.actor.{l}.weight"),
                    vec![layer.inputs, layer.outputs],
                    bytes(&layer.w),
                ));
                tensors.push((
                    format!("policy.{p}.actor.{l}.bias"),
                    vec![layer.outputs],
                    bytes(&layer.b),
                ));
            }
            tensors.push((
                format!("policy.{p}.log_std"),
                vec![pol.log_std.len()],
                bytes(&pol.log_std),
            ));
        }
        let views: Vec<(String, TensorView)> = tensors
            .iter()
            .map(|(n, shape, data)| {
                (
                    n.clone(),
                    TensorView::new(Dtype::F32, shape.clone(), data).expect("sizes agree"),
                )
            })
            .collect();
        let meta = HashMap::from([(
            META_KEY.to_string(),
            serde_json::to_string(&self.meta).unwrap(),
        )]);
        safetensors::serialize(views, Some(meta)).expect("a valid bundle serialises")
    }

    /// Writes atomically: a temporary file beside the target, then a rename.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let tmp = path.with_extension("safetensors.tmp");
        std::fs::write(&tmp, self.to_bytes())?;
        std::fs::rename(&tmp, path)
    }

    pub fn load(path: &Path) -> Result<TeamBundle, Error> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        TeamBundle::from_bytes(&bytes)
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<TeamBundle, Error> {
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(Error::Corrupt)?;
        let st = SafeTensors::deserialize(bytes).map_err(Error::Corrupt)?;
        let json = header
            .metadata()
            .as_ref()
            .and_then(|m| m.get(META_KEY))
            .ok_or(Error::NoMetadata)?;
        #[derive(Deserialize)]
        struct Version {
            format_version: u32,
        }
        let v: Version = serde_json::from_str(json).map_err(Error::BadMetadata)?;
        if v.format_version != FORMAT_VERSION {
            return Err(Error::FormatVersion {
                found: v.format_version,
            });
        }
        let meta: BundleMeta = serde_json::from_str(json).map_err(Error::BadMetadata)?;
        let mut used = 0usize;
        let mut read = |name: String, shape: Vec<usize>| -> Result<Vec<f32>, Error> {
            let t = st
                .tensor(&name)
                .map_err(|_| Error::Invalid(format!("tensor `{name}` is missing")))?;
            if t.dtype() != Dtype::F32 {
                return invalid(format!("tensor `{name}` is {:?}, not F32", t.dtype()));
            }
            if t.shape() != shape.as_slice() {
                return invalid(format!(
                    "tensor `{name}` has shape {:?}, its metadata says {shape:?}",
                    t.shape()
                ));
            }
            let v: Vec<f32> = t
                .data()
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            if v.iter().any(|x| !x.is_finite()) {
                return invalid(format!("tensor `{name}` holds non-finite values"));
            }
            used += 1;
            Ok(v)
        };
        let mut policies = Vec::new();
        for (p, pm) in meta.policies.iter().enumerate() {
            let sizes = pm.spec.actor_sizes();
            if sizes.iter().any(|&s| s == 0 || s > 1 << 20) {
                return invalid(format!("policy {p}: network shape {sizes:?}"));
            }
            let mut layers = Vec::new();
            for l in 0..sizes.len() - 1 {
                let (i, o) = (sizes[l], sizes[l + 1]);
                let w = read(format!("policy.{p}.actor.{l}.weight"), vec![i, o])?;
                let b = read(format!("policy.{p}.actor.{l}.bias"), vec![o])?;
                layers.push(Layer {
                    inputs: i,
                    outputs: o,
                    w,
                    b,
                });
            }
            let log_std = read(format!("policy.{p}.log_std"), vec![pm.spec.act_dim])?;
            policies.push(Policy {
                spec: pm.spec.clone(),
                actor: Mlp { layers },
                log_std,
            });
        }
        if used != st.len() {
            return invalid(format!(
                "{} tensors in the file, {used} named by the metadata",
                st.len()
            ));
        }
        let b = TeamBundle { meta, policies };
        b.validate()?;
        Ok(b)
    }
}
