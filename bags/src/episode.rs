//! [`EpisodeRecorder`]: the topics of the simulator node, state by state, into a bag: each
//! agent's action (that produced the state), each agent's observation, `/clock`, `/env/state`
//! and `/env/markers`, in the order the node publishes them.

use crate::error::BagError;
use crate::metadata::FileMetadata;
use crate::writer::{BagOptions, BagWriter};
use msgs::mcaa_msgs::{AgentAction, AgentObservation, EnvState};
use msgs::rosgraph_msgs::Clock;
use msgs::topics;
use msgs::visualization_msgs::MarkerArray;
use msgs::{Frame, RosMessage};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::sync::mpsc::{SyncSender, sync_channel};
use std::thread::JoinHandle;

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

/// Records episodes, state by state. The caller's thread encodes each state's messages into
/// one buffer and goes on simulating; a thread of the recorder's own compresses and writes it
/// (on two cores the recording costs about what the slower half costs). Handing over bytes
/// rather than messages matters: a thread that frees another's many small allocations pays
/// more than the work it takes over.
pub struct EpisodeRecorder {
    tx: Option<SyncSender<Encoded>>,
    worker: Option<JoinHandle<Result<FileMetadata, BagError>>>,
    agents: Option<Arc<Vec<String>>>,
}

/// Encoded frames waiting for the writer (a frame of `loose` is about 40 KB).
const QUEUE: usize = 64;

#[derive(Clone, Copy)]
enum Slot {
    Action(usize),
    Observation(usize),
    Clock,
    State,
    Markers,
}

/// One frame's messages, encoded back to back.
struct Encoded {
    buf: Vec<u8>,
    /// (topic, end of its bytes in `buf`, publish time).
    messages: Vec<(Slot, usize, u64)>,
    /// The agent ids, when they differ from the previous frame's.
    agents: Option<Arc<Vec<String>>>,
}

/// Writes one frame's messages, in the order the simulator node publishes them: the actions
/// that produced the state, the observations, `/clock`, `/env/state`, `/env/markers`.
pub fn write_frame(w: &mut BagWriter, frame: &Frame) -> Result<(), BagError> {
    for a in frame.actions.iter().flatten() {
        w.write(&topics::action(&a.agent_id), a, a.header.stamp)?;
    }
    for o in &frame.observations {
        w.write(&topics::observation(&o.agent_id), o, o.header.stamp)?;
    }
    w.write(topics::CLOCK, &frame.clock, frame.clock.clock)?;
    w.write(topics::ENV_STATE, &frame.state, frame.state.header.stamp)?;
    w.write(
        topics::ENV_MARKERS,
        &frame.markers,
        frame.state.header.stamp,
    )
}

/// One state's messages, borrowed.
struct Parts<'a> {
    actions: &'a [Option<AgentAction>],
    observations: &'a [AgentObservation],
    clock: &'a Clock,
    state: &'a EnvState,
    markers: &'a MarkerArray,
}

fn encode(frame: &Parts<'_>, agents: Option<Arc<Vec<String>>>) -> Result<Encoded, BagError> {
    let mut e = Encoded {
        buf: Vec::with_capacity(64 * 1024),
        messages: Vec::with_capacity(2 * frame.observations.len() + 3),
        agents,
    };
    fn put<M: serde::Serialize>(
        e: &mut Encoded,
        slot: Slot,
        msg: &M,
        publish: msgs::builtin_interfaces::Time,
    ) -> Result<(), BagError> {
        msgs::cdr::encode_into(&mut e.buf, msg)
            .map_err(|err| BagError::Encode("a frame".into(), err.to_string()))?;
        e.messages.push((slot, e.buf.len(), publish.as_nanos()));
        Ok(())
    }
    for (k, a) in frame.actions.iter().enumerate() {
        if let Some(a) = a {
            put(&mut e, Slot::Action(k), a, a.header.stamp)?;
        }
    }
    for (k, o) in frame.observations.iter().enumerate() {
        msgs::cdr::encode_observation_into(&mut e.buf, o);
        let end = e.buf.len();
        e.messages
            .push((Slot::Observation(k), end, o.header.stamp.as_nanos()));
    }
    put(&mut e, Slot::Clock, frame.clock, frame.clock.clock)?;
    put(&mut e, Slot::State, frame.state, frame.state.header.stamp)?;
    put(
        &mut e,
        Slot::Markers,
        frame.markers,
        frame.state.header.stamp,
    )?;
    Ok(e)
}

