//! [`BagWriter`]: a rosbag2 directory, `<name>_0.mcap` (profile `ros2`, `ros2msg` schemas with
//! every dependency, `cdr` messages, zstd chunks with message indexes and statistics) and the
//! `metadata.yaml` that agrees with it.
//!
//! Crash safety: the file is written unbuffered, chunk by chunk, and a chunk is closed when it
//! holds [`BagOptions::chunk_bytes`] of messages or is [`BagOptions::chunk_age`] old, whichever
//! comes first. A recorder killed at any moment loses at most the chunk it was filling: every
//! message recorded before that chunk began is in the file, and [`crate::recover`] gets it back.

use crate::error::BagError;
use crate::metadata::{self, FileMetadata, TopicMetadata};
use crate::qos;
use msgs::RosMessage;
use msgs::builtin_interfaces::Time;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// How a bag is chunked and compressed.
#[derive(Clone, Copy, Debug)]
pub struct BagOptions {
    /// Uncompressed bytes of messages after which a chunk is closed.
    pub chunk_bytes: u64,
    /// A chunk open this long is closed at the next message: a slow stream loses at most this.
    pub chunk_age: Duration,
    /// zstd level (0 is zstd's default, 3; 1 is the fastest).
    pub zstd_level: u32,
}

impl Default for BagOptions {
    fn default() -> Self {
        BagOptions {
            chunk_bytes: 256 * 1024,
            chunk_age: Duration::from_secs(1),
            zstd_level: 1,
        }
    }
}

struct Topic {
    meta: TopicMetadata,
    channel: u16,
}

/// A bag being written. [`BagWriter::finish`] closes it; dropping it unfinished finishes it too,
/// as well as it can.
pub struct BagWriter {
    dir: PathBuf,
    file_name: String,
    mcap: Option<mcap::Writer<File>>,
    options: BagOptions,
    topics: Vec<Topic>,
    by_name: HashMap<String, usize>,
    schemas: HashMap<String, u16>,
    custom: BTreeMap<String, String>,
    first_log: Option<u64>,
    last_log: u64,
    messages: u64,
    chunk_opened: Option<Instant>,
}

/// Nanoseconds since the epoch, now.
pub fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

impl BagWriter {
    /// Starts a bag in directory `dir` (created; it must not exist or be empty). `custom` goes
    /// into `metadata.yaml` (`custom_data`) and, at once, into an MCAP metadata record `mcaa`,
    /// so that even a bag cut short keeps it.
    pub fn create(
        dir: &Path,
        options: BagOptions,
        custom: BTreeMap<String, String>,
    ) -> Result<BagWriter, BagError> {
        if dir.exists() {
            let empty = dir.is_dir()
                && std::fs::read_dir(dir)
                    .map_err(BagError::io(dir))?
                    .next()
                    .is_none();
            if !empty {
                return Err(BagError::Exists(dir.to_path_buf()));
            }
        }
        std::fs::create_dir_all(dir).map_err(BagError::io(dir))?;
        let name = dir
            .canonicalize()
            .ok()
            .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_else(|| "bag".into());
        Self::create_file(dir, &format!("{name}_0.mcap"), options, custom)
    }

