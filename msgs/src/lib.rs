//! The ROS 2 messages of mcaa, the standard ones they use, and their CDR encoding.
//!
//! The `.msg` files of `msgs/msg/` (the ROS 2 package `mcaa_msgs`, which colcon builds for rclpy
//! and rclcpp users) are the source of truth: each Rust type here is declared once, by the
//! [`message!`] macro, and a test parses the `.msg` files and checks the fields (names, order,
//! types) against the Rust declarations, so they cannot drift. The wire format is ROS 2's: CDR
//! little-endian behind a 4-byte encapsulation header, fields in `.msg` order; DDS topic
//! `rt/<name>`, DDS type `mcaa_msgs::msg::dds_::<Type>_`.
//!
//! ```
//! use msgs::mcaa_msgs::{AgentAction, species};
//! use msgs::{RosMessage, cdr};
//!
//! let action = AgentAction {
//!     agent_id: "rover_3".into(),
//!     step: 7,
//!     data: vec![1.0, -0.5, 4.0],
//!     ..Default::default()
//! };
//! let bytes = cdr::encode(&action).unwrap();
//! assert_eq!(&bytes[..4], &[0, 1, 0, 0]); // CDR little-endian
//! assert_eq!(cdr::decode::<AgentAction>(&bytes).unwrap(), action);
//! assert_eq!(AgentAction::TYPE_NAME, "mcaa_msgs/msg/AgentAction");
//! assert_eq!(species::ROVER, 0);
//! ```
//!
//! The one rule for `species`: on the wire (topics, bags) it is a `uint8` with the constants of
//! the `.msg` (`ROVER = 0`, `DRONE = 1`, `COMMS = 2`); in JSON (`mcaa simulate --dump`, reports)
//! it is the species' name (`"rover"`, `"drone"`, `"comms"`).

pub mod cdr;
mod convert;
mod error;
mod frame;
pub mod markers;
mod message;
pub mod services;
mod standard;
pub mod topics;
pub mod type_hash;

pub use convert::{sim_time, state_from_msg, state_to_msg};
pub use error::Error;
pub use frame::{Frame, FrameMessage, FrameRef, TopicName};
pub use message::{Field, MessageDef, RosMessage, RosType, dds_type_name};
pub use services::{RosService, ServicePart, lifecycle_msgs, mcaa_srv, std_srvs};
pub use standard::{
    builtin_interfaces, geometry_msgs, nav_msgs, rosgraph_msgs, sensor_msgs, std_msgs,
    visualization_msgs,
};

/// The messages of the `mcaa_msgs` package.
pub mod mcaa_msgs {
    use crate::builtin_interfaces::Time;
    use crate::message;
    use crate::std_msgs::Header;

    /// The `species` constants of `AgentObservation.msg` and `AgentState.msg`.
    pub mod species {
        pub const ROVER: u8 = 0;
        pub const DRONE: u8 = 1;
        pub const COMMS: u8 = 2;

        /// The wire constant of a species (its index in `Species::ALL`).
        pub fn of(s: env_sim::Species) -> u8 {
            s.index() as u8
        }

        /// The species of a wire constant; `None` for an unknown one.
        pub fn from_wire(v: u8) -> Option<env_sim::Species> {
            env_sim::Species::ALL.get(v as usize).copied()
        }
    }

    message! {
        /// What the simulator shows one agent on one state (`/<agent_id>/observation`).
        "mcaa_msgs", AgentObservation, file "AgentObservation.msg" {
            header: Header,
            agent_id: String,
            species: u8,
            step: u32,
            data: Vec<f32>,
            done: bool,
        }
    }

    message! {
        /// One agent's answer to the observation of `step` (`/<agent_id>/action`).
        "mcaa_msgs", AgentAction, file "AgentAction.msg" {
            header: Header,
            agent_id: String,
            step: u32,
            data: Vec<f32>,
        }
    }

    message! {
        /// One agent inside [`EnvState`].
        "mcaa_msgs", AgentState, file "AgentState.msg" {
            agent_id: String,
            species: u8,
            x: f32,
            y: f32,
            z: f32,
            radius: f32,
            energy: f32,
            settled: bool,
            active: bool,
        }
    }

    message! {
        /// One point of interest inside [`EnvState`].
        "mcaa_msgs", PoiState, file "PoiState.msg" {
            id: u32,
            timed: bool,
            low_power: bool,
            x: f32,
            y: f32,
            value: f32,
            coupling: u32,
            detected: bool,
            best_score: f32,
        }
    }

    message! {
        /// The whole world on one state (`/env/state`).
        "mcaa_msgs", EnvState, file "EnvState.msg" {
            header: Header,
            episode: u32,
            step: u32,
            agents: Vec<AgentState>,
            pois: Vec<PoiState>,
            team_fitness: f64,
        }
    }

    message! {
        /// The learner after each ecological step (`/learner/progress`).
        "mcaa_msgs", TrainingProgress, file "TrainingProgress.msg" {
            header: Header,
            iteration: u32,
            species: Vec<String>,
            mu: Vec<f32>,
            archive_sizes: Vec<u32>,
            best_team_fitness: f64,
            mean_team_fitness: f64,
        }
    }

    impl Header {
        /// A header in the `world` frame at `stamp`.
        pub fn world(stamp: Time) -> Header {
            Header {
                stamp,
                frame_id: "world".into(),
            }
        }
    }

    /// Every message type of the package, by name, with its `.msg` file's text.
    pub fn definitions() -> Vec<(&'static str, String)> {
        use crate::RosMessage;
        vec![
            (AgentObservation::TYPE_NAME, AgentObservation::definition()),
            (AgentAction::TYPE_NAME, AgentAction::definition()),
            (AgentState::TYPE_NAME, AgentState::definition()),
            (PoiState::TYPE_NAME, PoiState::definition()),
            (EnvState::TYPE_NAME, EnvState::definition()),
            (TrainingProgress::TYPE_NAME, TrainingProgress::definition()),
        ]
    }
}
