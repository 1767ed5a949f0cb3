//! [`Bag`]: a finished bag read back: its summary (topics, types, counts, times), its `mcaa`
//! metadata and its messages in file order, decoded on demand.

use crate::error::BagError;
use msgs::RosMessage;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// One recorded message.
pub struct Recorded<'a> {
    pub topic: &'a str,
    /// `pkg/msg/Type`, the channel's schema name.
    pub type_name: &'a str,
    /// When it was recorded, ns since the epoch.
    pub log_time: u64,
    /// Its simulation time, ns.
    pub publish_time: u64,
    /// CDR bytes.
    pub data: &'a [u8],
}

impl Recorded<'_> {
    /// The message as `M`, if it is one.
    pub fn decode<M: RosMessage>(&self) -> Option<Result<M, BagError>> {
        (self.type_name == M::TYPE_NAME).then(|| {
            msgs::cdr::decode(self.data)
                .map_err(|e| BagError::Corrupt(self.topic.into(), format!("undecodable: {e}")))
        })
    }
}

/// One topic of a bag.
#[derive(Clone, Debug, PartialEq)]
pub struct TopicSummary {
    pub name: String,
    pub type_name: String,
    pub count: u64,
}

/// A bag opened for reading: the whole `.mcap` file in memory.
pub struct Bag {
    path: PathBuf,
    bytes: Vec<u8>,
    summary: mcap::Summary,
    custom: BTreeMap<String, String>,
}

/// The `.mcap` file of a bag: `path` itself, or the one `.mcap` of a rosbag2 directory.
pub fn mcap_file(path: &Path) -> Result<PathBuf, BagError> {
    if !path.exists() {
        return Err(BagError::NotFound(path.to_path_buf()));
    }
    if path.is_file() {
        return Ok(path.to_path_buf());
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(BagError::io(path))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    match files.len() {
        0 => Err(BagError::Empty(path.to_path_buf())),
        1 => Ok(files.remove(0)),
        n => Err(BagError::Corrupt(
            path.to_path_buf(),
            format!("{n} .mcap files; a bag of mcaa has one"),
        )),
    }
}

/// Reads an `.mcap` file whole, checking that it is one.
pub(crate) fn read_mcap_bytes(file: &Path) -> Result<Vec<u8>, BagError> {
    let bytes = std::fs::read(file).map_err(BagError::io(file))?;
    if bytes.is_empty() {
        return Err(BagError::Empty(file.to_path_buf()));
    }
    if !bytes.starts_with(MAGIC) {
        return Err(BagError::NotMcap(file.to_path_buf()));
    }
    Ok(bytes)
}

impl Bag {
    /// Opens a bag directory or `.mcap` file. A recording that did not finish is refused as
    /// [`BagError::Truncated`]: [`crate::recover`] repairs it.
    pub fn open(path: &Path) -> Result<Bag, BagError> {
        let file = mcap_file(path)?;
        let bytes = read_mcap_bytes(&file)?;
        if bytes.len() < 2 * MAGIC.len() || !bytes.ends_with(MAGIC) {
            return Err(BagError::Truncated(file));
        }
        let summary = match mcap::Summary::read(&bytes) {
            Ok(Some(s)) => s,
            Ok(None) => return Err(BagError::Truncated(file)),
            Err(e) => return Err(BagError::Corrupt(file, e.to_string())),
        };
        let mut custom = BTreeMap::new();
        for index in &summary.metadata_indexes {
            if index.name == "mcaa" {
                let m = mcap::read::metadata(&bytes, index)
                    .map_err(|e| BagError::Corrupt(file.clone(), e.to_string()))?;
                custom = m.metadata;
            }
        }
        Ok(Bag {
            path: file,
            bytes,
            summary,
            custom,
        })
    }

    /// The `.mcap` file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// File size in bytes.
    pub fn size(&self) -> u64 {
        self.bytes.len() as u64
    }

    /// What the recorder wrote about the run: `scenario` (its TOML), `policy`, `seed`, ...
    pub fn custom(&self) -> &BTreeMap<String, String> {
        &self.custom
    }

    pub fn message_count(&self) -> u64 {
        self.summary.stats.as_ref().map_or(0, |s| s.message_count)
    }

    pub fn chunk_count(&self) -> usize {
        self.summary.chunk_indexes.len()
    }

    /// (first, last) log time, ns since the epoch.
    pub fn log_span(&self) -> (u64, u64) {
        self.summary
            .stats
            .as_ref()
            .map_or((0, 0), |s| (s.message_start_time, s.message_end_time))
    }

    /// Every topic with its type and message count, by name.
    pub fn topics(&self) -> Vec<TopicSummary> {
        let counts = self
            .summary
            .stats
            .as_ref()
            .map(|s| s.channel_message_counts.clone())
            .unwrap_or_default();
        let mut topics: BTreeMap<String, TopicSummary> = BTreeMap::new();
        for (id, ch) in &self.summary.channels {
            let t = topics.entry(ch.topic.clone()).or_insert(TopicSummary {
                name: ch.topic.clone(),
                type_name: ch.schema.as_ref().map_or(String::new(), |s| s.name.clone()),
                count: 0,
            });
            t.count += counts.get(id).copied().unwrap_or(0);
        }
        topics.into_values().collect()
    }

    /// Every message in file order (the order it was recorded in); stops at the first damaged
    /// record with its error.
    pub fn for_each(
        &self,
        mut f: impl FnMut(Recorded<'_>) -> Result<(), BagError>,
    ) -> Result<(), BagError> {
        let corrupt = |e: mcap::McapError| BagError::Mcap(self.path.clone(), e);
        for m in mcap::MessageStream::new(&self.bytes).map_err(corrupt)? {
            let m = m.map_err(corrupt)?;
            let type_name = m.channel.schema.as_ref().map_or("", |s| s.name.as_str());
            f(Recorded {
                topic: &m.channel.topic,
                type_name,
                log_time: m.log_time,
                publish_time: m.publish_time,
                data: &m.data,
            })?;
        }
        Ok(())
    }

    /// Every message of type `M` on `topic`, decoded, in order.
    pub fn read<M: RosMessage>(&self, topic: &str) -> Result<Vec<M>, BagError> {
        let mut out = Vec::new();
        self.for_each(|r| {
            if r.topic == topic
                && let Some(m) = r.decode::<M>()
            {
                out.push(m?);
            }
            Ok(())
        })?;
        Ok(out)
    }
}
