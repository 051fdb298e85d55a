//! `pidlab inspect LOG`: what an MCAP log holds (channels, duration, the run's status), and with
//! `--check` the log read back as Foxglove reads it.

use crate::output::{print_json, sig, table};
use anyhow::Result;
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
struct Inspection {
    #[serde(flatten)]
    contents: pidlab_log::read::Contents,
    /// With --check: the log read back as Foxglove reads it.
    #[serde(skip_serializing_if = "Option::is_none")]
    check: Option<pidlab_log::check::CheckReport>,
}

pub fn inspect(a: InspectArgs) -> Result<()> {
    let ins = Inspection {
        contents: pidlab_log::read::read(&a.log)?,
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
    let c = &ins.contents;
    println!(
        "{}: {} messages, t = {:.4} … {:.4} s ({:.4} s)",
        c.file, c.messages, c.start_s, c.end_s, c.duration_s
    );
    let mut t = table(&["topic", "schema", "encoding", "messages"]);
    for ch in &c.channels {
        t.add_row(vec![
            ch.topic.clone(),
            ch.schema.clone(),
            ch.encoding.clone(),
            ch.messages.to_string(),
        ]);
    }
    println!("{t}");
    println!(
        "metadata: {}; attachments: {}",
        c.metadata.join(", "),
        c.attachments.join(", ")
    );
    if let Some(info) = &c.run_info {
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
    if let Some(report) = &ins.check {
        println!("{report}");
    }
    if failed {
        anyhow::bail!("{}: the log check failed", a.log.display());
    }
    Ok(())
}