    /// A bag written as `file_name` in the existing directory `dir`, whatever else is there.
    pub(crate) fn create_file(
        dir: &Path,
        file_name: &str,
        options: BagOptions,
        custom: BTreeMap<String, String>,
    ) -> Result<BagWriter, BagError> {
        let file_name = file_name.to_string();
        let path = dir.join(&file_name);
        let file = File::create(&path).map_err(BagError::io(&path))?;
        let mcap_err = |e| BagError::Mcap(path.clone(), e);
        let mut mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("mcaa-bags ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(options.zstd_level)
            .compression_threads(0)
            .chunk_size(Some(options.chunk_bytes))
            .create(file)
            .map_err(mcap_err)?;
        if !custom.is_empty() {
            mcap.write_metadata(&mcap::records::Metadata {
                name: "mcaa".into(),
                metadata: custom.clone(),
            })
            .map_err(mcap_err)?;
            mcap.flush().map_err(mcap_err)?;
        }
        Ok(BagWriter {
            dir: dir.to_path_buf(),
            file_name,
            mcap: Some(mcap),
            options,
            topics: Vec::new(),
            by_name: HashMap::new(),
            schemas: HashMap::new(),
            custom,
            first_log: None,
            last_log: 0,
            messages: 0,
            chunk_opened: None,
        })
    }

    /// The `.mcap` file's path.
    pub fn path(&self) -> PathBuf {
        self.dir.join(&self.file_name)
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.messages
    }

    fn mcap_err(&self) -> impl Fn(mcap::McapError) -> BagError + use<> {
        let path = self.path();
        move |e| BagError::Mcap(path.clone(), e)
    }

    /// The channel of `topic`, added on first use with the QoS profile `qos_yaml` (the
    /// interface's when `None`).
    fn channel(
        &mut self,
        topic: &str,
        type_name: &str,
        schema: impl FnOnce() -> String,
        qos_yaml: Option<&str>,
    ) -> Result<usize, BagError> {
        if let Some(&k) = self.by_name.get(topic) {
            let t = &self.topics[k];
            if t.meta.type_name != type_name {
                return Err(BagError::TypeClash(
                    topic.into(),
                    t.meta.type_name.clone(),
                    type_name.into(),
                ));
            }
            return Ok(k);
        }
        let err = self.mcap_err();
        let mcap = self.mcap.as_mut().expect("writer used after finish");
        let schema_id = match self.schemas.get(type_name) {
            Some(&id) => id,
            None => {
                let id = mcap
                    .add_schema(type_name, "ros2msg", schema().as_bytes())
                    .map_err(&err)?;
                self.schemas.insert(type_name.into(), id);
                id
            }
        };
        let qos = qos_yaml
            .map(str::to_owned)
            .unwrap_or_else(qos::interface_profile);
        let meta = BTreeMap::from([("offered_qos_profiles".to_string(), qos.clone())]);
        let channel = mcap
            .add_channel(schema_id, topic, "cdr", &meta)
            .map_err(&err)?;
        let k = self.topics.len();
        self.by_name.insert(topic.into(), k);
        self.topics.push(Topic {
            meta: TopicMetadata {
                name: topic.into(),
                type_name: type_name.into(),
                offered_qos_profiles: qos,
                count: 0,
            },
            channel,
        });
        Ok(k)
    }

    /// Records `msg` on `topic` now; `publish` is its simulation time.
    pub fn write<M: RosMessage>(
        &mut self,
        topic: &str,
        msg: &M,
        publish: Time,
    ) -> Result<(), BagError> {
        let data = msgs::cdr::encode(msg).map_err(|source| BagError::Encode {
            what: M::TYPE_NAME.into(),
            source,
        })?;
        self.write_cdr(
            topic,
            M::TYPE_NAME,
            M::schema,
            None,
            &data,
            None,
            publish.as_nanos(),
        )
    }

    /// Records one message of a frame, on its topic at its simulation time: published and
    /// logged then (an in-process recording has no receive time, and `ros2 bag play` orders
    /// and paces by the log time, so the bag plays an episode as it ran: a second a state).
    pub fn write_message(&mut self, m: &msgs::FrameMessage<'_>) -> Result<(), BagError> {
        let mut data = Vec::new();
        m.encode_into(&mut data)
            .map_err(|source| BagError::Encode {
                what: m.type_name().into(),
                source,
            })?;
        self.write_cdr(
            &m.topic(),
            m.type_name(),
            m.schema(),
            None,
            &data,
            Some(m.publish_time().as_nanos()),
            m.publish_time().as_nanos(),
        )
    }

    /// Records CDR bytes of type `type_name` (`pkg/msg/Type`) on `topic`: at `log_time` (now
    /// when `None`, never before the previous message), published at `publish_time`.
    #[allow(clippy::too_many_arguments)]
    pub fn write_cdr(
        &mut self,
        topic: &str,
        type_name: &str,
        schema: impl FnOnce() -> String,
        qos_yaml: Option<&str>,
        data: &[u8],
        log_time: Option<u64>,
        publish_time: u64,
    ) -> Result<(), BagError> {
        let k = self.channel(topic, type_name, schema, qos_yaml)?;
        let (channel, sequence) = (self.topics[k].channel, self.topics[k].meta.count as u32);
        let log_time = log_time.unwrap_or_else(|| now_ns().max(self.last_log));
        let err = self.mcap_err();
        let opened = *self.chunk_opened.get_or_insert_with(Instant::now);
        let mcap = self.mcap.as_mut().expect("writer used after finish");
        mcap.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence,
                log_time,
                publish_time,
            },
            data,
        )
        .map_err(&err)?;
        if opened.elapsed() >= self.options.chunk_age {
            mcap.flush().map_err(&err)?;
            self.chunk_opened = None;
        }
        self.topics[k].meta.count += 1;
        self.first_log = Some(self.first_log.map_or(log_time, |f| f.min(log_time)));
        self.last_log = self.last_log.max(log_time);
        self.messages += 1;
        Ok(())
    }

    /// Closes the current chunk and hands it to the file now.
    pub fn flush(&mut self) -> Result<(), BagError> {
        let err = self.mcap_err();
        if let Some(m) = self.mcap.as_mut() {
            m.flush().map_err(err)?;
        }
        self.chunk_opened = None;
        Ok(())
    }

    /// Writes the summary (statistics, indexes) and `metadata.yaml`; returns what the yaml says.
    pub fn finish(mut self) -> Result<FileMetadata, BagError> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<FileMetadata, BagError> {
        let err = self.mcap_err();
        let Some(mut mcap) = self.mcap.take() else {
            return Err(BagError::Corrupt(self.path(), "finished twice".into()));
        };
        mcap.finish().map_err(&err)?;
        drop(mcap);
        let start = self.first_log.unwrap_or(0);
        let meta = FileMetadata {
            file_name: self.file_name.clone(),
            starting_time: start,
            duration: self.last_log.saturating_sub(start),
            message_count: self.messages,
            topics: self.topics.iter().map(|t| t.meta.clone()).collect(),
            custom: self.custom.clone(),
        };
        let path = self.dir.join("metadata.yaml");
        metadata::write_atomically(&path, &metadata::render(&meta))?;
        Ok(meta)
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        if self.mcap.is_some() {
            let _ = self.finish_inner();
        }
    }
}
