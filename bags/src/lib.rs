//! MCAP / rosbag2 episode recordings (filled by the bags issue).
//!
//! This crate is a placeholder in the workspace layout only: it exports nothing yet, so nothing
//! can mistake it for a working component.
