//! A log read back (feature `check`): what it holds (channels, metadata, attachments, the run's
//! `/run/info`) and its flat JSON time series as columns. `pidlab inspect` prints it; the Python
//! package's `pidlab.read_log` returns it.

use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// One channel of a log.
#[derive(Debug, Clone, Serialize)]
pub struct Channel {
    /// Topic.
    pub topic: String,
    /// Schema name (empty when it has none).
    pub schema: String,
    /// Message encoding.
    pub encoding: String,
    /// Messages on it.
    pub messages: u64,
}

/// What a log holds.
#[derive(Debug, Clone, Serialize)]
pub struct Contents {
    /// The file.
    pub file: String,
    /// Messages in all.
    pub messages: u64,
    /// Log time of the first message. s.
    pub start_s: f64,
    /// Log time of the last message. s.
    pub end_s: f64,
    /// `end_s - start_s`. s.
    pub duration_s: f64,
    /// Channels, by topic.
    pub channels: Vec<Channel>,
    /// Names of the metadata records.
    pub metadata: Vec<String>,
    /// Names of the attachments.
    pub attachments: Vec<String>,
    /// The last `/run/info` message (the end one when the run ended: it carries the summary).
    pub run_info: Option<serde_json::Value>,
    /// The flat JSON time series ([`crate::JSON_TOPICS`] but `/run/info`): topic → field →
    /// one value per message, in log order. Not serialized (it is the bulk of the log).
    #[serde(skip)]
    pub series: BTreeMap<String, BTreeMap<String, Vec<f64>>>,
}

/// Why a log could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// The bytes are not a readable MCAP, or it has no summary section.
    #[error("{path}: {message}")]
    Mcap {
        /// The file.
        path: String,
        /// What the reader said.
        message: String,
    },
}

/// Reads `path`: its summary section, every message of `/run/info` and of the time series.
pub fn read(path: &Path) -> Result<Contents, ReadError> {
    let file = path.display().to_string();
    let mcap_err = |message: String| ReadError::Mcap {
        path: file.clone(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        path: file.clone(),
        source,
    })?;
    let summary = mcap::Summary::read(&bytes)
        .map_err(|e| mcap_err(format!("not a readable MCAP file: {e}")))?
        .ok_or_else(|| mcap_err("the MCAP has no summary section (not closed?)".into()))?;
    let stats = summary.stats.clone().unwrap_or_default();
    let mut channels: Vec<Channel> = summary
        .channels
        .values()
        .map(|c| Channel {
            topic: c.topic.clone(),
            schema: c.schema.as_ref().map_or(String::new(), |s| s.name.clone()),
            encoding: c.message_encoding.clone(),
            messages: stats
                .channel_message_counts
                .get(&c.id)
                .copied()
                .unwrap_or(0),
        })
        .collect();
    channels.sort_by(|x, y| x.topic.cmp(&y.topic));
    let series_topics = &crate::JSON_TOPICS[..crate::JSON_TOPICS.len() - 1];
    let mut series: BTreeMap<String, BTreeMap<String, Vec<f64>>> = BTreeMap::new();
    let mut run_info = None;
    for m in mcap::MessageStream::new(&bytes).map_err(|e| mcap_err(e.to_string()))? {
        let m = m.map_err(|e| mcap_err(e.to_string()))?;
        let topic = m.channel.topic.as_str();
        if topic == "/run/info" {
            run_info = serde_json::from_slice(&m.data).ok();
        } else if series_topics.contains(&topic) {
            let v: serde_json::Map<String, serde_json::Value> = serde_json::from_slice(&m.data)
                .map_err(|e| mcap_err(format!("{topic}: a message is not a JSON object: {e}")))?;
            let cols = series.entry(topic.to_string()).or_default();
            for (k, x) in v {
                // Every field of these channels is a number (their schemas say so); null is
                // how JSON carries a non-finite one.
                cols.entry(k)
                    .or_default()
                    .push(x.as_f64().unwrap_or(f64::NAN));
            }
        }
    }
    Ok(Contents {
        file,
        messages: stats.message_count,
        start_s: stats.message_start_time as f64 * 1e-9,
        end_s: stats.message_end_time as f64 * 1e-9,
        duration_s: (stats
            .message_end_time
            .saturating_sub(stats.message_start_time)) as f64
            * 1e-9,
        channels,
        metadata: summary
            .metadata_indexes
            .iter()
            .map(|m| m.name.clone())
            .collect(),
        attachments: summary
            .attachment_indexes
            .iter()
            .map(|x| x.name.clone())
            .collect(),
        run_info,
        series,
    })
}
