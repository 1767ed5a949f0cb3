//! The fleet file (YAML): which robot plays which slot of the bundle, how its pose arrives, the
//! arena's frame, the motion limits, the safety margins, the POIs. Checked whole before any
//! robot moves; a refusal names the field's path (`robots[2].slot`) and the reason.
//!
//! ```yaml
//! scenario: loose                 # the scenario the bundle was trained on
//! frame: { id: map, origin: [0.0, 0.0], metres_per_unit: 0.1, yaw: 0.0 }
//! step_period: 1.0                # seconds of wall time per policy step
//! control_rate: 20.0              # Hz of the waypoint controller
//! pose_source: odometry           # odometry (/<robot>/odom) or mocap (/<robot>/pose)
//! command: twist                  # twist or twist_stamped on /<robot>/cmd_vel
//! robots:
//!   - { name: robot7, slot: rover_0, base: unicycle, battery: true }
//!   - { name: relay1, slot: comms_0, base: holonomic, pose_source: mocap }
//! limits:
//!   unicycle: { linear: 0.5, angular: 2.0, linear_accel: 1.0, angular_accel: 4.0 }
//!   holonomic: { linear: 0.5, linear_accel: 1.0 }
//! safety: { geofence: [[0.0, 0.0], [5.0, 5.0]], min_separation: 0.3, pose_timeout: 0.5 }
//! pois:                           # in map metres; or `pois: { seed: 5000000 }`
//!   - { position: [1.0, 2.5], value: 10.0, kind: vanilla, coupling: 1 }
//! detections:                     # optional: POIs a detector adds while the team plays
//!   { capacity: 8, value: 10.0, kind: vanilla, coupling: 1, merge_within: 0.3 }
//! ```

use crate::error::{Error, Result};
use crate::frames::MapFrame;
use env_sim::{PoiKind, Scenario, Species};
use yaml_rust2::Yaml;

/// How a robot's pose arrives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseSource {
    /// `nav_msgs/Odometry` on `/<robot>/odom`.
    Odometry,
    /// `geometry_msgs/PoseStamped` on `/<robot>/pose`, from motion capture.
    Mocap,
}

/// What the controller publishes on `/<robot>/cmd_vel`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// `geometry_msgs/Twist`.
    Twist,
    /// `geometry_msgs/TwistStamped` (Nav2's default in Jazzy).
    TwistStamped,
}

/// How a base moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Base {
    /// Forward speed and turn rate (a differential drive).
    Unicycle,
    /// Any planar velocity (omni wheels, a multirotor in the plane).
    Holonomic,
}

/// A base's velocity and acceleration limits (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// m/s.
    pub linear: f64,
    /// rad/s (unicycle bases).
    pub angular: f64,
    /// m/s^2.
    pub linear_accel: f64,
    /// rad/s^2 (unicycle bases).
    pub angular_accel: f64,
}

/// The margins every command is filtered by.
#[derive(Clone, Debug, PartialEq)]
pub struct Safety {
    /// The rectangle (`map`, metres: min corner, max corner) no robot may leave.
    pub geofence: Option<[[f64; 2]; 2]>,
    /// Metres kept between any two robots.
    pub min_separation: f64,
    /// Seconds after which a robot's pose is stale: it gets zero velocity and counts as
    /// inactive until a fresh pose comes.
    pub pose_timeout: f64,
    /// Seconds between a command sent and its effect on the base (the drivers' and the
    /// network's), which the safety filter looks ahead by, beside each pose's own age.
    pub command_latency: f64,
    /// Metres a pose may be off (a few standard deviations of the odometry's or motion
    /// capture's noise): the filter keeps that much more from every other robot and every wall.
    pub pose_uncertainty: f64,
}

/// One robot of the fleet.
#[derive(Clone, Debug, PartialEq)]
pub struct Robot {
    /// Its ROS name: its topics are `/<name>/odom`, `/<name>/cmd_vel`, ...
    pub name: String,
    /// The bundle slot it plays (`rover_0`, `comms_1`).
    pub slot: String,
    pub species: Species,
    /// `base:`; unicycle for rovers and stations, holonomic for drones when not given.
    pub base: Base,
    pub pose_source: PoseSource,
    /// Whether it reads `sensor_msgs/BatteryState` on `/<name>/battery_state` for the energy
    /// its policy sees (else the simulator's energy model counts it down).
    pub battery: bool,
}

/// A POI the fleet knows of: in `map` metres.
#[derive(Clone, Debug, PartialEq)]
pub struct FleetPoi {
    pub position: [f64; 2],
    pub value: f32,
    pub kind: PoiKind,
    pub coupling: u32,
}

