//! Real fleets: what carries a trained team onto robots that have poses, not a simulator's world
//! state. This crate holds the parts that need no DDS, each testable alone, in the order a
//! control cycle runs them:
//! - the fleet file ([`FleetFile`]: robots to slots, pose sources, limits, safety margins, POIs)
//!   and the arena's frame ([`MapFrame`]: `map` metres to world units);
//! - the team ([`FleetTeam`]): poses in, the simulator's state and sensors on them
//!   (`EnvBatch::step_to`), the bundle's actions, a [`Goal`] per robot out;
//! - the waypoint controller ([`WaypointController`]): a goal and a pose to a velocity command
//!   within the base's limits;
//! - the safety filter ([`SafetyFilter`]): geofence and separation, barrier certificates;
//! - the control cycle ([`FleetRuntime`]): all of these at each tick, with the watchdog, the
//!   emergency stop and the refusal of bad poses;
//! - kinematic robots ([`KinematicRobot`]) for the wall-time test fleet.
//!
//! The nodes (`mcaa fleet`, `mcaa fleet-sim`) put DDS around them.
//!
//! ```
//! use fleet::{Base, FleetFile, PoiSource};
//!
//! let text = "
//! scenario: loose
//! frame: { origin: [1.0, 1.0], metres_per_unit: 0.1 }
//! robots:
//!   - { name: robot7, slot: rover_0 }
//!   - { name: relay1, slot: comms_0, base: holonomic }
//! pois: { seed: 5000000 }
//! ";
//! let fleet = FleetFile::from_yaml(text, "lab.yaml").unwrap();
//! assert_eq!(fleet.robots[1].base, Base::Holonomic);
//! assert_eq!(fleet.pois, PoiSource::Seed(5000000));
//! // World (10, 0) is 1 m east of the world's origin, itself at (1, 1) in map.
//! assert_eq!(fleet.frame.to_map([10.0, 0.0]), [2.0, 1.0]);
//!
//! // A refusal names the field.
//! let e = FleetFile::from_yaml(&text.replace("rover_0", "rover_x"), "lab.yaml").unwrap_err();
//! assert_eq!(e.field(), Some("robots[0].slot"));
//! assert_eq!(
//!     e.to_string(),
//!     "fleet `lab.yaml`: field `robots[0].slot`: \"rover_x\": \"x\" is not an index"
//! );
//! ```

mod control;
mod error;
mod file;
mod frames;
mod kinematic;
mod runtime;
mod safety;
mod team;

pub use control::{Pose2, Twist2, WaypointController};
pub use error::{Error, Result};
pub use file::{
    Base, Command, Detections, FleetFile, FleetPoi, Limits, MAX_DETECTIONS, PoiSource, PoseSource,
    Robot, Safety,
};
pub use frames::{MapFrame, wrap_angle};
pub use kinematic::KinematicRobot;
pub use runtime::{
    DRIFT, FleetRuntime, JUMP_SLACK, PoseRefusal, RECKONING_ERROR, SETTLE, SafetyLog,
};
pub use safety::{BARRIER_GAIN, Body, SEPARATION_MARGIN, SafetyFilter};
pub use team::{Detection, DetectionRefusal, FleetTeam, Goal, Reading};
