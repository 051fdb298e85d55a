//! Output paths are checked before the first step: none may name an input (the scene, a ground
//! record) or another output, counting the `.partial` names they are written under; a file
//! goes into a folder that exists, a folder output is one that can be made.

use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// The name an output is written under until its run completes: the one the log uses.
pub use pidlab_log::partial_path;

/// The inputs and outputs of one run, named as the user gave them (`--out`, `scene`).
#[derive(Debug, Default, Clone)]
pub struct OutputPaths {
    inputs: Vec<(String, PathBuf)>,
    outputs: Vec<(String, PathBuf)>,
    folders: Vec<(String, PathBuf)>,
}

/// The folder a file output goes into (`.` for a bare name).
fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// An absolute, normalised form of a path that may not exist yet: the canonical parent joined
/// with the file name (so `./q.toml` and `q.toml` compare equal, and so do links).
fn resolved(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()
            .map(|d| d.join(path))
            .unwrap_or_else(|_| path.to_path_buf())
    };
    match (abs.parent(), abs.file_name()) {
        (Some(dir), Some(name)) => dir
            .canonicalize()
            .map(|d| d.join(name))
            .unwrap_or(abs.clone()),
        _ => abs,
    }
}

impl OutputPaths {
    /// No paths yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The files a run of `scene` reads: the scene file (at `scene_path`, as the user named
    /// it), and the ground record of a `record` excitation.
    pub fn of_scene(scene: &pidlab_scene::LoadedScene, scene_path: &Path) -> Self {
        let mut p = Self::new().input("scene", scene_path);
        if let Some(e) = &scene.scene.excitation
            && e.kind == pidlab_scene::ExcitationKind::Record
            && let Some(rec) = &e.path
        {
            p = p.input("excitation.path", &scene.base_dir.join(rec));
        }
        p
    }

    /// An input the run reads (`what` names it in the error: `scene`, `excitation.path`).
    pub fn input(mut self, what: &str, path: &Path) -> Self {
        self.inputs.push((what.to_string(), path.to_path_buf()));
        self
    }

    /// An output the run writes, if given (`what` is its flag: `--out`).
    pub fn output(mut self, what: &str, path: Option<&Path>) -> Self {
        if let Some(p) = path {
            self.outputs.push((what.to_string(), p.to_path_buf()));
        }
        self
    }

    /// A folder the command writes into (`--report DIR`): made when the command writes, so
    /// it may not exist yet, but it may not be a file, and the folder it would be made in must
    /// be a folder.
    pub fn folder(mut self, what: &str, path: Option<&Path>) -> Self {
        if let Some(p) = path {
            self.folders.push((what.to_string(), p.to_path_buf()));
        }
        self
    }

