//! Points of interest: what a POI is ([`PoiSpec`]), its sensed kind ([`PoiKind`]), and the rules
//! that depend on its variant, each written once here and called by the simulator, the scripted
//! teams, the recorded states and the pictures.
//!
//! A POI has two independent variant flags: *timed* (its value falls by one per state) and
//! *low-power* (rovers and comms cannot sense it, and it cannot be captured, until it is
//! detected). Its *kind* is what a sensor reports and what a picture colours: one of the three
//! [`PoiKind`]s, low-power before timed before vanilla ([`PoiKind::of`]), so a timed low-power POI
//! is of kind low-power. Adding a kind means a variant of [`PoiKind`] and its place in
//! [`PoiKind::of`], a flag in [`PoiSpec`] (here), in the scenario file (`PoiGroup`) and in the
//! recorded state (`PoiState`, and its message), and whatever the compiler then points at: the
//! `match`es on the kind that pick a colour (`msgs` markers, `bags` pictures). The observation
//! layout (`DENSITY_CHANNELS`), the scripted teams and `simulate`'s split by kind follow.

use crate::scenario::PoiGroup;
use crate::species::Species;
use serde::{Deserialize, Serialize};

/// The sensed kind of a POI. The discriminants are the order of the POI channels in a rover or
/// comms observation (after the three species channels); the names are the scenario file's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoiKind {
    Vanilla = 0,
    Timed = 1,
    LowPower = 2,
}

impl PoiKind {
    pub const ALL: [PoiKind; 3] = [PoiKind::Vanilla, PoiKind::Timed, PoiKind::LowPower];
    /// The number of kinds, for arrays indexed by [`PoiKind::index`].
    pub const COUNT: usize = PoiKind::ALL.len();

    /// `vanilla`, `timed`, `low_power`: the scenario file's flags, and `simulate`'s report.
    pub fn name(self) -> &'static str {
        match self {
            PoiKind::Vanilla => "vanilla",
            PoiKind::Timed => "timed",
            PoiKind::LowPower => "low_power",
        }
    }

    pub fn from_name(name: &str) -> Option<PoiKind> {
        PoiKind::ALL.into_iter().find(|k| k.name() == name)
    }

    pub fn index(self) -> usize {
        self as usize
    }

    /// The kind of a POI with these variant flags: low-power before timed before vanilla. The
    /// one statement of the precedence.
    #[inline]
    pub fn of(timed: bool, low_power: bool) -> PoiKind {
        if low_power {
            PoiKind::LowPower
        } else if timed {
            PoiKind::Timed
        } else {
            PoiKind::Vanilla
        }
    }

    /// The channel of this kind in each quadrant of a density observation (3 vanilla, 4 timed,
    /// 5 low-power): after one channel per species.
    #[inline]
    pub fn channel(self) -> usize {
        Species::ALL.len() + self.index()
    }
}

impl std::fmt::Display for PoiKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Whether rovers and comms cannot sense a POI: low-power and not yet detected. Drones see it.
#[inline]
pub fn hidden(low_power: bool, detected: bool) -> bool {
    low_power && !detected
}

/// Whether a POI can be captured on a state: it has value left and is not [`hidden`]. The
/// batch's scoring and [`EnvState::poi_scores`] (recomputing a recorded state) both ask it.
///
/// [`EnvState::poi_scores`]: crate::EnvState::poi_scores
#[inline]
pub fn capturable(value: f32, low_power: bool, detected: bool) -> bool {
    !(value <= 0.0 || hidden(low_power, detected))
}

/// What does not change about a POI between episodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoiSpec {
    pub base_value: f32,
    pub coupling: u32,
    pub timed: bool,
    pub low_power: bool,
    pub fixed: Option<[f32; 2]>,
}

impl PoiSpec {
    /// POI `j` of scenario group `g`.
    pub fn of_group(g: &PoiGroup, j: usize) -> PoiSpec {
        PoiSpec {
            base_value: g.value,
            coupling: g.coupling,
            timed: g.timed,
            low_power: g.low_power,
            fixed: g.positions.as_ref().map(|ps| ps[j]),
        }
    }

    /// Its value on state `t`: `max(V - t, 0)` when timed, else V.
    #[inline]
    pub fn value_at(&self, t: f32) -> f32 {
        if self.timed {
            (self.base_value - t).max(0.0)
        } else {
            self.base_value
        }
    }

    /// The sensed kind ([`PoiKind::of`]).
    #[inline]
    pub fn kind(&self) -> PoiKind {
        PoiKind::of(self.timed, self.low_power)
    }

    /// Whether rovers and comms cannot sense it yet (`poi::hidden`).
    #[inline]
    pub fn hidden(&self, detected: bool) -> bool {
        hidden(self.low_power, detected)
    }

    /// Whether it can be captured at current value `value` (`poi::capturable`).
    #[inline]
    pub fn capturable(&self, value: f32, detected: bool) -> bool {
        capturable(value, self.low_power, detected)
    }
}
