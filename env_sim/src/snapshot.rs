//! Recorded states, with the field names of `EnvState`, `AgentState` and `PoiState` in the ROS
//! interface, so a dump, a bag and a topic all read the same.

use crate::batch::EnvBatch;
use crate::observe::{Scene, Seen, Sensing};
use crate::poi::PoiKind;
use crate::scenario::Scenario;
use crate::species::{PerSpecies, Species};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    /// "rover_0", "drone_3", "comms_1", ...: species name and index within the species.
    pub agent_id: String,
    pub species: Species,
    pub x: f32,
    pub y: f32,
    /// Drone height dz; 0 on the ground.
    pub z: f32,
    /// Current observation radius (rover o, comms 5 or 15, drone footprint half-width h).
    pub radius: f32,
    /// Fraction of the start energy left; 1 when unlimited.
    pub energy: f32,
    pub settled: bool,
    pub active: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoiState {
    pub id: u32,
    pub timed: bool,
    pub low_power: bool,
    pub x: f32,
    pub y: f32,
    /// Current value V_k(t).
    pub value: f32,
    pub coupling: u32,
    pub detected: bool,
    /// Max over states so far of s_k(t).
    pub best_score: f32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvState {
    pub episode: u32,
    pub step: u32,
    pub agents: Vec<AgentState>,
    pub pois: Vec<PoiState>,
    /// Sum of the best scores so far.
    pub team_fitness: f64,
}

/// The agent id of index `i` (within its species) of species `s`.
pub fn agent_id(s: Species, i: usize) -> String {
    format!("{}_{}", s.name(), i)
}

impl EnvBatch {
    /// The current state of episode `e`; `episode` is the number written into it.
    pub fn snapshot(&self, e: usize, episode: u32) -> EnvState {
        let mut agents = Vec::with_capacity(self.team(e).total());
        for s in Species::ALL {
            let a = self.agents(s);
            let r = self.range(s, e);
            for i in r.clone() {
                agents.push(AgentState {
                    agent_id: agent_id(s, i - r.start),
                    species: s,
                    x: a.x[i],
                    y: a.y[i],
                    z: a.z[i],
                    radius: a.radius[i],
                    energy: self.energy_fraction(s, i),
                    settled: a.settled[i],
                    active: a.active[i],
                });
            }
        }
        let p = self.pois();
        let pr = self.poi_range(e);
        let pois = pr
            .clone()
            .map(|k| {
                let spec = &p.spec[k - pr.start];
                PoiState {
                    id: (k - pr.start) as u32,
                    timed: spec.timed,
                    low_power: spec.low_power,
                    x: p.x[k],
                    y: p.y[k],
                    value: p.value[k],
                    coupling: spec.coupling,
                    detected: p.detected[k],
                    best_score: p.best[k],
                }
            })
            .collect();
        EnvState {
            episode,
            step: self.t(),
            agents,
            pois,
            team_fitness: self.episode_score(e).team_fitness,
        }
    }
}

impl PoiState {
    /// Its sensed kind ([`PoiKind::of`]).
    pub fn kind(&self) -> PoiKind {
        PoiKind::of(self.timed, self.low_power)
    }

    /// Whether rovers and comms cannot sense it on this state (`poi::hidden`).
    pub fn hidden(&self) -> bool {
        crate::poi::hidden(self.low_power, self.detected)
    }

    /// Whether it can be captured on this state (`poi::capturable`).
    pub fn capturable(&self) -> bool {
        crate::poi::capturable(self.value, self.low_power, self.detected)
    }
}

impl EnvState {
    /// What `agents[agent]` senses on this state of `scenario`: its observation, the values
    /// [`EnvBatch`] writes for it on the same state, bit for bit (the same sensor code reads
    /// both). A fleet builds each robot's observation this way from poses and a known POI list.
    /// `None` for an index past the agents.
    ///
    /// ```
    /// use env_sim::{EnvBatch, Scenario, Species};
    ///
    /// let scenario = Scenario::load("loose").unwrap();
    /// let mut batch = EnvBatch::uniform(&scenario, scenario.team, 1).unwrap();
    /// let mut out = batch.new_output();
    /// batch.reset(&[7], &mut out).unwrap();
    /// let state = batch.snapshot(0, 0);
    /// let dim = scenario.obs_dim(Species::Rover);
    /// assert_eq!(state.observe(&scenario, 0).unwrap(), out.obs[Species::Rover][..dim]);
    /// ```
    pub fn observe(&self, scenario: &Scenario, agent: usize) -> Option<Vec<f32>> {
        let me = self.agents.get(agent)?;
        let species_agents = |s: Species| self.agents.iter().filter(move |a| a.species == s);
        let columns = PerSpecies::from_fn(|s| {
            let x: Vec<f32> = species_agents(s).map(|a| a.x).collect();
            let y: Vec<f32> = species_agents(s).map(|a| a.y).collect();
            let active: Vec<bool> = species_agents(s).map(|a| a.active).collect();
            (x, y, active)
        });
        let poi_x: Vec<f32> = self.pois.iter().map(|p| p.x).collect();
        let poi_y: Vec<f32> = self.pois.iter().map(|p| p.y).collect();
        let poi_ground: Vec<f32> = self
            .pois
            .iter()
            .map(|p| if p.hidden() { -1.0 } else { p.value })
            .collect();
        let poi_channel: Vec<usize> = self.pois.iter().map(|p| p.kind().channel()).collect();
        let scene = Scene {
            agents: PerSpecies::from_fn(|s| Seen {
                x: &columns[s].0,
                y: &columns[s].1,
                active: &columns[s].2,
            }),
            poi_x: &poi_x,
            poi_y: &poi_y,
            poi_ground: &poi_ground,
            poi_channel: &poi_channel,
            position: scenario
                .observe_position
                .then_some((scenario.world.width, scenario.world.height)),
        };
        let sensing = Sensing {
            species: me.species,
            index: self.agents[..agent]
                .iter()
                .filter(|a| a.species == me.species)
                .count(),
            radius: me.radius,
            energy: me.energy,
        };
        let mut out = vec![0.0; scenario.obs_dim(me.species)];
        match me.species {
            Species::Drone => scene.drone_obs(&sensing, &mut out),
            _ => {
                let mut d2 = Vec::with_capacity(poi_x.len());
                scene.poi_d2(&sensing, &mut d2);
                scene.density_obs(&sensing, &d2, &mut out);
            }
        }
        Some(out)
    }

    /// Each POI's score s_k on this state (eq. 8), recomputed from the recorded positions,
    /// radii and values alone: what `mcaa bag eval` checks a recording's `best_score` and
    /// `team_fitness` against. `require_comms` is the scenario's.
    pub fn poi_scores(&self, require_comms: bool) -> Vec<f32> {
        let d2 = |a: &AgentState, p: &PoiState| {
            let (dx, dy) = (p.x - a.x, p.y - a.y);
            dx * dx + dy * dy
        };
        let mut in_range: Vec<(f32, u32)> = Vec::new();
        self.pois
            .iter()
            .map(|p| {
                if !p.capturable() {
                    return 0.0;
                }
                in_range.clear();
                let rovers = self.agents.iter().filter(|a| a.species == Species::Rover);
                for (j, a) in rovers.enumerate() {
                    let dd = d2(a, p);
                    if a.active && dd <= a.radius * a.radius {
                        in_range.push((dd.sqrt(), j as u32));
                    }
                }
                let c = p.coupling as usize;
                if c == 0 || in_range.len() < c {
                    return 0.0;
                }
                let covered = self.agents.iter().any(|a| {
                    a.species == Species::Comms && a.active && d2(a, p) <= a.radius * a.radius
                });
                if require_comms && !covered {
                    return 0.0;
                }
                crate::score::capture_score(p.value, c, &mut in_range)
            })
            .collect()
    }
}
