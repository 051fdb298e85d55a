//! [`Scene`]: a scene file loaded and validated once, the value every library takes, and its
//! typed variants.

use crate::variant::{Change, Motion};
use crate::{LoadedScene, SceneError, SceneFile, ValidScene, ValidateOptions};
use std::path::Path;

/// A scene loaded and validated once: its file as parsed ([`Scene::file`]), its text and hash,
/// and the run's typed configuration ([`Scene::valid`]: the DEM configuration, the ground
/// record, the derived quantities). Variants are made by typed methods
/// ([`Scene::with_seed`], [`Scene::with_motion`], [`Scene::with`]), each validated again.
///
/// ```
/// # fn main() -> Result<(), pidlab_scene::SceneError> {
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/paper-sec33-white-noise.toml");
/// let scene = pidlab_scene::Scene::load(path)?;
/// let other = scene.with_seed(scene.file().seed + 1)?;
/// assert_eq!(other.file().seed, scene.file().seed + 1);
/// assert_ne!(other.hash(), scene.hash());
/// # Ok(()) }
/// ```
#[derive(Debug, Clone)]
pub struct Scene {
    loaded: LoadedScene,
    valid: ValidScene,
}

impl Scene {
    /// Reads, parses and validates a scene file; every problem at once, each with its
    /// file:line:column, key, value and allowed range.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SceneError> {
        Self::load_with(path, &[])
    }

    /// [`Scene::load`] with `KEY=VALUE` overrides applied to the file's text first, as the
    /// CLI's `--set` (a problem with a key they set is reported as theirs).
    pub fn load_with(path: impl AsRef<Path>, sets: &[String]) -> Result<Self, SceneError> {
        Self::validated(
            LoadedScene::load(path.as_ref(), sets)?,
            &ValidateOptions::default(),
        )
    }

    /// Validates a parsed scene.
    pub fn validated(loaded: LoadedScene, opts: &ValidateOptions) -> Result<Self, SceneError> {
        let valid = loaded.validate_with(opts)?;
        Ok(Self { loaded, valid })
    }

    /// The scene file as parsed (after overrides and changes).
    pub fn file(&self) -> &SceneFile {
        &self.loaded.scene
    }

    /// The run's configuration, checked.
    pub fn valid(&self) -> &ValidScene {
        &self.valid
    }

    /// The parsed scene with its text and where it came from.
    pub fn loaded(&self) -> &LoadedScene {
        &self.loaded
    }

    /// The scene's text after overrides and changes (what the log attaches).
    pub fn text(&self) -> &str {
        &self.loaded.text
    }

    /// Where it came from (for messages).
    pub fn path(&self) -> &str {
        &self.loaded.file
    }

    /// FNV-1a of the text ([`LoadedScene::hash`]): names the exact input a result came from.
    pub fn hash(&self) -> String {
        self.loaded.hash()
    }

    /// The stationary spectrum that stands for the scene's synthetic motion
    /// ([`crate::stationary_spectrum`]); `None` for harmonic and recorded motions.
    pub fn stationary_spectrum(&self) -> Option<pidlab_model::history::GroundSpectrum> {
        crate::stationary_spectrum(&self.loaded, &self.valid)
    }

    /// Both halves, for the functions that still take them apart.
    pub fn into_parts(self) -> (LoadedScene, ValidScene) {
        (self.loaded, self.valid)
    }

    /// This scene with typed changes, validated again (a change whose value is out of range is
    /// reported like a file's, naming the change).
    pub fn with(&self, changes: &[Change]) -> Result<Self, SceneError> {
        if changes.is_empty() {
            return Ok(self.clone());
        }
        Self::validated(
            self.loaded.with_changes(changes)?,
            &ValidateOptions::default(),
        )
    }

    /// The same scene with another seed (placement and synthetic motions).
    pub fn with_seed(&self, seed: u64) -> Result<Self, SceneError> {
        self.with(&[Change::Seed(seed)])
    }

    /// The same scene with another duration after settling. s.
    pub fn with_duration_s(&self, duration_s: f64) -> Result<Self, SceneError> {
        self.with(&[Change::DurationS(duration_s)])
    }

    /// The same scene under another ground motion.
    pub fn with_motion(&self, motion: Motion) -> Result<Self, SceneError> {
        self.with(&[Change::Motion(motion)])
    }

    /// The same scene with `KEY=VALUE` overrides, as a user's `--set` (keys by their names in
    /// the file: docs/scenes.md); for what a user types, not for what a library varies.
    pub fn with_overrides(&self, sets: &[String]) -> Result<Self, SceneError> {
        let l = &self.loaded;
        let mut all = l.overrides.clone();
        all.extend_from_slice(sets);
        let mut loaded = LoadedScene::from_text(&l.text, &l.file, l.base_dir.clone(), sets)?;
        loaded.overrides = all;
        Self::validated(loaded, &ValidateOptions::default())
    }
}
