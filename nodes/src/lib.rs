//! The ROS 2 nodes: simulator, agents, learner (filled by the ROS nodes issue).
//!
//! This crate is a placeholder in the workspace layout only: it exports nothing yet, so nothing
//! can mistake it for a working component.