/// Where the POIs come from.
#[derive(Clone, Debug, PartialEq)]
pub enum PoiSource {
    /// Listed in the file.
    Listed(Vec<FleetPoi>),
    /// Placed as the scenario places them for this episode seed (the simulator's POIs, so a
    /// fleet run compares with `mcaa simulate` on the same seed).
    Seed(u64),
}

/// POIs a detector reports live (`geometry_msgs/PointStamped` on `/fleet/poi_detections`, in
/// the fleet's frame), each one of this kind, value and coupling, up to `capacity` of them: the
/// team's episode holds that many slots back from the start, worth nothing until a report
/// places one.
#[derive(Clone, Debug, PartialEq)]
pub struct Detections {
    pub capacity: usize,
    pub value: f32,
    pub kind: PoiKind,
    pub coupling: u32,
    /// Metres: a report this close to a POI already known is that POI, seen again.
    pub merge_within: f64,
}

/// The most POIs a fleet file may hold back for detections.
pub const MAX_DETECTIONS: usize = 64;

/// A checked fleet file.
#[derive(Clone, Debug, PartialEq)]
pub struct FleetFile {
    pub scenario: Scenario,
    pub frame: MapFrame,
    pub step_period: f64,
    pub control_rate: f64,
    pub command: Command,
    pub robots: Vec<Robot>,
    pub unicycle: Limits,
    pub holonomic: Limits,
    pub safety: Safety,
    pub pois: PoiSource,
    pub detections: Option<Detections>,
}

