//! The `mcaa` binary from the outside, one test binary (one link) for all: `simulate` and its
//! dump replayed rule by rule, `ppo`, `train` (killed anywhere and resumed), `launch` over DDS,
//! the bags (recorded, read by outside readers, replayed, recovered, evaluated, drawn).

mod bags;
mod common;
mod demo;
#[path = "../support/domain.rs"]
mod domain;
mod dump_rules;
mod experiment;
mod fleet;
mod launch;
mod launch_files;
mod ppo;
mod python_peer;
mod python_pkg;
mod rclpy_msgs;
mod rclpy_peer;
mod ros_lifecycle;
mod simulate;
mod train;
