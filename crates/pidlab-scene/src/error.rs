//! Scene errors: every problem with its key path, value, allowed range and position.

use std::fmt;

/// One problem found in a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Issue {
    /// Dotted key path (`particles.radius_m`).
    pub key: String,
    /// The offending value, as written.
    pub value: String,
    /// What is allowed, or what is wrong.
    pub allowed: String,
    /// 1-based line and column of the key in the file, when known.
    pub at: Option<(usize, usize)>,
    /// The override (`KEY=VALUE`) that set this value, when one did: the file's line would
    /// point at a value the user did not write.
    pub overridden_by: Option<String>,
}

/// Everything wrong with a scene file, reported together.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct SceneError {
    /// The file (or `<string>`).
    pub file: String,
    /// The problems, in file order.
    pub issues: Vec<Issue>,
}

impl SceneError {
    /// An error with one issue.
    pub(crate) fn one(
        file: &str,
        key: &str,
        value: impl Into<String>,
        allowed: impl Into<String>,
        at: Option<(usize, usize)>,
    ) -> Self {
        Self {
            file: file.to_string(),
            issues: vec![Issue {
                key: key.to_string(),
                value: value.into(),
                allowed: allowed.into(),
                at,
                overridden_by: None,
            }],
        }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, i) in self.issues.iter().enumerate() {
            if k > 0 {
                writeln!(f)?;
            }
            match (i.at, &i.overridden_by) {
                (_, Some(o)) => write!(f, "{}: (set by the override {o}) ", self.file)?,
                (Some((l, c)), None) => write!(f, "{}:{l}:{c}: ", self.file)?,
                (None, None) => write!(f, "{}: ", self.file)?,
            }
            if i.value.is_empty() {
                write!(f, "{}: {}", i.key, i.allowed)?;
            } else {
                write!(
                    f,
                    "{} = {} is out of range: allowed {}",
                    i.key, i.value, i.allowed
                )?;
            }
        }
        Ok(())
    }
}
