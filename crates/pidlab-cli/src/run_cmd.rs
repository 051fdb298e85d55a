//! `pidlab run`, `pidlab scene check` and `pidlab inspect`: arguments, progress and tables; the
//! run itself is `pidlab_run::Runner`.

use crate::output::{print_json, sig, table};
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use pidlab_run::{CsvSeries, McapLog, OutputPaths, Runner, Status};
use pidlab_scene::{ExcitationKind, LoadedScene, ValidScene, ValidateOptions};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Arguments of `pidlab run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scene file (TOML, see scenes/ and docs/scenes.md).
    scene: PathBuf,
    /// Write the MCAP log here (Foxglove replays it with no setup).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write the run summary (JSON) here.
    #[arg(long)]
    summary: Option<PathBuf>,
    /// Write the scalar time series (CSV, one row per output sample) here.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Override a scene key by its dotted path, validated like the file (repeatable):
    /// --set particles.count=100
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Run a scene whose solver.dt_s is far below the automatic step (refused otherwise).
    #[arg(long)]
    force: bool,
    /// No progress bar on stderr.
    #[arg(long)]
    quiet: bool,
    /// Also stream the log to Foxglove on ws://localhost:PORT while running (needs --out and
    /// the `live` cargo feature).
    #[cfg(feature = "live")]
    #[arg(long, value_name = "PORT")]
    live: Option<u16>,
}

/// `pidlab scene …`.
#[derive(Debug, Subcommand)]
pub enum SceneCommand {
    /// Validate a scene (every problem, with file:line:column), print its derived quantities
    /// and the cost of running it (particle-steps, and wall time at this machine's rate).
    Check(CheckArgs),
}

/// Arguments of `pidlab scene check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The scene file.
    scene: PathBuf,
    /// Override a scene key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Accept a solver.dt_s far below the automatic step.
    #[arg(long)]
    force: bool,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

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

/// Reads, parses and validates a scene (once: the run uses what this returns).
pub(crate) fn load(
    scene: &Path,
    sets: &[String],
    force: bool,
) -> Result<(LoadedScene, ValidScene)> {
    Ok(load_scene(scene, sets, force)?.into_parts())
}

/// [`load`] as one [`pidlab_scene::Scene`].
pub(crate) fn load_scene(
    scene: &Path,
    sets: &[String],
    force: bool,
) -> Result<pidlab_scene::Scene> {
    let loaded = LoadedScene::load(scene, sets).map_err(|e| anyhow::anyhow!("{e}"))?;
    pidlab_scene::Scene::validated(loaded, &ValidateOptions { force })
        .map_err(|e| anyhow::anyhow!("{e}"))
}

/// How long the cost measurement may step the scene.
const COST_BUDGET: Duration = Duration::from_millis(300);

pub fn scene(c: SceneCommand) -> Result<()> {
    let SceneCommand::Check(a) = c;
    let (_, v) = load(&a.scene, &a.sets, a.force)?;
    let d = v.derived;
    let cost = pidlab_run::estimate(&v, COST_BUDGET)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.scene.display()))?;
    if a.json {
        #[derive(Serialize)]
        struct Out<'a> {
            #[serde(flatten)]
            derived: &'a pidlab_scene::DerivedQuantities,
            cost: pidlab_run::Cost,
            warnings: &'a [String],
        }
        return print_json(&Out {
            derived: &d,
            cost,
            warnings: &v.warnings,
        });
    }
    let mut t = table(&["derived quantity", "value", "unit"]);
    let opt = |v: Option<f64>| v.map_or("-".to_string(), |x| sig(x, 5));
    for (k, v, u) in [
        (
            "flywheel inertia J_s",
            sig(d.flywheel_inertia_kg_m2, 5),
            "kg m^2",
        ),
        ("inertance m_in (one PID)", sig(d.inertance_kg, 5), "kg"),
        ("mu = n m_in / m", opt(d.mu), "-"),
        ("delta1 = n k_s / k", opt(d.delta1), "-"),
        ("structure frequency", opt(d.structure_frequency_hz), "Hz"),
        (
            "Hertz coefficient k_n (wall)",
            sig(d.hertz_coefficient_n_per_m1_5, 5),
            "N/m^1.5",
        ),
        ("Rayleigh time", sig(d.rayleigh_time_s, 4), "s"),
        ("Hertz time", sig(d.hertz_time_s, 4), "s"),
        (
            "expected impact speed",
            sig(d.impact_speed_m_per_s, 4),
            "m/s",
        ),
        ("time step dt", sig(d.dt_s, 4), "s"),
        ("automatic time step", sig(d.dt_auto_s, 4), "s"),
        ("particle mass (one)", sig(d.particle_mass_kg, 5), "kg"),
        (
            "filling ratio beta = N m_i / m0",
            sig(d.filling_ratio_beta, 4),
            "-",
        ),
        ("particles", d.particles.to_string(), "-"),
        ("steps (settling + run)", format!("{:.0}", d.steps), "-"),
        ("particle-steps", format!("{:.3e}", d.particle_steps), "-"),
        ("estimated wall time here", human_duration(cost.wall_s), ""),
    ] {
        t.add_row(vec![k.to_string(), v, u.to_string()]);
    }
    println!("{} is valid", a.scene.display());
    println!("{t}");
    for w in &v.warnings {
        println!("warning: {w}");
    }
    Ok(())
}

/// 3.2 s, 4.5 min, 2.1 h, 3.4 days.
fn human_duration(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else if s < 2.0 * 86400.0 {
        format!("{:.1} h", s / 3600.0)
    } else {
        format!("{:.3e} days", s / 86400.0)
    }
}

