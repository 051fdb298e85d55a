//! `Calibration::of(&scene)`: a calibration's options, every default in one place
//! ([`CalibrationOptions::default`]), and the run.
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use pidlab_calibrate::Calibration;
//! let scene = pidlab_scene::Scene::load("scenes/paper-sec33-white-noise.toml")?;
//! // The scene's own grid (docs/calibration.md §2), two packings: intervals over the seeds.
//! let cal = Calibration::of(&scene).seeds(2).run()?;
//! cal.write("calibration.json".as_ref())?;
//! # Ok(()) }
//! ```

use crate::calibration::{Calibration, Error, calibrate, default_grid};
use pidlab_validate::{Observed, Observers};

use pidlab_validate::report::Grid;

/// What a calibration runs.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationOptions {
    /// Drive frequencies (at least two, to separate m_eq from k_eq). Hz. `None`: the scene's
    /// default grid ([`default_grid`]).
    pub frequencies_hz: Option<Vec<f64>>,
    /// Stroke amplitudes. m. `None`: the scene's default grid.
    pub amplitudes_m: Option<Vec<f64>>,
    /// Steady cycles identified per point (at least 2: one has no interval). Default 4.
    pub cycles: usize,
    /// Packings: 1 (the default) runs the scene's seed, with intervals over the steady cycles;
    /// N ≥ 2 runs the scene's seed and the N − 1 after it, with intervals over the seeds.
    pub seeds: u64,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        Self {
            frequencies_hz: None,
            amplitudes_m: None,
            cycles: 4,
            seeds: 1,
        }
    }
}

/// A calibration about to run: [`Calibration::of`].
pub struct Calibrate<'a> {
    scene: &'a pidlab_scene::Scene,
    options: CalibrationOptions,
    observers: Observers<'a>,
}

impl<'a> Observed<'a> for Calibrate<'a> {
    fn observers(&mut self) -> &mut Observers<'a> {
        &mut self.observers
    }
}

impl Calibration {
    /// The calibration of `scene`'s damper on its DEM, with [`CalibrationOptions::default`]
    /// until changed: `.seeds(2).run()`.
    pub fn of(scene: &pidlab_scene::Scene) -> Calibrate<'_> {
        Calibrate {
            scene,
            options: CalibrationOptions::default(),
            observers: Observers::default(),
        }
    }
}

impl<'a> Calibrate<'a> {
    /// All the options at once.
    pub fn options(mut self, options: CalibrationOptions) -> Self {
        self.options = options;
        self
    }

    /// Packings ([`CalibrationOptions::seeds`]).
    pub fn seeds(mut self, seeds: u64) -> Self {
        self.options.seeds = seeds;
        self
    }

    /// The grid's frequencies (Hz) and amplitudes (m), in any order.
    pub fn grid(mut self, frequencies_hz: Vec<f64>, amplitudes_m: Vec<f64>) -> Self {
        self.options.frequencies_hz = Some(frequencies_hz);
        self.options.amplitudes_m = Some(amplitudes_m);
        self
    }

    /// Steady cycles per point ([`CalibrationOptions::cycles`]).
    pub fn cycles(mut self, cycles: usize) -> Self {
        self.options.cycles = cycles;
        self
    }

    /// The grid it will run, checked (sorted, deduplicated).
    pub fn planned_grid(&self) -> Result<Grid, Error> {
        let (df, dx) = default_grid(self.scene.loaded(), self.scene.valid());
        let o = &self.options;
        Ok(Grid::new(
            o.frequencies_hz.clone().unwrap_or(df),
            o.amplitudes_m.clone().unwrap_or(dx),
            o.cycles,
        )?)
    }

    /// The seeds it will run.
    pub fn planned_seeds(&self) -> Result<Vec<u64>, Error> {
        match self.options.seeds {
            0 => Err(Error::OutOfRange {
                key: "seeds",
                value: "0".into(),
                allowed: ">= 1".into(),
            }),
            n => Ok(pidlab_scene::ensemble_seeds(self.scene.valid().sim.seed, n)),
        }
    }

    /// The DEM runs it will make (points × seeds).
    pub fn runs(&self) -> Result<usize, Error> {
        Ok(self.planned_grid()?.len() * self.planned_seeds()?.len())
    }

    /// Runs every point (in parallel) and returns the calibration.
    pub fn run(self) -> Result<Calibration, Error> {
        let grid = self.planned_grid()?;
        let seeds = self.planned_seeds()?;
        let watch = self.observers.watch();
        calibrate(
            self.scene.loaded(),
            self.scene.valid(),
            &grid,
            &seeds,
            &watch,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Particles as _;
    use std::sync::atomic::AtomicBool;

    fn scene() -> pidlab_scene::Scene {
        let p = format!(
            "{}/../../scenes/quickstart.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        pidlab_scene::Scene::load(p).unwrap()
    }

    /// The plan is the scene's default grid and seed unless told otherwise; a bad option is
    /// refused by name before any run.
    #[test]
    fn plans_and_refusals() {
        let s = scene();
        let (df, dx) = default_grid(s.loaded(), s.valid());
        let c = Calibration::of(&s);
        let g = c.planned_grid().unwrap();
        assert_eq!(
            (g.frequencies_hz.len(), g.amplitudes_m.len()),
            (df.len(), dx.len())
        );
        assert_eq!(c.planned_seeds().unwrap(), vec![s.file().seed]);
        let c = c.seeds(3).grid(vec![2.0, 1.0], vec![1e-3]);
        assert_eq!(c.runs().unwrap(), 6);
        assert_eq!(
            c.planned_seeds().unwrap(),
            pidlab_scene::ensemble_seeds(s.file().seed, 3)
        );
        let e = Calibration::of(&s).seeds(0).run().unwrap_err().to_string();
        assert!(e.contains("seeds = 0"), "{e}");
        let e = Calibration::of(&s).cycles(1).run().unwrap_err().to_string();
        assert!(e.contains("cycles = 1"), "{e}");
    }

    /// A calibration stops when its flag is raised: raised after the first finished run, the
    /// grid's other runs end at their next check and the result is the interruption, not a
    /// calibration of part of the grid; the same grid with the flag never raised calibrates
    /// (so the interruption is the flag's doing).
    #[test]
    fn the_stop_flag_interrupts_a_calibration() {
        use std::sync::atomic::Ordering;
        let s = scene()
            .with_overrides(&[
                "particles.count=40".into(),
                "particles.settle_s=0.02".into(),
            ])
            .unwrap();
        let grid = || {
            Calibration::of(&s)
                .grid(vec![1.0, 1.5, 2.0, 2.5], vec![5e-4, 1e-3])
                .cycles(2)
        };
        let stop = AtomicBool::new(false);
        let ticks = std::sync::atomic::AtomicUsize::new(0);
        let tick = || {
            ticks.fetch_add(1, Ordering::SeqCst);
            stop.store(true, Ordering::SeqCst);
        };
        let r = grid().on_progress(&tick).stop_flag(&stop).run();
        assert!(
            matches!(
                r,
                Err(Error::Runs(pidlab_validate::runs::Error::Interrupted))
            ),
            "{r:?}"
        );
        // Two workers at most were past their start when the flag rose.
        assert!(ticks.load(Ordering::SeqCst) < 8);
        let never = AtomicBool::new(false);
        let cal = grid().stop_flag(&never).run().unwrap();
        assert!(cal.at(7e-4, 1.7).c_eq_n_s_per_m.is_finite());
    }
}
