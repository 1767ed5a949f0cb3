//! Episode recordings as rosbag2 bags on MCAP, which `ros2 bag`, Foxglove and the Python
//! `rosbags` and `mcap` readers open: [`BagWriter`] and [`EpisodeRecorder`] write them, [`Bag`]
//! reads them, [`recover`] repairs one whose recorder was killed, [`eval()`] re-scores the
//! recorded episodes and [`render`] draws them.
//!
//! ```
//! use bags::{Bag, BagOptions, BagWriter};
//! use msgs::builtin_interfaces::Time;
//! use msgs::rosgraph_msgs::Clock;
//!
//! let dir = std::env::temp_dir().join(format!("bags-doc-{}", std::process::id()));
//! let _ = std::fs::remove_dir_all(&dir);
//! let mut bag = BagWriter::create(&dir, BagOptions::default(), Default::default()).unwrap();
//! for s in 0..3 {
//!     let clock = Clock { clock: Time::from_secs(s) };
//!     bag.write("/clock", &clock, clock.clock).unwrap();
//! }
//! let meta = bag.finish().unwrap();
//! assert_eq!(meta.message_count, 3);
//! assert!(dir.join("metadata.yaml").exists());
//!
//! let bag = Bag::open(&dir).unwrap();
//! let clocks: Vec<Clock> = bag.read("/clock").unwrap();
//! assert_eq!(clocks[2].clock, Time::from_secs(2));
//! assert_eq!(bag.topics()[0].type_name, "rosgraph_msgs/msg/Clock");
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

mod episode;
mod error;
pub mod eval;
mod metadata;
pub mod qos;
mod reader;
mod recover;
pub mod render;
mod writer;

pub use episode::{EpisodeRecorder, RunInfo, write_frame};
pub use error::BagError;
pub use eval::{EpisodeCheck, Evaluation, eval};
pub use metadata::{FileMetadata, TopicMetadata};
pub use reader::{Bag, Recorded, TopicSummary, mcap_file};
pub use recover::{Recovery, recover};
pub use writer::{BagOptions, BagWriter};
