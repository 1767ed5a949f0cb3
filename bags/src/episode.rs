//! [`EpisodeRecorder`]: the topics of the simulator node, state by state, into a bag: each
//! agent's action (that produced the state), each agent's observation, `/clock`, `/env/state`
//! and `/env/markers`, in the order the node publishes them.

use crate::error::BagError;
use crate::metadata::FileMetadata;
use crate::writer::{BagOptions, BagWriter};
use msgs::topics;
use msgs::{FrameRef, TopicName};
use std::collections::{BTreeMap, HashMap};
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

/// One frame's messages, encoded back to back.
struct Encoded {
    buf: Vec<u8>,
    messages: Vec<Placed>,
    /// The agent ids, when they differ from the previous frame's.
    agents: Option<Arc<Vec<String>>>,
}

/// Where one encoded message goes.
struct Placed {
    topic: TopicName,
    type_name: &'static str,
    schema: fn() -> String,
    /// The end of its bytes in the frame's buffer.
    end: usize,
    publish_ns: u64,
}

/// Writes one frame's messages, in the order the simulator node publishes them
/// ([`FrameRef::messages`]).
pub fn write_frame(w: &mut BagWriter, frame: FrameRef<'_>) -> Result<(), BagError> {
    for m in frame.messages() {
        w.write_message(&m)?;
    }
    Ok(())
}

fn encode(frame: FrameRef<'_>, agents: Option<Arc<Vec<String>>>) -> Result<Encoded, BagError> {
    let mut e = Encoded {
        buf: Vec::with_capacity(64 * 1024),
        messages: Vec::with_capacity(2 * frame.observations.len() + 3),
        agents,
    };
    for m in frame.messages() {
        m.encode_into(&mut e.buf)
            .map_err(|source| BagError::Encode {
                what: m.type_name().to_string(),
                source,
            })?;
        e.messages.push(Placed {
            topic: m.topic_name(),
            type_name: m.type_name(),
            schema: m.schema(),
            end: e.buf.len(),
            publish_ns: m.publish_time().as_nanos(),
        });
    }
    Ok(e)
}

/// The writer's side: the agents' topic names, made once per team.
fn write_encoded(
    w: &mut BagWriter,
    agents: &mut Arc<Vec<String>>,
    names: &mut HashMap<(usize, &'static str), String>,
    e: &Encoded,
) -> Result<(), BagError> {
    if let Some(a) = &e.agents {
        *agents = a.clone();
        names.clear();
    }
    let mut start = 0;
    for p in &e.messages {
        let data = &e.buf[start..p.end];
        start = p.end;
        let topic: &str = match p.topic {
            TopicName::World(t) => t,
            TopicName::Agent { slot, leaf } => names
                .entry((slot, leaf))
                .or_insert_with(|| topics::agent_topic(&agents[slot], leaf)),
        };
        // Logged at its simulation time, as `BagWriter::write_message` logs it.
        let log = Some(p.publish_ns);
        w.write_cdr(topic, p.type_name, p.schema, None, data, log, p.publish_ns)?;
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
                let mut agents = Arc::new(Vec::new());
                let mut names = HashMap::new();
                for e in rx {
                    write_encoded(&mut writer, &mut agents, &mut names, &e)?;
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
            Some(Err(_)) => BagError::WriterStopped("panicked"),
            _ => BagError::WriterStopped("stopped"),
        }
    }

    /// Records one state and its messages, in the order the simulator node publishes them
    /// ([`FrameRef::messages`]): encoded from the borrowed frame directly, nothing copied first.
    pub fn record(&mut self, frame: FrameRef<'_>) -> Result<(), BagError> {
        let observations = frame.observations;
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
        let encoded = encode(frame, agents)?;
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
            _ => Err(BagError::WriterStopped("panicked")),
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
