//! Helpers shared by the end-to-end tests.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs `shared/tools/mcap_check.py` on a log: (passed, report).
pub fn mcap_check(path: &Path, args: &[&str]) -> (bool, String) {
    let tool = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/tools/mcap_check.py");
    assert!(tool.exists(), "{} missing", tool.display());
    let o = Command::new("python3")
        .arg(&tool)
        .arg(path)
        .args(args)
        .output()
        .expect("python3");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert_ne!(
        o.status.code(),
        Some(2),
        "mcap_check could not run (missing Python packages?): {text}"
    );
    (o.status.success(), text)
}
