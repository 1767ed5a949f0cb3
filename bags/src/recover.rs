//! [`recover`]: a bag whose recorder was killed (no summary, maybe half a chunk at the end)
//! rebuilt from its complete chunks. The damaged file is kept beside the new one, as
//! `<name>_0.mcap.damaged`, so nothing is thrown away.

use crate::error::BagError;
use crate::metadata::FileMetadata;
use crate::reader::{mcap_file, read_mcap_bytes};
use crate::writer::{BagOptions, BagWriter};
use mcap::read::Options;
use mcap::records::Record;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// What [`recover`] did.
#[derive(Debug)]
pub struct Recovery {
    /// Messages found in complete chunks, all of them in the rebuilt bag.
    pub messages: u64,
    /// Why reading stopped early, if it did: the damage at the end (an unfinished chunk).
    pub stopped_at: Option<String>,
    /// The original file, kept.
    pub damaged: PathBuf,
    pub metadata: FileMetadata,
}

struct Channel {
    topic: String,
    schema_id: u16,
    qos: Option<String>,
}

/// Rebuilds the bag at `path` (a directory or its `.mcap`) in place.
pub fn recover(path: &Path) -> Result<Recovery, BagError> {
    let file = mcap_file(path)?;
    let bytes = read_mcap_bytes(&file)?;
    let dir = file.parent().unwrap_or(Path::new(".")).to_path_buf();
    let file_name = file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();

    let mut schemas: HashMap<u16, (String, String)> = HashMap::new();
    let mut channels: HashMap<u16, Channel> = HashMap::new();
    let mut custom = BTreeMap::new();
    let mut messages: Vec<(u16, u64, u64, Vec<u8>)> = Vec::new();
    let mut stopped_at = None;
    let options = Options::IgnoreEndMagic | Options::ValidateChunkCrcs;
    let reader = mcap::read::ChunkFlattener::new_with_options(&bytes, options)
        .map_err(|e| BagError::Corrupt(file.clone(), e.to_string()))?;
    for record in reader {
        match record {
            Ok(Record::Schema { header, data }) => {
                let text = String::from_utf8_lossy(&data).into_owned();
                schemas.insert(header.id, (header.name, text));
            }
            Ok(Record::Channel(c)) => {
                channels.insert(
                    c.id,
                    Channel {
                        topic: c.topic,
                        schema_id: c.schema_id,
                        qos: c.metadata.get("offered_qos_profiles").cloned(),
                    },
                );
            }
            Ok(Record::Metadata(m)) if m.name == "mcaa" => custom = m.metadata,
            Ok(Record::Message { header, data }) => messages.push((
                header.channel_id,
                header.log_time,
                header.publish_time,
                data.into_owned(),
            )),
            Ok(_) => {}
            Err(e) => {
                stopped_at = Some(e.to_string());
                break;
            }
        }
    }

    let damaged = dir.join(format!("{file_name}.damaged"));
    if damaged.exists() {
        return Err(BagError::Exists(damaged));
    }
    std::fs::rename(&file, &damaged).map_err(BagError::io(&file))?;
    let mut writer =
        BagWriter::create_file(&dir, &file_name, BagOptions::default(), custom.clone())?;
    for (channel, log_time, publish_time, data) in &messages {
        let Some(c) = channels.get(channel) else {
            return Err(BagError::Corrupt(
                file.clone(),
                format!("a message on unknown channel {channel}"),
            ));
        };
        let (type_name, schema) = schemas
            .get(&c.schema_id)
            .cloned()
            .unwrap_or_else(|| (String::new(), String::new()));
        writer.write_cdr(
            &c.topic,
            &type_name,
            || schema,
            c.qos.as_deref(),
            data,
            Some(*log_time),
            *publish_time,
        )?;
    }
    let metadata = writer.finish()?;
    Ok(Recovery {
        messages: messages.len() as u64,
        stopped_at,
        damaged,
        metadata,
    })
}
