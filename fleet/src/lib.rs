//! Real fleets: what carries a trained team onto robots that have poses, not a simulator's world
//! state. This crate holds the parts that need no DDS, each testable alone: the fleet file
//! ([`FleetFile`]: robots to slots, pose sources, limits, safety margins, POIs) and the arena's
//! frame ([`MapFrame`]: `map` metres to world units). A robot's observation is built by
//! env_sim's own sensor code from a state made of poses (`env_sim::EnvState::observe`).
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
//! let e = FleetFile::from_yaml(&text.replace("rover_0", "rover_99"), "lab.yaml").unwrap_err();
//! assert_eq!(e.field(), Some("robots[0].slot"));
//! assert_eq!(
//!     e.to_string(),
//!     "fleet `lab.yaml`: field `robots[0].slot`: \"rover_99\": scenario `loose` has 10 rover slots"
//! );
//! ```

mod error;
mod file;
mod frames;

pub use error::{Error, Result};
pub use file::{Base, Command, FleetFile, FleetPoi, Limits, PoiSource, PoseSource, Robot, Safety};
pub use frames::{MapFrame, wrap_angle};
