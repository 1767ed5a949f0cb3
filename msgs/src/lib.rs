//! The mcaa_msgs ROS 2 messages and their CDR encoding (filled by the ROS interface issue).
//!
//! This crate is a placeholder in the workspace layout only: it exports nothing yet, so nothing
//! can mistake it for a working component.
