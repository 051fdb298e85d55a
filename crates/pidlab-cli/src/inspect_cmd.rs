//! `pidlab inspect LOG`: what an MCAP log holds (channels, duration, the run's status), and with
//! `--check` the log read back as Foxglove reads it.

use crate::output::{print_json, sig, table};
use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `pidlab inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The MCAP log.
    log: PathBuf,
    /// Also read every message back and check the log as Foxglove reads it (decoding, schemas,
    /// timestamps, frames, index); exits non-zero if a check fails.
    #[arg(long)]
    check: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Serialize)]
struct ChannelInfo {
    topic: String,
    schema: String,
    encoding: String,
    messages: u64,
}

#[derive(Debug, Serialize)]
struct Inspection {
    file: String,
    messages: u64,
    start_s: f64,
    end_s: f64,
    duration_s: f64,
    channels: Vec<ChannelInfo>,
    metadata: Vec<String>,
    attachments: Vec<String>,
    run_info: Option<serde_json::Value>,
    /// With --check: the log read back as Foxglove reads it.
    #[serde(skip_serializing_if = "Option::is_none")]
    check: Option<pidlab_log::check::CheckReport>,
}

pub fn inspect(a: InspectArgs) -> Result<()> {
    let bytes = std::fs::read(&a.log).with_context(|| format!("reading {}", a.log.display()))?;
    let summary = mcap::Summary::read(&bytes)
        .map_err(|e| anyhow::anyhow!("{}: not a readable MCAP file: {e}", a.log.display()))?
        .ok_or_else(|| {
            anyhow::anyhow!(
                "{}: the MCAP has no summary section (not closed?)",
                a.log.display()
            )
        })?;
    let stats = summary.stats.clone().unwrap_or_default();
    let mut channels: Vec<ChannelInfo> = summary
        .channels
        .values()
        .map(|c| ChannelInfo {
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
    let mut run_info = None;
    for m in
        mcap::MessageStream::new(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", a.log.display()))?
    {
        let m = m.map_err(|e| anyhow::anyhow!("{}: {e}", a.log.display()))?;
        if m.channel.topic == "/run/info" {
            run_info = serde_json::from_slice(&m.data).ok();
        }
    }
    let ins = Inspection {
        file: a.log.display().to_string(),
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
        check: a.check.then(|| {
            pidlab_log::check::check_file(&a.log, &pidlab_log::check::Requirements::default())
        }),
    };
    let failed = ins.check.as_ref().is_some_and(|c| !c.ok());
    if a.json {
        print_json(&ins)?;
        if failed {
            anyhow::bail!("{}: the log check failed", a.log.display());
        }
        return Ok(());
    }
    println!(
        "{}: {} messages, t = {:.4} … {:.4} s ({:.4} s)",
        ins.file, ins.messages, ins.start_s, ins.end_s, ins.duration_s
    );
    let mut t = table(&["topic", "schema", "encoding", "messages"]);
    for c in &ins.channels {
        t.add_row(vec![
            c.topic.clone(),
            c.schema.clone(),
            c.encoding.clone(),
            c.messages.to_string(),
        ]);
    }
    println!("{t}");
    println!(
        "metadata: {}; attachments: {}",
        ins.metadata.join(", "),
        ins.attachments.join(", ")
    );
    if let Some(info) = &ins.run_info {
        // The end message's summary (docs/logging.md): a log of a run that never ended has
        // only the start message, and says so.
        let summary = info.get("summary").filter(|v| !v.is_null());
        let get = |v: Option<&serde_json::Value>, k: &str| {
            v.and_then(|v| v.get(k))
                .map_or("-".to_string(), |v| match v {
                    serde_json::Value::String(s) => s.clone(),
                    serde_json::Value::Number(n) => n
                        .as_f64()
                        .filter(|_| !n.is_u64())
                        .map_or(n.to_string(), |x| sig(x, 5)),
                    other => other.to_string(),
                })
        };
        println!(
            "run: status {}, scene {}, seed {}, {} particles",
            get(Some(info), "status"),
            get(Some(info), "scene"),
            get(Some(info), "seed"),
            get(Some(info), "particles"),
        );
        if summary.is_some() {
            println!(
                "summary: {} steps to t = {} s, u_rms {} m, u_peak {} m, F_rms {} N (one PID), \
                 energy closure {}",
                get(summary, "steps"),
                get(summary, "duration_s"),
                get(summary, "u_rms_m"),
                get(summary, "u_peak_m"),
                get(summary, "force_rms_n"),
                get(summary, "energy_closure_error"),
            );
        } else {
            println!("summary: none (the log has no end message: the run did not finish)");
        }
    }
    if let Some(c) = &ins.check {
        println!("{c}");
    }
    if failed {
        anyhow::bail!("{}: the log check failed", a.log.display());
    }
    Ok(())
}
