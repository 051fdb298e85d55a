//! Helpers for the end-to-end tests.

use pidlab_log::check::{Requirements, check_file};
use std::path::Path;

/// Reads a log back with `pidlab_log::check` (the `mcap` crate, the foxglove crate's schema
/// types, JSON Schema validation, timestamps, frames, closure): (passed, report).
///
/// `args` uses the spelling of `tools/check-mcap.py`, the independent Python check that
/// `.ci/run` runs: `--require-topic T`, `--require-schema S`, `--min-messages T=N`
/// (`--strict` is accepted; every finding here is an error).
pub fn mcap_check(path: &Path, args: &[&str]) -> (bool, String) {
    let mut req = Requirements::default();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match *a {
            "--strict" => {}
            "--require-topic" => req.topics.push(it.next().expect("topic").to_string()),
            "--require-schema" => req.schemas.push(it.next().expect("schema").to_string()),
            "--min-messages" => {
                let (t, n) = it.next().expect("T=N").rsplit_once('=').expect("T=N");
                req.min_messages
                    .push((t.to_string(), n.parse().expect("N")));
            }
            other => panic!("mcap_check: unknown argument {other}"),
        }
    }
    let report = check_file(path, &req);
    (report.ok(), report.to_string())
}