impl FleetFile {
    /// Reads and checks the fleet file at `path`.
    pub fn load(path: &std::path::Path) -> Result<FleetFile> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Read {
            source_name: name.clone(),
            source,
        })?;
        FleetFile::from_yaml(&text, &name)
    }

    /// Checks `text`; `source_name` names it in errors.
    pub fn from_yaml(text: &str, source_name: &str) -> Result<FleetFile> {
        let docs = yaml_rust2::YamlLoader::load_from_str(text).map_err(|source| Error::Yaml {
            source_name: source_name.into(),
            source,
        })?;
        let empty = Yaml::Hash(Default::default());
        let root = Field {
            y: docs.first().unwrap_or(&empty),
            path: String::new(),
            source: source_name,
        };
        root.keys(&[
            "scenario",
            "frame",
            "step_period",
            "control_rate",
            "pose_source",
            "command",
            "robots",
            "limits",
            "safety",
            "pois",
            "detections",
        ])?;
        let scenario_name = root.req("scenario")?.string()?;
        let scenario = Scenario::load(&scenario_name).map_err(|source| Error::Scenario {
            source_name: source_name.into(),
            source,
        })?;
        if scenario.is_staged() {
            return Err(root
                .req("scenario")?
                .refuse("has stages: a fleet plays one scenario, not a staged one"));
        }
        let frame = match root.opt("frame") {
            None => MapFrame::default(),
            Some(f) => {
                f.keys(&["id", "origin", "metres_per_unit", "yaw"])?;
                let d = MapFrame::default();
                MapFrame {
                    frame_id: f.opt("id").map_or(Ok(d.frame_id), |v| v.name())?,
                    origin: f.opt("origin").map_or(Ok(d.origin), |v| v.point())?,
                    metres_per_unit: f
                        .opt("metres_per_unit")
                        .map_or(Ok(d.metres_per_unit), |v| v.positive())?,
                    yaw: f.opt("yaw").map_or(Ok(d.yaw), |v| v.finite())?,
                }
            }
        };
        let step_period = root.opt("step_period").map_or(Ok(1.0), |v| v.positive())?;
        let control_rate = root
            .opt("control_rate")
            .map_or(Ok(20.0), |v| v.positive())?;
        let pose_default = root
            .opt("pose_source")
            .map_or(Ok(PoseSource::Odometry), |v| v.pose_source())?;
        let command = match root.opt("command") {
            None => Command::Twist,
            Some(v) => match v.string()?.as_str() {
                "twist" => Command::Twist,
                "twist_stamped" => Command::TwistStamped,
                other => return Err(v.refuse(&format!("{other:?}: want twist or twist_stamped"))),
            },
        };
        let robots = robots(&root.req("robots")?, &scenario, pose_default)?;
        let (unicycle, holonomic) = limits(root.opt("limits"))?;
        let safety = match root.opt("safety") {
            None => Safety {
                geofence: None,
                min_separation: 0.3,
                pose_timeout: 0.5,
                command_latency: 0.0,
                pose_uncertainty: 0.0,
            },
            Some(s) => {
                s.keys(&[
                    "geofence",
                    "min_separation",
                    "pose_timeout",
                    "command_latency",
                    "pose_uncertainty",
                ])?;
                let geofence = match s.opt("geofence") {
                    None => None,
                    Some(g) => {
                        let corners = g.list()?;
                        if corners.len() != 2 {
                            return Err(g.refuse("want [[min x, min y], [max x, max y]]"));
                        }
                        let (lo, hi) = (corners[0].point()?, corners[1].point()?);
                        if !(lo[0] < hi[0] && lo[1] < hi[1]) {
                            return Err(
                                g.refuse("the first corner must be below and left of the second")
                            );
                        }
                        Some([lo, hi])
                    }
                };
                Safety {
                    geofence,
                    min_separation: s
                        .opt("min_separation")
                        .map_or(Ok(0.3), |v| v.non_negative())?,
                    pose_timeout: s.opt("pose_timeout").map_or(Ok(0.5), |v| v.positive())?,
                    command_latency: s
                        .opt("command_latency")
                        .map_or(Ok(0.0), |v| v.non_negative())?,
                    pose_uncertainty: s
                        .opt("pose_uncertainty")
                        .map_or(Ok(0.0), |v| v.non_negative())?,
                }
            }
        };
        let pois = pois(&root.req("pois")?)?;
        let detections = root.opt("detections").map(|d| detections(&d)).transpose()?;
        Ok(FleetFile {
            scenario,
            frame,
            step_period,
            control_rate,
            command,
            robots,
            unicycle,
            holonomic,
            safety,
            pois,
            detections,
        })
    }

    /// The limits of `base`.
    pub fn limits(&self, base: Base) -> Limits {
        match base {
            Base::Unicycle => self.unicycle,
            Base::Holonomic => self.holonomic,
        }
    }

    /// Checks that the robots' slots are exactly the bundle's `slots` (their agent ids), so
    /// that no slot plays without a robot and no robot without a policy.
    pub fn check_slots(
        &self,
        slots: &[String],
        bundle_name: &str,
    ) -> std::result::Result<(), String> {
        let mut missing: Vec<&str> = slots
            .iter()
            .filter(|s| !self.robots.iter().any(|r| &r.slot == *s))
            .map(String::as_str)
            .collect();
        let mut extra: Vec<&str> = self
            .robots
            .iter()
            .filter(|r| !slots.contains(&r.slot))
            .map(|r| r.slot.as_str())
            .collect();
        missing.sort();
        extra.sort();
        match (missing.is_empty(), extra.is_empty()) {
            (true, true) => Ok(()),
            _ => Err(format!(
                "the fleet does not match bundle `{bundle_name}`: slots without a robot [{}], robots' slots the bundle lacks [{}]",
                missing.join(", "),
                extra.join(", ")
            )),
        }
    }
}

fn robots(list: &Field<'_>, scenario: &Scenario, pose_default: PoseSource) -> Result<Vec<Robot>> {
    let mut out: Vec<Robot> = Vec::new();
    let items = list.list()?;
    if items.is_empty() {
        return Err(list.refuse("a fleet needs at least one robot"));
    }
    for r in items {
        r.keys(&["name", "slot", "base", "pose_source", "battery"])?;
        let name_field = r.req("name")?;
        let name = name_field.name()?;
        if out.iter().any(|o| o.name == name) {
            return Err(name_field.refuse(&format!("{name:?} is named twice")));
        }
        let slot_field = r.req("slot")?;
        let slot = slot_field.string()?;
        let species = slot_species(&slot, scenario).map_err(|why| slot_field.refuse(&why))?;
        if let Some(o) = out.iter().find(|o| o.slot == slot) {
            return Err(slot_field.refuse(&format!("{slot} is already {}'s", o.name)));
        }
        let base = match r.opt("base") {
            // Ground robots drive, multirotors move any way in the plane.
            None if species == Species::Drone => Base::Holonomic,
            None => Base::Unicycle,
            Some(b) => match b.string()?.as_str() {
                "unicycle" => Base::Unicycle,
                "holonomic" => Base::Holonomic,
                other => return Err(b.refuse(&format!("{other:?}: want unicycle or holonomic"))),
            },
        };
        out.push(Robot {
            name,
            slot,
            species,
            base,
            pose_source: r
                .opt("pose_source")
                .map_or(Ok(pose_default), |v| v.pose_source())?,
            battery: r.opt("battery").map_or(Ok(false), |v| v.boolean())?,
        });
    }
    Ok(out)
}

