//! Error messages on one line, JSON on stdout, readable tables.

use comfy_table::{Table, presets};
use serde::Serialize;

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

/// Formats a number with `digits` significant digits (shared with the reports).
pub use pidlab_plot::sig;
