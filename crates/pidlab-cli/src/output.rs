//! Error messages on one line, JSON on stdout, readable tables.

use comfy_table::{Table, presets};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};

/// `pidlab --dry-run …`: every command checks its inputs and outputs, says what it would
/// compute, and stops before computing.
static DRY_RUN: AtomicBool = AtomicBool::new(false);

/// Sets `--dry-run` for this process.
pub fn set_dry_run(on: bool) {
    DRY_RUN.store(on, Ordering::SeqCst);
}

/// Whether `--dry-run` was given.
pub fn dry_run_enabled() -> bool {
    DRY_RUN.load(Ordering::SeqCst)
}

/// With `--dry-run`, prints what the command would compute (every input and output was checked
/// before this is called) and returns true: the caller returns without computing.
pub fn dry_run_stops(what: impl std::fmt::Display) -> bool {
    let on = DRY_RUN.load(Ordering::SeqCst);
    if on {
        println!("dry run: inputs and outputs checked; would {what}; nothing computed");
    }
    on
}

/// Turns a model error into a message that names the command-line flag (`--delta1`) rather
/// than the API field (`delta1`).
pub fn flag_error(e: pidlab_model::Error) -> anyhow::Error {
    match e {
        pidlab_model::Error::OutOfRange {
            name,
            value,
            allowed,
        } => anyhow::anyhow!(
            "--{} = {value} is out of range: allowed {allowed}",
            name.replace('_', "-")
        ),
        pidlab_model::Error::Unreachable {
            method,
            name,
            target,
            detail,
        } => anyhow::anyhow!(
            "--{} = {target}: no {method} design within the bounds reaches it ({detail})",
            name.replace('_', "-")
        ),
        other => anyhow::anyhow!(other),
    }
}

/// The whole error chain on one line.
pub fn one_line(e: &anyhow::Error) -> String {
    let s = format!("{e:#}");
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// clap's error without the usage block, on one line.
pub fn one_line_clap_error(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let head = text
        .split("\n\nUsage:")
        .next()
        .unwrap_or(&text)
        .split("\n\nFor more information")
        .next()
        .unwrap_or(&text);
    let mut line = head.split_whitespace().collect::<Vec<_>>().join(" ");
    if !line.starts_with("error:") {
        line = format!("error: {line}");
    }
    line
}

/// Prints a value as pretty JSON on stdout.
pub fn print_json(v: &impl Serialize) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

/// A table with a header row, in a compact style that survives plain terminals and logs.
pub fn table(header: &[&str]) -> Table {
    let mut t = Table::new();
    t.load_style(presets::ASCII_BORDERS_ONLY_CONDENSED);
    t.set_header(header.to_vec());
    t
}

/// A table with a header row and these rows (a row may be shorter than the header).
pub fn table_of(header: &[&str], rows: impl IntoIterator<Item = Vec<String>>) -> Table {
    let mut t = table(header);
    for r in rows {
        t.add_row(r);
    }
    t
}

/// A two-column "quantity | value" table.
pub fn pairs(rows: &[(&str, String)]) -> Table {
    table_of(
        &["quantity", "value"],
        rows.iter().map(|(k, v)| vec![k.to_string(), v.clone()]),
    )
}

/// A flag that Ctrl-C raises: the command's runs stop cleanly at their next check.
pub fn ctrl_c_flag() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let raised = stop.clone();
    let _ = ctrlc::set_handler(move || raised.store(true, std::sync::atomic::Ordering::SeqCst));
    stop
}

/// A bar of unknown length yet, in this `template` (hidden when `quiet`).
pub fn bar(quiet: bool, template: &str) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let style = indicatif::ProgressStyle::with_template(template)
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    indicatif::ProgressBar::new(0).with_style(style)
}

/// Formats a number with `digits` significant digits (shared with the reports).
pub use pidlab_plot::sig;

/// Progress of a long command counted in whole units (DEM runs, grid points): a bar with the
/// count, the time spent and the time left on a terminal; on anything else (a log file, a CI
/// job) one line per unit done, so a long command is never silent.
pub struct Progress {
    bar: indicatif::ProgressBar,
    plain: Option<std::sync::Mutex<u64>>,
    what: String,
    len: u64,
    start: std::time::Instant,
}

/// 42 s, 3 min 5 s, 1 h 12 min.
pub fn duration_words(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, (s % 3600) / 60),
    }
}

impl Progress {
    /// `len` units of `what` ("calibration points", "coupled DEM runs").
    pub fn new(len: u64, what: &str) -> Self {
        use std::io::IsTerminal as _;
        let terminal = std::io::stderr().is_terminal();
        let bar = if terminal {
            let b = indicatif::ProgressBar::new(len);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} {msg} [{bar:40}] {pos}/{len}, {elapsed} spent, about {eta} left",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_message(what.to_string());
            b.enable_steady_tick(std::time::Duration::from_millis(250));
            b
        } else {
            eprintln!("{what}: 0 of {len} done");
            indicatif::ProgressBar::hidden()
        };
        Self {
            bar,
            plain: (!terminal).then(|| std::sync::Mutex::new(0)),
            what: what.to_string(),
            len,
            start: std::time::Instant::now(),
        }
    }

    /// One more unit done.
    pub fn inc(&self) {
        self.bar.inc(1);
        if let Some(m) = &self.plain
            && let Ok(mut done) = m.lock()
        {
            *done += 1;
            let spent = self.start.elapsed().as_secs_f64();
            let left = spent / *done as f64 * self.len.saturating_sub(*done) as f64;
            eprintln!(
                "{}: {} of {} done, {} spent, about {} left",
                self.what,
                *done,
                self.len,
                duration_words(spent),
                duration_words(left)
            );
        }
    }

    /// Clears the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// 3.2 s, 4.5 min, 2.1 h, 3.4 days.
pub fn human_duration(s: f64) -> String {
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