/// The species of slot `slot` (`rover_3`): a species name, `_`, an index.
fn slot_species(slot: &str, scenario: &Scenario) -> std::result::Result<Species, String> {
    let (name, index) = slot
        .rsplit_once('_')
        .ok_or_else(|| format!("{slot:?}: want <species>_<index>, as rover_0"))?;
    let species = Species::ALL
        .into_iter()
        .find(|s| s.name() == name)
        .ok_or_else(|| format!("{slot:?}: no species {name:?} (rover, drone, comms)"))?;
    let index: usize = index
        .parse()
        .map_err(|_| format!("{slot:?}: {index:?} is not an index"))?;
    // Any index: a bundle's team is learned (its composition is the mainland's), so the slots
    // are checked against the bundle's own (`check_slots`), not the scenario's default team.
    let _ = (index, scenario);
    Ok(species)
}

fn limits(field: Option<Field<'_>>) -> Result<(Limits, Limits)> {
    let mut unicycle = Limits {
        linear: 0.5,
        angular: 2.0,
        linear_accel: 1.0,
        angular_accel: 4.0,
    };
    let mut holonomic = Limits {
        linear: 0.5,
        angular: 0.0,
        linear_accel: 1.0,
        angular_accel: 0.0,
    };
    if let Some(f) = field {
        f.keys(&["unicycle", "holonomic"])?;
        if let Some(u) = f.opt("unicycle") {
            u.keys(&["linear", "angular", "linear_accel", "angular_accel"])?;
            unicycle = Limits {
                linear: u
                    .opt("linear")
                    .map_or(Ok(unicycle.linear), |v| v.positive())?,
                angular: u
                    .opt("angular")
                    .map_or(Ok(unicycle.angular), |v| v.positive())?,
                linear_accel: u
                    .opt("linear_accel")
                    .map_or(Ok(unicycle.linear_accel), |v| v.positive())?,
                angular_accel: u
                    .opt("angular_accel")
                    .map_or(Ok(unicycle.angular_accel), |v| v.positive())?,
            };
        }
        if let Some(h) = f.opt("holonomic") {
            h.keys(&["linear", "linear_accel"])?;
            holonomic.linear = h
                .opt("linear")
                .map_or(Ok(holonomic.linear), |v| v.positive())?;
            holonomic.linear_accel = h
                .opt("linear_accel")
                .map_or(Ok(holonomic.linear_accel), |v| v.positive())?;
        }
    }
    Ok((unicycle, holonomic))
}

/// A POI kind by its name (`low-power` or `low_power`).
fn kind(field: &Field<'_>) -> Result<PoiKind> {
    let name = field.string()?;
    PoiKind::from_name(&name.replace('-', "_"))
        .ok_or_else(|| field.refuse(&format!("{name:?}: want vanilla, timed or low_power")))
}

/// A coupling: 1 when absent.
fn coupling(field: Option<Field<'_>>) -> Result<u32> {
    match field {
        None => Ok(1),
        Some(c) => match c.y {
            Yaml::Integer(i) if *i >= 1 && *i <= u32::MAX as i64 => Ok(*i as u32),
            _ => Err(c.refuse("want an integer of at least 1")),
        },
    }
}

fn detections(field: &Field<'_>) -> Result<Detections> {
    field.keys(&["capacity", "value", "kind", "coupling", "merge_within"])?;
    let cap = field.req("capacity")?;
    let capacity = match cap.y {
        Yaml::Integer(i) if *i >= 1 && *i <= MAX_DETECTIONS as i64 => *i as usize,
        _ => {
            return Err(cap.refuse(&format!("want an integer from 1 to {MAX_DETECTIONS}")));
        }
    };
    Ok(Detections {
        capacity,
        value: field.req("value")?.positive()? as f32,
        kind: kind(&field.req("kind")?)?,
        coupling: coupling(field.opt("coupling"))?,
        merge_within: field
            .opt("merge_within")
            .map_or(Ok(0.3), |v| v.non_negative())?,
    })
}

