//! Scenarios: the world, the team, the energies and the POIs of an experiment, as TOML.
//!
//! Every number the spec marks *default* lives here, never as a constant in the simulator. A file
//! is checked completely before any work starts: an unknown field, a bad number or a POI that the
//! default team can never capture is refused with the field's path and the reason.

use crate::error::{Error, Result};
use crate::poi::PoiKind;
use crate::species::Species;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The presets shipped with the crate, by name.
pub const PRESETS: [(&str, &str); 6] = [
    ("loose", include_str!("../scenarios/loose.toml")),
    ("tight-3", include_str!("../scenarios/tight-3.toml")),
    ("tight-5", include_str!("../scenarios/tight-5.toml")),
    ("tight-7", include_str!("../scenarios/tight-7.toml")),
    ("adapt", include_str!("../scenarios/adapt.toml")),
    ("classic", include_str!("../scenarios/classic.toml")),
];

/// The old name of a scenario refusal, now [`Error`].

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Default run seed of `simulate` and `train` when none is given on the command line.
    #[serde(default)]
    pub seed: u64,
    /// Steps per episode; states 0..=steps are scored.
    #[serde(default = "default_steps")]
    pub steps: u32,
    /// Whether observations end with the agent's own position (x / W, y / H).
    #[serde(default = "yes")]
    pub observe_position: bool,
    /// Whether a capture needs a comms station covering the POI.
    #[serde(default = "yes")]
    pub require_comms: bool,
    #[serde(default)]
    pub world: World,
    /// The default team: used by built-in policies, fixed-composition baselines and validation.
    #[serde(default)]
    pub team: TeamSpec,
    /// Fixed start positions of the first agents of each species; the rest start at random in the
    /// start square.
    #[serde(default)]
    pub start: StartPositions,
    #[serde(default)]
    pub rover: RoverSpec,
    #[serde(default)]
    pub drone: DroneSpec,
    /// The POIs of a single-stage scenario. Empty when `stages` is given.
    #[serde(default)]
    pub pois: Vec<PoiGroup>,
    /// The stages of a changing scenario (`adapt`); each has its own POIs.
    #[serde(default)]
    pub stages: Vec<Stage>,
    /// Ecological steps per stage of a staged scenario.
    #[serde(default = "default_stage_length")]
    pub stage_length: u32,
    /// On a stage of a staged scenario ([`Scenario::stage`]): the POIs of every stage, which
    /// are constants of the scenario its agents may know ([`Scenario::poi_values`]). Empty
    /// otherwise; never written.
    #[serde(skip)]
    pub every_stage_pois: Vec<PoiGroup>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    #[serde(default = "default_side")]
    pub width: f32,
    #[serde(default = "default_side")]
    pub height: f32,
    /// Agents start uniformly in the central square of this side; POIs are placed outside it.
    #[serde(default = "default_start_square")]
    pub start_square: f32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamSpec {
    #[serde(default)]
    pub rovers: usize,
    #[serde(default)]
    pub drones: usize,
    #[serde(default)]
    pub comms: usize,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartPositions {
    #[serde(default)]
    pub rovers: Vec<[f32; 2]>,
    #[serde(default)]
    pub drones: Vec<[f32; 2]>,
    #[serde(default)]
    pub comms: Vec<[f32; 2]>,
}

impl StartPositions {
    pub fn of(&self, s: Species) -> &[[f32; 2]] {
        match s {
            Species::Rover => &self.rovers,
            Species::Drone => &self.drones,
            Species::Comms => &self.comms,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoverSpec {
    #[serde(default = "default_rover_energy")]
    pub start_energy: f32,
    /// No energy is spent and the energy fraction reads 1 (the classic rover domain).
    #[serde(default)]
    pub unlimited_energy: bool,
    /// Observation radius in state 0.
    #[serde(default = "default_rover_radius")]
    pub initial_radius: f32,
    /// When set, the radius never changes and the `o` action is ignored (the classic domain).
    #[serde(default)]
    pub fixed_radius: Option<f32>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DroneSpec {
    #[serde(default = "default_drone_energy")]
    pub start_energy: f32,
    #[serde(default)]
    pub unlimited_energy: bool,
}

/// A group of POIs that share value, coupling and variant. Placed at random outside the start
/// square for each episode seed, unless `positions` fixes them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoiGroup {
    pub count: usize,
    pub value: f32,
    #[serde(default = "one")]
    pub coupling: u32,
    /// Value at state t is max(V - t, 0).
    #[serde(default)]
    pub timed: bool,
    /// Capturable only once detected.
    #[serde(default)]
    pub low_power: bool,
    /// Fixed positions, one per POI of the group.
    #[serde(default)]
    pub positions: Option<Vec<[f32; 2]>>,
}

impl PoiGroup {
    /// The sensed kind of its POIs ([`PoiKind::of`]).
    pub fn kind(&self) -> PoiKind {
        PoiKind::of(self.timed, self.low_power)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    #[serde(default)]
    pub name: String,
    pub pois: Vec<PoiGroup>,
}

fn yes() -> bool {
    true
}
fn one() -> u32 {
    1
}
fn default_steps() -> u32 {
    60
}
fn default_stage_length() -> u32 {
    30
}
fn default_side() -> f32 {
    50.0
}
fn default_start_square() -> f32 {
    10.0
}
fn default_rover_energy() -> f32 {
    150.0
}
fn default_drone_energy() -> f32 {
    100.0
}
fn default_rover_radius() -> f32 {
    3.0
}

impl Default for World {
    fn default() -> Self {
        World {
            width: default_side(),
            height: default_side(),
            start_square: default_start_square(),
        }
    }
}

impl Default for TeamSpec {
    fn default() -> Self {
        TeamSpec {
            rovers: 10,
            drones: 6,
            comms: 4,
        }
    }
}

impl Default for RoverSpec {
    fn default() -> Self {
        RoverSpec {
            start_energy: default_rover_energy(),
            unlimited_energy: false,
            initial_radius: default_rover_radius(),
            fixed_radius: None,
        }
    }
}

impl Default for DroneSpec {
    fn default() -> Self {
        DroneSpec {
            start_energy: default_drone_energy(),
            unlimited_energy: false,
        }
    }
}

impl TeamSpec {
    pub fn new(rovers: usize, drones: usize, comms: usize) -> Self {
        TeamSpec {
            rovers,
            drones,
            comms,
        }
    }

    pub fn count(&self, s: Species) -> usize {
        match s {
            Species::Rover => self.rovers,
            Species::Drone => self.drones,
            Species::Comms => self.comms,
        }
    }

    pub fn total(&self) -> usize {
        self.rovers + self.drones + self.comms
    }

    /// A team of `n` agents of one species alone (island rollouts).
    pub fn only(s: Species, n: usize) -> Self {
        let mut t = TeamSpec::new(0, 0, 0);
        match s {
            Species::Rover => t.rovers = n,
            Species::Drone => t.drones = n,
            Species::Comms => t.comms = n,
        }
        t
    }
}

impl Scenario {
    /// A preset by name, or a TOML file by path.
    pub fn load(name_or_path: &str) -> Result<Scenario> {
        if let Some((_, text)) = PRESETS.iter().find(|(n, _)| *n == name_or_path) {
            return Scenario::from_toml(text, name_or_path);
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            return Err(Error::Unknown {
                name: name_or_path.into(),
            });
        }
        let text = std::fs::read_to_string(path).map_err(|source| Error::Read {
            source_name: name_or_path.into(),
            source,
        })?;
        Scenario::from_toml(&text, name_or_path)
    }

    /// Parse and validate TOML text; `source_name` names it in errors.
    pub fn from_toml(text: &str, source_name: &str) -> Result<Scenario> {
        let scenario: Scenario = toml::from_str(text).map_err(|source| Error::Toml {
            source_name: source_name.into(),
            field: source
                .span()
                .map(|span| toml_field_at(text, span.start))
                .unwrap_or_else(|| "(file)".into()),
            source: Box::new(source),
        })?;
        scenario.validate_as(source_name)?;
        Ok(scenario)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// The built-in scenarios' names, in the order `mcaa` lists them.
    pub fn presets() -> impl Iterator<Item = &'static str> {
        PRESETS.iter().map(|(n, _)| *n)
    }

    pub fn is_staged(&self) -> bool {
        !self.stages.is_empty()
    }

    pub fn stage_count(&self) -> usize {
        self.stages.len().max(1)
    }

    /// The single-stage scenario of stage `index` (0-based); a scenario without stages is its own
    /// stage 0.
    pub fn stage(&self, index: usize) -> Result<Scenario> {
        if !self.is_staged() && index == 0 {
            return Ok(self.clone());
        }
        let stage = self.stages.get(index).ok_or_else(|| Error::NoSuchStage {
            scenario: self.name.clone(),
            index,
            stages: self.stages.len(),
        })?;
        let mut s = self.clone();
        s.pois = stage.pois.clone();
        s.every_stage_pois = self.stages.iter().flat_map(|st| st.pois.clone()).collect();
        s.stages.clear();
        if !stage.name.is_empty() {
            s.name = format!("{}/{}", self.name, stage.name);
        }
        Ok(s)
    }

    /// Each POI kind's base value (by [`PoiKind::index`]), its largest over every stage of the
    /// scenario; 0 for a kind it never holds. A constant its agents may know: the same on every
    /// stage, so that a policy's inputs mean the same whichever stage it was made on.
    pub fn poi_values(&self) -> [f32; PoiKind::COUNT] {
        let mut values = [0.0f32; PoiKind::COUNT];
        let staged = self.stages.iter().flat_map(|st| &st.pois);
        for g in self.pois.iter().chain(staged).chain(&self.every_stage_pois) {
            let k = g.kind().index();
            values[k] = values[k].max(g.value);
        }
        values
    }

    /// The largest coupling of any POI over every stage of the scenario (1 without POIs): the
    /// size of the packs a team's rovers travel in, the same on every stage for the reason
    /// [`Scenario::poi_values`] gives.
    pub fn max_coupling(&self) -> u32 {
        let staged = self.stages.iter().flat_map(|st| &st.pois);
        self.pois
            .iter()
            .chain(staged)
            .chain(&self.every_stage_pois)
            .map(|g| g.coupling)
            .max()
            .unwrap_or(1)
            .max(1)
    }

    pub fn poi_count(&self) -> usize {
        self.pois.iter().map(|g| g.count).sum()
    }

    pub fn obs_dim(&self, s: Species) -> usize {
        s.obs_dim(self.observe_position)
    }

    pub fn start_energy(&self, s: Species) -> Option<f32> {
        match s {
            Species::Rover if !self.rover.unlimited_energy => Some(self.rover.start_energy),
            Species::Drone if !self.drone.unlimited_energy => Some(self.drone.start_energy),
            _ => None,
        }
    }

    /// Checks every field; refuses the first problem with its field path and the reason
    /// ([`Error::Field`], the scenario named by its `name`).
    pub fn validate(&self) -> Result<()> {
        self.validate_as(&self.name)
    }

    /// [`Scenario::validate`], the refusal naming `source_name`.
    fn validate_as(&self, source_name: &str) -> Result<()> {
        let err = |f: &str, r: String| Err(Error::refused(source_name, f, r));
        if self.name.trim().is_empty() {
            return err("name", "must not be empty".into());
        }
        if self.steps == 0 || self.steps > 100_000 {
            return err("steps", format!("{} is not in 1..=100000", self.steps));
        }
        for (f, v) in [
            ("world.width", self.world.width),
            ("world.height", self.world.height),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(f, format!("{v} must be a positive number"));
            }
        }
        let side = self.world.width.min(self.world.height);
        let sq = self.world.start_square;
        if !(sq.is_finite() && sq > 0.0 && sq < side) {
            return err(
                "world.start_square",
                format!("{sq} must be positive and smaller than the world's shorter side {side}"),
            );
        }
        if self.team.total() == 0 {
            return err("team", "the default team has no agents".into());
        }
        if self.team.rovers == 0 {
            return err(
                "team.rovers",
                "the default team has no rover, so no POI can ever be captured".into(),
            );
        }
        if self.require_comms && self.team.comms == 0 {
            return err(
                "team.comms",
                "require_comms is true but the default team has no comms station, so no POI can ever be captured".into(),
            );
        }
        for sp in Species::ALL {
            let field = match sp {
                Species::Rover => "start.rovers",
                Species::Drone => "start.drones",
                Species::Comms => "start.comms",
            };
            for (j, p) in self.start.of(sp).iter().enumerate() {
                if !self.inside(*p) {
                    return Err(Error::refused(
                        source_name,
                        format!("{field}[{j}]"),
                        format!(
                            "{p:?} lies outside the {}x{} world",
                            self.world.width, self.world.height
                        ),
                    ));
                }
            }
        }
        for (f, v) in [
            ("rover.start_energy", self.rover.start_energy),
            ("drone.start_energy", self.drone.start_energy),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(f, format!("{v} must be a positive number"));
            }
        }
        let (lo, hi) = (
            Species::Rover.action_low()[2],
            Species::Rover.action_high()[2],
        );
        let r0 = self.rover.initial_radius;
        if !(r0.is_finite() && (lo..=hi).contains(&r0)) {
            return err(
                "rover.initial_radius",
                format!("{r0} is not in [{lo}, {hi}]"),
            );
        }
        if let Some(r) = self.rover.fixed_radius
            && !(r.is_finite() && r > 0.0)
        {
            return err(
                "rover.fixed_radius",
                format!("{r} must be a positive number"),
            );
        }
        if self.is_staged() {
            if !self.pois.is_empty() {
                return err(
                    "pois",
                    "a staged scenario keeps its POIs in stages[].pois, not here".into(),
                );
            }
            if self.stage_length == 0 {
                return err("stage_length", "must be at least 1".into());
            }
            for (i, st) in self.stages.iter().enumerate() {
                self.validate_pois(source_name, &st.pois, &format!("stages[{i}].pois"))?;
            }
        } else {
            self.validate_pois(source_name, &self.pois, "pois")?;
        }
        Ok(())
    }

    fn inside(&self, p: [f32; 2]) -> bool {
        p[0].is_finite()
            && p[1].is_finite()
            && (0.0..=self.world.width).contains(&p[0])
            && (0.0..=self.world.height).contains(&p[1])
    }

    fn validate_pois(&self, source_name: &str, groups: &[PoiGroup], path: &str) -> Result<()> {
        if groups.iter().map(|g| g.count).sum::<usize>() == 0 {
            return Err(Error::refused(
                source_name,
                path,
                "there are no POIs".into(),
            ));
        }
        for (i, g) in groups.iter().enumerate() {
            let f = |name: &str| format!("{path}[{i}].{name}");
            if !(g.value.is_finite() && g.value > 0.0) {
                return Err(Error::refused(
                    source_name,
                    f("value"),
                    format!("{} must be a positive number", g.value),
                ));
            }
            if g.coupling == 0 {
                return Err(Error::refused(
                    source_name,
                    f("coupling"),
                    "must be at least 1".into(),
                ));
            }
            if g.coupling as usize > self.team.rovers {
                return Err(Error::refused(
                    source_name,
                    f("coupling"),
                    format!(
                        "{} is larger than the default team's {} rovers, so these POIs can never be captured",
                        g.coupling, self.team.rovers
                    ),
                ));
            }
            if let Some(ps) = &g.positions {
                if ps.len() != g.count {
                    return Err(Error::refused(
                        source_name,
                        f("positions"),
                        format!("{} positions given for count = {}", ps.len(), g.count),
                    ));
                }
                for (j, p) in ps.iter().enumerate() {
                    if !self.inside(*p) {
                        return Err(Error::refused(
                            source_name,
                            format!("{path}[{i}].positions[{j}]"),
                            format!(
                                "{p:?} lies outside the {}x{} world",
                                self.world.width, self.world.height
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

/// Names the TOML key around a byte offset (`table.key (line N)`), for parse errors that only
/// carry a span. Shared with the learner's training config.
pub fn toml_field_at(text: &str, offset: usize) -> String {
    let before = &text[..offset.min(text.len())];
    let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
    let line_end = text[line_start..]
        .find('\n')
        .map(|i| line_start + i)
        .unwrap_or(text.len());
    let line = text[line_start..line_end].trim();
    let table = before
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').to_string());
    let key = line.split('=').next().unwrap_or("").trim();
    let line_no = before.matches('\n').count() + 1;
    match (table, key.is_empty() || key.starts_with('[')) {
        (Some(t), false) => format!("{t}.{key} (line {line_no})"),
        (None, false) => format!("{key} (line {line_no})"),
        (Some(t), true) => format!("{t} (line {line_no})"),
        (None, true) => format!("line {line_no}"),
    }
}
