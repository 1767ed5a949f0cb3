//! [`EpisodeRecorder`]: the topics of the simulator node, state by state, into a bag: each
//! agent's action (that produced the state), each agent's observation, `/clock`, `/env/state`
//! and `/env/markers`, in the order the node publishes them.

use crate::error::BagError;
use crate::metadata::FileMetadata;
use crate::writer::{BagOptions, BagWriter};
use msgs::Frame;
use msgs::mcaa_msgs::{AgentAction, AgentObservation, EnvState};
use msgs::rosgraph_msgs::Clock;
use msgs::topics;
use msgs::visualization_msgs::MarkerArray;
use std::collections::BTreeMap;
use std::path::Path;

/// What a bag says of the run it recorded (its `custom_data`).
#[derive(Clone, Debug, Default)]
pub struct RunInfo {
    /// The scenario of the recorded stage, as TOML (`Scenario::to_toml`): what `bag eval` and
    /// `bag render` read the rules and the world's size from.
    pub scenario_toml: String,
    pub scenario: String,
    pub stage: usize,
    /// The team: "random", "greedy", "oracle" or the bundle's path.
    pub policy: String,
    pub seed: u64,
    /// Which command recorded it.
    pub recorder: String,
}

impl RunInfo {
    pub fn to_custom(&self) -> BTreeMap<String, String> {
        BTreeMap::from([
            ("scenario".into(), self.scenario.clone()),
            ("scenario_toml".into(), self.scenario_toml.clone()),
            ("stage".into(), self.stage.to_string()),
            ("policy".into(), self.policy.clone()),
            ("seed".into(), self.seed.to_string()),
            ("recorder".into(), self.recorder.clone()),
        ])
    }
}

/// Records episodes, state by state.
pub struct EpisodeRecorder {
    writer: BagWriter,
}

impl EpisodeRecorder {
    pub fn create(dir: &Path, info: &RunInfo) -> Result<EpisodeRecorder, BagError> {
        Ok(EpisodeRecorder {
            writer: BagWriter::create(dir, BagOptions::default(), info.to_custom())?,
        })
    }

    /// Records one state and the messages of it.
    pub fn record(&mut self, frame: &Frame) -> Result<(), BagError> {
        self.record_parts(
            &frame.actions,
            &frame.observations,
            &frame.clock,
            &frame.state,
            &frame.markers,
        )
    }

    /// [`EpisodeRecorder::record`] from borrowed parts (what the simulator node shows).
    pub fn record_parts(
        &mut self,
        actions: &[Option<AgentAction>],
        observations: &[AgentObservation],
        clock: &Clock,
        state: &EnvState,
        markers: &MarkerArray,
    ) -> Result<(), BagError> {
        let w = &mut self.writer;
        for a in actions.iter().flatten() {
            w.write(&topics::action(&a.agent_id), a, a.header.stamp)?;
        }
        for o in observations {
            w.write(&topics::observation(&o.agent_id), o, o.header.stamp)?;
        }
        w.write(topics::CLOCK, clock, clock.clock)?;
        w.write(topics::ENV_STATE, state, state.header.stamp)?;
        w.write(topics::ENV_MARKERS, markers, state.header.stamp)
    }

    pub fn writer(&mut self) -> &mut BagWriter {
        &mut self.writer
    }

    pub fn finish(self) -> Result<FileMetadata, BagError> {
        self.writer.finish()
    }
}
