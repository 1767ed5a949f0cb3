//! The three species of the asymmetric rover domain and what is fixed about each.

use crate::poi::PoiKind;
use serde::{Deserialize, Serialize};
use std::ops::{Index, IndexMut};

/// A kind of agent. The discriminants are the `species` constants of `AgentObservation.msg`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Species {
    Rover = 0,
    Drone = 1,
    Comms = 2,
}

/// Every action has three components (rover: dx, dy, o; drone: dx, dy, dz; comms: dx, dy, settle).
pub const ACTION_DIM: usize = 3;

/// Channels of each quadrant of a rover or comms sensor: one per species (rovers, drones,
/// comms), then one per POI kind ([`PoiKind::channel`]).
pub const DENSITY_CHANNELS: usize = Species::ALL.len() + PoiKind::COUNT;
/// Rover and comms sensors: 4 quadrants x 6 channels, then the energy fraction.
pub const DENSITY_OBS_DIM: usize = 4 * DENSITY_CHANNELS + 1;
/// Drone camera: a 15 x 15 grid of 2-unit cells centred on the drone.
pub const DRONE_GRID: usize = 15;
pub const DRONE_CELL: f32 = 2.0;
/// Half the side of the drone grid: it covers +-15 units, the footprint at the largest height.
pub const DRONE_GRID_HALF: f32 = DRONE_GRID as f32 * DRONE_CELL / 2.0;
/// Drone channels, in observation order.
pub const DRONE_CHANNELS: usize = 4;
pub const DRONE_OBS_DIM: usize = DRONE_GRID * DRONE_GRID * DRONE_CHANNELS + 1;

/// Comms radius while moving and once settled.
pub const COMMS_MOVING_RADIUS: f32 = 5.0;
pub const COMMS_SETTLED_RADIUS: f32 = 15.0;
/// A drone at height dz sees a square of half-width `DRONE_FOOTPRINT_PER_HEIGHT * dz`.
pub const DRONE_FOOTPRINT_PER_HEIGHT: f32 = 5.0;

impl Species {
    pub const ALL: [Species; 3] = [Species::Rover, Species::Drone, Species::Comms];

    pub fn name(self) -> &'static str {
        match self {
            Species::Rover => "rover",
            Species::Drone => "drone",
            Species::Comms => "comms",
        }
    }

    pub fn from_name(name: &str) -> Option<Species> {
        Species::ALL.into_iter().find(|s| s.name() == name)
    }

    pub fn index(self) -> usize {
        self as usize
    }

    /// An action as the simulator applies it: each component clamped into
    /// [`Species::action_low`]..[`Species::action_high`], a non-finite one (a diverged policy, a
    /// malformed message) counting as 0. A fleet turns the clamped move into a waypoint.
    #[inline]
    pub fn clamp_action(self, action: [f32; ACTION_DIM]) -> [f32; ACTION_DIM] {
        let (lo, hi) = (self.action_low(), self.action_high());
        std::array::from_fn(|k| {
            let v = if action[k].is_finite() {
                action[k]
            } else {
                0.0
            };
            v.clamp(lo[k], hi[k])
        })
    }

    /// Lower bounds of the three action components; actions are clamped into them.
    pub fn action_low(self) -> [f32; ACTION_DIM] {
        match self {
            Species::Rover => [-2.0, -2.0, 3.0],
            Species::Drone => [-2.0, -2.0, 1.0],
            Species::Comms => [-2.0, -2.0, 0.0],
        }
    }

    /// Upper bounds of the three action components.
    pub fn action_high(self) -> [f32; ACTION_DIM] {
        match self {
            Species::Rover => [2.0, 2.0, 10.0],
            Species::Drone => [2.0, 2.0, 3.0],
            Species::Comms => [2.0, 2.0, 1.0],
        }
    }

    /// Energy an action costs per step: rover 0.5 o + 0.3 v, drone 0.4 dz + 0.3 v (`setting` is
    /// the radius o or the height dz, `speed` v the length of the clamped move); comms nothing.
    pub fn energy_cost(self, setting: f32, speed: f32) -> f32 {
        match self {
            Species::Rover => 0.5 * setting + 0.3 * speed,
            Species::Drone => 0.4 * setting + 0.3 * speed,
            Species::Comms => 0.0,
        }
    }

    /// The largest radius (rover) or height (drone) an agent can hold at full speed for `steps`
    /// steps on `start_energy`, clamped into the action's range: the setting that lasts the
    /// episode. `None` for comms or unlimited energy.
    pub fn sustainable_setting(self, start_energy: Option<f32>, steps: u32) -> Option<f32> {
        let e0 = start_energy?;
        if self == Species::Comms {
            return None;
        }
        let full_speed = 2.0 * std::f32::consts::SQRT_2;
        let move_cost = self.energy_cost(0.0, full_speed);
        let per_unit = self.energy_cost(1.0, 0.0);
        let s = (e0 / steps.max(1) as f32 - move_cost) / per_unit;
        Some(s.clamp(self.action_low()[2], self.action_high()[2]))
    }

    /// Length of the observation vector, with or without the trailing own position.
    pub fn obs_dim(self, observe_position: bool) -> usize {
        let base = match self {
            Species::Rover | Species::Comms => DENSITY_OBS_DIM,
            Species::Drone => DRONE_OBS_DIM,
        };
        base + if observe_position { 2 } else { 0 }
    }
}

impl std::fmt::Display for Species {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One value per species, indexed by [`Species`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PerSpecies<T>(pub [T; 3]);

impl<T> PerSpecies<T> {
    pub fn from_fn(mut f: impl FnMut(Species) -> T) -> Self {
        PerSpecies([f(Species::Rover), f(Species::Drone), f(Species::Comms)])
    }

    pub fn iter(&self) -> impl Iterator<Item = (Species, &T)> {
        Species::ALL.into_iter().zip(self.0.iter())
    }
}

impl<T> Index<Species> for PerSpecies<T> {
    type Output = T;
    fn index(&self, s: Species) -> &T {
        &self.0[s as usize]
    }
}

impl<T> IndexMut<Species> for PerSpecies<T> {
    fn index_mut(&mut self, s: Species) -> &mut T {
        &mut self.0[s as usize]
    }
}
