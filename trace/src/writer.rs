//! Writing a trace.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::Value;

use crate::topics::Channel;
use crate::{log_time, schema};

/// Chunks close at this size, so a killed run loses at most this much (compressed JSON, about 0.1 s at 1 kHz).
const CHUNK_BYTES: u64 = 256 * 1024;

#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },
    #[error("{path}: channel '{topic}': {reason}")]
    Message {
        path: String,
        topic: String,
        reason: String,
    },
}

/// What the trace says about itself: its metadata record and attachments.
#[derive(Clone, Debug, Default)]
pub struct TraceMeta {
    /// Metadata key → value (`scenario`, `robot`, `preset`, `parameters`, `version`, …).
    pub metadata: BTreeMap<String, String>,
    /// Attachments: (name, media type, content).
    pub attachments: Vec<(String, String, Vec<u8>)>,
}

/// Where the chunks are compressed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compressor {
    /// zstd's worker threads, one per core: the writing thread only serializes (the controller FMU writes on
    /// its importer's thread).
    #[default]
    Workers,
    /// The writing thread itself: for a writer with a thread of its own, where workers would only compete with
    /// the simulation for the cores.
    Inline,
}

/// An MCAP file being written: JSON messages, one channel per topic, schemas derived from the first message.
pub struct TraceWriter {
    path: PathBuf,
    mcap: mcap::Writer<BufWriter<File>>,
    channels: HashMap<String, u16>,
    sequence: u32,
    /// Reused for every message's JSON.
    buffer: Vec<u8>,
}

impl TraceWriter {
    /// Creates the file and writes the metadata and attachments first, outside any chunk.
    pub fn create(path: &Path, meta: &TraceMeta) -> Result<TraceWriter, TraceError> {
        Self::create_with(path, meta, Compressor::Workers)
    }

    /// [`TraceWriter::create`], compressing where `compressor` says.
    pub fn create_with(
        path: &Path,
        meta: &TraceMeta,
        compressor: Compressor,
    ) -> Result<TraceWriter, TraceError> {
        let io = |e: &dyn std::fmt::Display| TraceError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        };
        let file = File::create(path).map_err(|e| io(&e))?;
        let options = mcap::WriteOptions::new()
            .profile("")
            .library(concat!("spinal-trace ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            // Level 1: JSON of numbers compresses about as well, at a fraction of the time of the default.
            .compression_level(1)
            .chunk_size(Some(CHUNK_BYTES));
        let options = match compressor {
            Compressor::Workers => options,
            Compressor::Inline => options.compression_threads(0),
        };
        let mut mcap = options.create(BufWriter::new(file)).map_err(|e| io(&e))?;
        mcap.write_metadata(&mcap::records::Metadata {
            name: "spinal".into(),
            metadata: meta.metadata.clone(),
        })
        .map_err(|e| io(&e))?;
        for (name, media_type, data) in &meta.attachments {
            let attachment = mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: name.clone(),
                media_type: media_type.clone(),
                data: data.as_slice().into(),
            };
            mcap.attach(&attachment).map_err(|e| io(&e))?;
        }
        Ok(TraceWriter {
            path: path.to_path_buf(),
            mcap,
            channels: HashMap::new(),
            sequence: 0,
            buffer: Vec::with_capacity(4096),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes one message on `channel` at simulation time `time`. The first message of a channel fixes its schema
    /// (named by the channel), derived from its shape unless `schema` is given.
    pub fn write(
        &mut self,
        channel: Channel<'_>,
        schema: Option<&Value>,
        time: f64,
        message: &impl Serialize,
    ) -> Result<(), TraceError> {
        let Channel {
            topic,
            schema: schema_name,
        } = channel;
        let channel = match self.channels.get(topic) {
            Some(id) => *id,
            None => {
                let sample =
                    serde_json::to_value(message).map_err(|e| self.message_error(topic, &e))?;
                self.open_channel(topic, schema_name, schema, &sample)?
            }
        };
        self.buffer.clear();
        serde_json::to_writer(&mut self.buffer, message)
            .map_err(|e| self.message_error(topic, &e))?;
        self.put(topic, channel, time)
    }

    fn open_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: Option<&Value>,
        sample: &Value,
    ) -> Result<u16, TraceError> {
        let schema = schema
            .cloned()
            .unwrap_or_else(|| schema::infer(schema_name, sample));
        let data = serde_json::to_vec(&schema).expect("schemas serialize");
        let schema_id = self
            .mcap
            .add_schema(schema_name, "jsonschema", &data)
            .map_err(|e| self.message_error(topic, &e))?;
        let id = self
            .mcap
            .add_channel(schema_id, topic, "json", &BTreeMap::new())
            .map_err(|e| self.message_error(topic, &e))?;
        self.channels.insert(topic.to_string(), id);
        Ok(id)
    }

    fn put(&mut self, topic: &str, channel: u16, time: f64) -> Result<(), TraceError> {
        let stamp = log_time(time);
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: stamp,
            publish_time: stamp,
        };
        let (mcap, buffer) = (&mut self.mcap, &self.buffer);
        mcap.write_to_known_channel(&header, buffer)
            .map_err(|e| TraceError::Message {
                path: self.path.display().to_string(),
                topic: topic.to_string(),
                reason: e.to_string(),
            })
    }

    /// Closes the current chunk and flushes it to disk: everything written so far survives a crash.
    pub fn flush(&mut self) -> Result<(), TraceError> {
        let path = self.path.display().to_string();
        self.mcap.flush().map_err(|e| TraceError::Io {
            path,
            reason: e.to_string(),
        })
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<(), TraceError> {
        let path = self.path.display().to_string();
        self.mcap.finish().map(|_| ()).map_err(|e| TraceError::Io {
            path,
            reason: e.to_string(),
        })
    }

    fn message_error(&self, topic: &str, e: &dyn std::fmt::Display) -> TraceError {
        TraceError::Message {
            path: self.path.display().to_string(),
            topic: topic.to_string(),
            reason: e.to_string(),
        }
    }
}