fn pois(field: &Field<'_>) -> Result<PoiSource> {
    if let Yaml::Hash(_) = field.y {
        field.keys(&["seed"])?;
        let seed = field.req("seed")?;
        return match seed.y {
            Yaml::Integer(i) if *i >= 0 => Ok(PoiSource::Seed(*i as u64)),
            _ => Err(seed.refuse("want a non-negative integer")),
        };
    }
    let mut out = Vec::new();
    for p in field.list()? {
        p.keys(&["position", "value", "kind", "coupling"])?;
        let kind = kind(&p.req("kind")?)?;
        let coupling = coupling(p.opt("coupling"))?;
        out.push(FleetPoi {
            position: p.req("position")?.point()?,
            value: p.req("value")?.positive()? as f32,
            kind,
            coupling,
        });
    }
    Ok(PoiSource::Listed(out))
}

/// A YAML node and its path from the root, for errors that name it.
struct Field<'a> {
    y: &'a Yaml,
    path: String,
    source: &'a str,
}

impl<'a> Field<'a> {
    fn refuse(&self, reason: &str) -> Error {
        Error::Field {
            source_name: self.source.into(),
            field: if self.path.is_empty() {
                "(root)".into()
            } else {
                self.path.clone()
            },
            reason: reason.into(),
        }
    }

    fn child(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.into()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    /// Refuses a key outside `known` (a typo must not pass as a default).
    fn keys(&self, known: &[&str]) -> Result<()> {
        let Yaml::Hash(h) = self.y else {
            return Err(self.refuse("want a mapping of fields"));
        };
        for k in h.keys() {
            match k.as_str() {
                Some(k) if known.contains(&k) => {}
                Some(k) => {
                    return Err(Field {
                        y: self.y,
                        path: self.child(k),
                        source: self.source,
                    }
                    .refuse(&format!("unknown field (known: {})", known.join(", "))));
                }
                None => return Err(self.refuse("field names must be strings")),
            }
        }
        Ok(())
    }

    fn opt(&self, key: &str) -> Option<Field<'a>> {
        let Yaml::Hash(h) = self.y else { return None };
        h.get(&Yaml::String(key.into())).map(|y| Field {
            y,
            path: self.child(key),
            source: self.source,
        })
    }

    fn req(&self, key: &str) -> Result<Field<'a>> {
        self.opt(key).ok_or_else(|| {
            Field {
                y: self.y,
                path: self.child(key),
                source: self.source,
            }
            .refuse("missing")
        })
    }

    fn list(&self) -> Result<Vec<Field<'a>>> {
        match self.y {
            Yaml::Array(a) => Ok(a
                .iter()
                .enumerate()
                .map(|(i, y)| Field {
                    y,
                    path: format!("{}[{i}]", self.path),
                    source: self.source,
                })
                .collect()),
            _ => Err(self.refuse("want a list")),
        }
    }

    fn string(&self) -> Result<String> {
        match self.y {
            Yaml::String(s) => Ok(s.clone()),
            _ => Err(self.refuse("want a string")),
        }
    }

    /// A ROS name part: letters, digits and `_`, not starting with a digit.
    fn name(&self) -> Result<String> {
        let s = self.string()?;
        let ok = !s.is_empty()
            && !s.starts_with(|c: char| c.is_ascii_digit())
            && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if ok {
            Ok(s)
        } else {
            Err(self.refuse(&format!("{s:?} is not a ROS name (letters, digits, _)")))
        }
    }

    fn boolean(&self) -> Result<bool> {
        match self.y {
            Yaml::Boolean(b) => Ok(*b),
            _ => Err(self.refuse("want true or false")),
        }
    }

    fn number(&self) -> Result<f64> {
        match self.y {
            Yaml::Real(_) => self.y.as_f64().ok_or_else(|| self.refuse("want a number")),
            Yaml::Integer(i) => Ok(*i as f64),
            _ => Err(self.refuse("want a number")),
        }
    }

    fn finite(&self) -> Result<f64> {
        let v = self.number()?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.refuse(&format!("{v} must be finite")))
        }
    }

    fn positive(&self) -> Result<f64> {
        let v = self.number()?;
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.refuse(&format!("{v} must be a positive number")))
        }
    }

    fn non_negative(&self) -> Result<f64> {
        let v = self.number()?;
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.refuse(&format!("{v} must be zero or more")))
        }
    }

    fn point(&self) -> Result<[f64; 2]> {
        let items = self.list()?;
        if items.len() != 2 {
            return Err(self.refuse("want [x, y]"));
        }
        Ok([items[0].finite()?, items[1].finite()?])
    }

    fn pose_source(&self) -> Result<PoseSource> {
        match self.string()?.as_str() {
            "odometry" => Ok(PoseSource::Odometry),
            "mocap" => Ok(PoseSource::Mocap),
            other => Err(self.refuse(&format!("{other:?}: want odometry or mocap"))),
        }
    }
}
