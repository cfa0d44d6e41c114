//! Reading a trace back.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::Value;

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{path}: {reason}")]
    Unreadable { path: String, reason: String },
}

/// A trace in memory: per topic, the messages in log-time order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    pub topics: BTreeMap<String, Vec<(u64, Value)>>,
    pub metadata: BTreeMap<String, String>,
    /// What could not be read, though the messages could (an unreadable summary or metadata record).
    pub warnings: Vec<String>,
}

/// Reads every message of an MCAP file. A file cut short (a killed writer) is read up to its last complete chunk
/// and `truncated` says so. The metadata comes from the summary's index or, without a readable summary (a killed
/// writer writes none), from the metadata records at the start of the file; an unreadable summary also sets
/// `truncated` and is named in `warnings`.
pub fn read_trace(path: &Path) -> Result<(Trace, bool), ReadError> {
    let unreadable = |reason: String| ReadError::Unreadable {
        path: path.display().to_string(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| unreadable(format!("cannot read: {e}")))?;
    let mut trace = Trace::default();
    let mut truncated = false;
    let stream = mcap::MessageStream::new(&bytes)
        .map_err(|e| unreadable(format!("not an MCAP file: {e}")))?;
    for message in stream {
        let message = match message {
            Ok(m) => m,
            Err(e) => {
                if trace.topics.is_empty() {
                    return Err(unreadable(format!("no complete message: {e}")));
                }
                truncated = true;
                break;
            }
        };
        if message.channel.message_encoding != "json" {
            continue;
        }
        let value: Value = serde_json::from_slice(&message.data).map_err(|e| {
            unreadable(format!(
                "channel '{}': message at {} ns is not JSON: {e}",
                message.channel.topic, message.log_time
            ))
        })?;
        trace
            .topics
            .entry(message.channel.topic.clone())
            .or_default()
            .push((message.log_time, value));
    }
    for records in trace.topics.values_mut() {
        records.sort_by_key(|(t, _)| *t);
    }
    let indexed = match mcap::Summary::read(&bytes) {
        Ok(Some(summary)) => summary
            .metadata_indexes
            .iter()
            .map(|index| mcap::read::metadata(&bytes, index))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| format!("a metadata record of the summary's index is unreadable: {e}")),
        Ok(None) => Err(String::new()),
        Err(e) => {
            truncated = true;
            Err(format!(
                "no readable summary ({e}): the file was not closed"
            ))
        }
    };
    match indexed {
        Ok(records) => records
            .into_iter()
            .for_each(|m| trace.metadata.extend(m.metadata)),
        Err(warning) => {
            if !warning.is_empty() {
                trace.warnings.push(warning);
            }
            linear_metadata(&bytes, &mut trace);
        }
    }
    Ok((trace, truncated))
}

/// Collects the metadata records from the file's record stream, up to the first unreadable record (the writer
/// puts them at the start, outside any chunk, so a killed writer's file still has them).
fn linear_metadata(bytes: &[u8], trace: &mut Trace) {
    let options = mcap::read::Options::IgnoreEndMagic.into();
    let records = match mcap::read::LinearReader::new_with_options(bytes, options) {
        Ok(records) => records,
        Err(e) => {
            trace.warnings.push(format!("metadata unreadable: {e}"));
            return;
        }
    };
    for record in records {
        match record {
            Ok(mcap::records::Record::Metadata(m)) => trace.metadata.extend(m.metadata),
            Ok(_) => {}
            Err(e) => {
                // A cut file ends in a partial record: that is `truncated`, unless no metadata came before it.
                if trace.metadata.is_empty() {
                    trace.warnings.push(format!(
                        "no metadata record before an unreadable record: {e}"
                    ));
                }
                break;
            }
        }
    }
}