/// The writer's side: topic names per agent, made once.
fn write_encoded(
    w: &mut BagWriter,
    names: &mut Vec<(String, String)>,
    e: &Encoded,
) -> Result<(), BagError> {
    if let Some(agents) = &e.agents {
        *names = agents
            .iter()
            .map(|id| (topics::action(id), topics::observation(id)))
            .collect();
    }
    let mut start = 0;
    for &(slot, end, publish) in &e.messages {
        let data = &e.buf[start..end];
        start = end;
        let (topic, type_name, schema): (&str, &str, fn() -> String) = match slot {
            Slot::Action(k) => (&names[k].0, AgentAction::TYPE_NAME, AgentAction::schema),
            Slot::Observation(k) => (
                &names[k].1,
                AgentObservation::TYPE_NAME,
                AgentObservation::schema,
            ),
            Slot::Clock => (topics::CLOCK, Clock::TYPE_NAME, Clock::schema),
            Slot::State => (topics::ENV_STATE, EnvState::TYPE_NAME, EnvState::schema),
            Slot::Markers => (
                topics::ENV_MARKERS,
                MarkerArray::TYPE_NAME,
                MarkerArray::schema,
            ),
        };
        w.write_cdr(topic, type_name, schema, None, data, None, publish)?;
    }
    Ok(())
}

impl EpisodeRecorder {
    pub fn create(dir: &Path, info: &RunInfo) -> Result<EpisodeRecorder, BagError> {
        let mut writer = BagWriter::create(dir, BagOptions::default(), info.to_custom())?;
        let (tx, rx) = sync_channel::<Encoded>(QUEUE);
        let worker = std::thread::Builder::new()
            .name("bag-writer".into())
            .spawn(move || {
                let mut names = Vec::new();
                for e in rx {
                    write_encoded(&mut writer, &mut names, &e)?;
                }
                writer.finish()
            })
            .map_err(BagError::io(dir))?;
        Ok(EpisodeRecorder {
            tx: Some(tx),
            worker: Some(worker),
            agents: None,
        })
    }

    /// The writer's own error, once it has stopped.
    fn failure(&mut self) -> BagError {
        self.tx = None;
        match self.worker.take().map(|w| w.join()) {
            Some(Ok(Err(e))) => e,
            Some(Err(_)) => BagError::Corrupt("bag writer".into(), "the writer panicked".into()),
            _ => BagError::Corrupt("bag writer".into(), "the writer stopped".into()),
        }
    }

    /// Records one state and the messages of it, in the order the simulator node publishes
    /// them: the actions that produced it, the observations, `/clock`, `/env/state`,
    /// `/env/markers`.
    pub fn record(&mut self, frame: &Frame) -> Result<(), BagError> {
        self.record_parts(
            &frame.actions,
            &frame.observations,
            &frame.clock,
            &frame.state,
            &frame.markers,
        )
    }

    /// [`EpisodeRecorder::record`] from borrowed parts (what the simulator node shows): encoded
    /// from them directly, nothing copied first.
    pub fn record_parts(
        &mut self,
        actions: &[Option<AgentAction>],
        observations: &[AgentObservation],
        clock: &Clock,
        state: &EnvState,
        markers: &MarkerArray,
    ) -> Result<(), BagError> {
        let same = self.agents.as_ref().is_some_and(|a| {
            a.len() == observations.len()
                && a.iter().zip(observations).all(|(x, o)| *x == o.agent_id)
        });
        let agents = if same {
            None
        } else {
            let ids: Vec<String> = observations.iter().map(|o| o.agent_id.clone()).collect();
            self.agents = Some(Arc::new(ids));
            self.agents.clone()
        };
        let parts = Parts {
            actions,
            observations,
            clock,
            state,
            markers,
        };
        let encoded = encode(&parts, agents)?;
        let Some(tx) = &self.tx else {
            return Err(self.failure());
        };
        if tx.send(encoded).is_err() {
            return Err(self.failure());
        }
        Ok(())
    }

    /// Writes what is queued, the summary and `metadata.yaml`.
    pub fn finish(mut self) -> Result<FileMetadata, BagError> {
        self.tx = None;
        match self.worker.take().map(|w| w.join()) {
            Some(Ok(r)) => r,
            _ => Err(BagError::Corrupt(
                "bag writer".into(),
                "the writer panicked".into(),
            )),
        }
    }
}

impl Drop for EpisodeRecorder {
    fn drop(&mut self) {
        // The writer finishes the bag with what it was given.
        self.tx = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}