    /// Refuses an output that names an input or another output (final or `.partial` name), an
    /// existing directory, or a file whose folder does not exist; and a folder output that is a
    /// file or lies under one. Nothing is created.
    pub fn check(&self) -> Result<()> {
        for (flag, p) in &self.folders {
            if p.exists() && !p.is_dir() {
                return Err(Error::Paths(format!(
                    "{flag} {}: is a file; allowed a folder (made if missing)",
                    p.display()
                )));
            }
            // The nearest part of the path that exists must be a folder.
            let mut at = p.as_path();
            while !at.exists() {
                match at.parent() {
                    Some(q) if !q.as_os_str().is_empty() => at = q,
                    _ => break,
                }
            }
            if at.exists() && !at.is_dir() {
                return Err(Error::Paths(format!(
                    "{flag} {}: {} is a file, so the folder cannot be made there",
                    p.display(),
                    at.display()
                )));
            }
        }
        for (flag, p) in &self.outputs {
            let dir = parent_of(p);
            if !dir.is_dir() {
                return Err(Error::Paths(format!(
                    "{flag} {}: the folder {} does not exist; allowed a file in an existing \
                     folder (make it first: mkdir -p {})",
                    p.display(),
                    dir.display(),
                    dir.display()
                )));
            }
        }
        let inputs: Vec<(String, PathBuf, PathBuf)> = self
            .inputs
            .iter()
            .map(|(w, p)| (w.clone(), p.clone(), resolved(p)))
            .collect();
        let mut seen: Vec<(String, PathBuf, PathBuf)> = Vec::new();
        for (flag, p) in &self.outputs {
            if p.is_dir() {
                return Err(Error::Paths(format!(
                    "{flag} {}: is a directory; allowed a file path",
                    p.display()
                )));
            }
            for name in [p.clone(), partial_path(p)] {
                let r = resolved(&name);
                if let Some((what, ip, _)) = inputs.iter().find(|(_, _, q)| *q == r) {
                    return Err(Error::Paths(format!(
                        "{flag} {}: would overwrite the input {what} {}; allowed a path that \
                         names no input",
                        p.display(),
                        ip.display()
                    )));
                }
                if let Some((other, op, _)) = seen.iter().find(|(_, _, q)| *q == r) {
                    return Err(Error::Paths(format!(
                        "{flag} {}: the same file as {other} {}; allowed a path that names no \
                         other output",
                        p.display(),
                        op.display()
                    )));
                }
            }
            seen.push((flag.clone(), p.clone(), resolved(p)));
            seen.push((flag.clone(), p.clone(), resolved(&partial_path(p))));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("pidlab-outputs-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn partial_appends_to_the_whole_name() {
        assert_eq!(
            partial_path(Path::new("a/run.mcap")),
            PathBuf::from("a/run.mcap.partial")
        );
        assert_eq!(partial_path(Path::new("x")), PathBuf::from("x.partial"));
    }

    #[test]
    fn distinct_paths_pass_and_collisions_are_named() {
        let d = dir("collide");
        let scene = d.join("s.toml");
        std::fs::write(&scene, "name = \"s\"").unwrap();
        let ok = OutputPaths::new()
            .input("scene", &scene)
            .output("--out", Some(&d.join("r.mcap")))
            .output("--csv", Some(&d.join("r.csv")))
            .output("--summary", None);
        assert!(ok.check().is_ok());
        let e = OutputPaths::new()
            .input("scene", &scene)
            .output("--out", Some(&d.join("./s.toml")))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("--out") && e.contains("input scene"), "{e}");
        // Writing s.toml.partial would clobber an input named so.
        let e = OutputPaths::new()
            .input("excitation.path", &scene)
            .output("--csv", Some(&d.join("s")))
            .check();
        assert!(e.is_ok(), "s.partial is not s.toml");
        let e = OutputPaths::new()
            .output("--out", Some(&d.join("a")))
            .output("--csv", Some(&d.join("a.partial")))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("--csv") && e.contains("--out"), "{e}");
        let e = OutputPaths::new()
            .output("--out", Some(&d))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("directory"), "{e}");
    }

    #[test]
    fn a_file_in_a_missing_folder_is_refused_and_a_folder_output_may_be_made() {
        let d = dir("folders");
        let e = OutputPaths::new()
            .output("--summary", Some(&d.join("nodir/x.json")))
            .check()
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--summary")
                && e.contains("the folder")
                && e.contains("nodir does not exist"),
            "{e}"
        );
        // A bare file name goes into the working directory, which exists.
        assert!(
            OutputPaths::new()
                .output("--out", Some(Path::new("x.mcap")))
                .check()
                .is_ok()
        );
        // A report folder two levels down is made when written.
        assert!(
            OutputPaths::new()
                .folder("--report", Some(&d.join("a/b")))
                .check()
                .is_ok()
        );
        std::fs::write(d.join("f"), "x").unwrap();
        let e = OutputPaths::new()
            .folder("--report", Some(&d.join("f")))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a file"), "{e}");
        let e = OutputPaths::new()
            .folder("--report", Some(&d.join("f/sub")))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot be made"), "{e}");
    }
}
