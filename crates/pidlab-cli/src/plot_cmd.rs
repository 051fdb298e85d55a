//! `pidlab plot`: pictures of a run drawn from its log, by the project's own plotting.

use crate::args::finite;
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;

/// `pidlab plot …`.
#[derive(Debug, Subcommand)]
pub enum PlotCommand {
    /// The cavity, its baffles and the particles seen from above in the cavity's own frame, at
    /// a few instants, as Foxglove's 3D panel places them (SVG).
    TopView(TopViewArgs),
}

/// Arguments of `pidlab plot top-view`.
#[derive(Debug, Args)]
pub struct TopViewArgs {
    /// A run's MCAP log.
    log: PathBuf,
    /// Instants to draw, s (each shows the last particle message at or before it).
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 1.0, 2.0], value_parser = finite)]
    times_s: Vec<f64>,
    /// The SVG to write.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(c: PlotCommand) -> Result<()> {
    match c {
        PlotCommand::TopView(a) => top_view(a),
    }
}

fn top_view(a: TopViewArgs) -> Result<()> {
    pidlab_run::OutputPaths::new()
        .input("log", &a.log)
        .output("--out", Some(&a.out))
        .check()?;
    if crate::output::dry_run_stops(format_args!(
        "draw {} instant(s) of {} into {}",
        a.times_s.len(),
        a.log.display(),
        a.out.display()
    )) {
        return Ok(());
    }
    let views = pidlab_log::check::top_views(&a.log, &a.times_s).map_err(anyhow::Error::msg)?;
    // Each panel is the last particle message at or before its time: say so where that is far
    // from the time asked for (beyond the log's end, or between sparse particle messages).
    for (t, v) in a.times_s.iter().zip(&views) {
        if (t - v.t_s).abs() > 0.05 {
            eprintln!(
                "note: --times-s {t}: the log's particles nearest before it are at {:.3} s; drew \
                 those",
                v.t_s
            );
        }
    }
    let panels: Vec<pidlab_plot::TopPanel> = views
        .iter()
        .map(|v| pidlab_plot::TopPanel {
            title: format!("t = {:.2} s ({} particles)", v.t_s, v.particles.len()),
            walls_m: v.walls_m.clone(),
            baffles: v.baffles.clone(),
            particles: v.particles.clone(),
        })
        .collect();
    let name = a
        .log
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    pidlab_plot::top_views(
        &a.out,
        &format!("{name}: the cavity from above, in the flywheel's frame"),
        &panels,
    )
    .with_context(|| format!("--out {}", a.out.display()))?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}