/// The files a run reads: the scene, and the ground record of a `record` excitation.
fn inputs(loaded: &LoadedScene, scene_path: &Path) -> OutputPaths {
    let mut p = OutputPaths::new().input("scene", scene_path);
    if let Some(e) = &loaded.scene.excitation
        && e.kind == ExcitationKind::Record
        && let Some(rec) = &e.path
    {
        p = p.input("excitation.path", &loaded.base_dir.join(rec));
    }
    p
}

pub fn run(a: RunArgs) -> Result<()> {
    let (loaded, valid) = load(&a.scene, &a.sets, a.force)?;
    // Before the first step: no output may name an input or another output, and every file
    // goes into a folder that exists.
    inputs(&loaded, &a.scene)
        .output("--out", a.out.as_deref())
        .output("--summary", a.summary.as_deref())
        .output("--csv", a.csv.as_deref())
        .check()?;
    #[cfg(feature = "live")]
    if a.live.is_some() && a.out.is_none() {
        anyhow::bail!("--live needs --out (the live view streams the log as it is written)");
    }
    for w in &valid.warnings {
        eprintln!("warning: {}: {w}", a.scene.display());
    }
    let d = valid.derived;
    if !a.quiet || crate::output::dry_run_enabled() {
        let cost = pidlab_run::estimate(&valid, COST_BUDGET)
            .map_err(|e| anyhow::anyhow!("{}: {e}", a.scene.display()))?;
        eprintln!(
            "{}: {} particles, dt = {:.3e} s, {:.0} steps ({:.3e} particle-steps), about {} here",
            a.scene.display(),
            d.particles,
            d.dt_s,
            d.steps,
            d.particle_steps,
            human_duration(cost.wall_s)
        );
    }
    if crate::output::dry_run_stops(format_args!(
        "settle and run {} for {} s",
        a.scene.display(),
        valid.duration_s
    )) {
        return Ok(());
    }
    if !a.quiet && a.out.is_none() && a.summary.is_none() && a.csv.is_none() {
        eprintln!(
            "note: no --out, --summary or --csv: nothing is written; the summary is printed at \
             the end"
        );
    }

    // Ctrl-C stops the loop cleanly; the outputs are closed and marked "interrupted".
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    #[allow(unused_mut)]
    let mut mcap = a.out.as_deref().map(McapLog::new);
    #[cfg(feature = "live")]
    if let Some(port) = a.live {
        let m = mcap
            .take()
            .ok_or_else(|| anyhow::anyhow!("--live needs --out"))?;
        mcap = Some(m.live(port));
        eprintln!("streaming to Foxglove on ws://localhost:{port}");
    }
    let mut csv = match &a.csv {
        Some(p) => Some(CsvSeries::create(p).with_context(|| format!("--csv {}", p.display()))?),
        None => None,
    };
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(0);
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} [{bar:40}] {msg} ETA {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    };
    let duration_s = valid.duration_s;
    let mut runner = Runner::new(&loaded, &valid)?
        .stop_flag(stop)
        .on_progress(|p| {
            bar.set_length(p.steps);
            bar.set_position(p.step);
            bar.set_message(format!(
                "t = {:.3}/{:.3} s, {:.2} M particle-steps/s",
                p.t_s,
                duration_s,
                p.particle_steps_per_s / 1e6
            ));
        });
    if !a.quiet && valid.settle_s > 0.0 {
        eprintln!(
            "settling {} particles for {} s…",
            d.particles, valid.settle_s
        );
    }
    let outcome = runner.run(&mut pidlab_run::observers(&mut mcap, &mut csv));
    bar.finish_and_clear();
    let summary = &outcome.summary;
    if let Some(p) = &a.summary {
        std::fs::write(p, serde_json::to_string_pretty(summary)?)
            .with_context(|| format!("writing --summary {}", p.display()))?;
    }
    if !a.quiet {
        if let Some(p) = mcap.as_ref().and_then(|m| m.written.as_ref()) {
            eprintln!("wrote {}", p.display());
        }
        // A prescribed drive has no structure: its u is no result, and its force is the drive's.
        let response = if loaded.scene.structure.is_some() {
            format!(
                "u_rms = {} m, F_rms = {} N (one PID)",
                sig(summary.u_rms_m, 4),
                sig(summary.force_rms_n, 4)
            )
        } else {
            format!(
                "no structure (prescribed drive); the drive's force F_rms = {} N, T_p rms = {} N m",
                sig(summary.force_rms_n, 4),
                sig(summary.torque_rms_n_m, 4)
            )
        };
        eprintln!(
            "{}: {} at t = {:.4} s, {} steps in {:.1} s ({:.2} M particle-steps/s); {response}, energy closure {:.2e}",
            summary.scene,
            summary.status.as_str(),
            summary.duration_s,
            summary.steps,
            summary.wall_time_s + summary.settle_wall_time_s,
            summary.particle_steps_per_s / 1e6,
            summary.energy_closure_error
        );
    }
    if let Some(e) = outcome.observer_errors.into_iter().next() {
        return Err(
            anyhow::Error::from(e).context(format!("{}: writing outputs", a.scene.display()))
        );
    }
    if let Some(e) = outcome.error {
        return Err(anyhow::Error::from(e).context(format!(
            "{}: the run stopped at t = {:.6} s",
            a.scene.display(),
            summary.duration_s
        )));
    }
    if summary.status == Status::Interrupted {
        anyhow::bail!(
            "{}: interrupted at t = {:.4} s (outputs closed and marked \"interrupted\")",
            a.scene.display(),
            summary.duration_s
        );
    }
    Ok(())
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
