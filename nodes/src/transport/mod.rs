//! Between DDS and bags, as rosbag2 keeps `rosbag2_transport` apart from its storage and its
//! command line: [`Recorder`] subscribes to topics as discovery finds them and writes what
//! arrives into a bag (`mcaa record`); [`play`] publishes a bag's messages again, paced by
//! their simulation time (`mcaa bag replay`). The commands only parse their flags and draw
//! progress.

mod play;
mod record;
mod wire;

pub use play::{PlayOptions, PlaySummary, play};
pub use record::{RecordOptions, Recorder};
