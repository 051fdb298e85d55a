//! `Validation::of(&scene)`: a validation's options, every default in one place
//! ([`ValidationOptions::default`]), and the run: V1–V4 on the V3 grid, the ensemble over
//! seeds when asked for, and the systematic-error budget.
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use pidlab_validate::Validation;
//! let scene = pidlab_scene::Scene::load("scenes/quickstart.toml")?;
//! // The default grid (4 frequencies x 3 amplitudes), three packings, no budget.
//! let (report, extras) = Validation::of(&scene).seeds(3).budget(false).run()?;
//! pidlab_validate::render::write("report".as_ref(), &report, &extras)?;
//! # Ok(()) }
//! ```

use crate::report::{self, Extras, Grid, Report};
use crate::runs::{CoefficientRow, Error, ForceLoop};
use crate::watch::{Observed, Observers};

/// What a validation runs.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidationOptions {
    /// Drive frequencies of the V3 grid (at least two; sorted before use). Hz. Default 1, 2,
    /// 3, 4.
    pub frequencies_hz: Vec<f64>,
    /// Drive amplitudes x_d of the V3 grid. m. Default 0.2, 0.4 and 0.8 mm (θ = 2π x_d/P:
    /// with P = 10 mm they turn the flywheel by 0.13, 0.25 and 0.5 rad).
    pub amplitudes_m: Vec<f64>,
    /// Steady cycles identified per run, exactly (each run adds a ramp cycle and a discarded
    /// one first); at least 2. Default 3.
    pub cycles: usize,
    /// Also run the V3 grid over this many seeds (the scene's and the N − 1 after it, each its
    /// own packing and bed), with each coefficient's mean and interval (N ≥ 2). Default none.
    pub seeds: Option<u64>,
    /// The systematic-error budget ([`report::budget`]): the coefficients at dt/2, at other
    /// moduli, restitutions and frictions. Default on.
    pub budget: bool,
}

impl Default for ValidationOptions {
    fn default() -> Self {
        Self {
            frequencies_hz: vec![1.0, 2.0, 3.0, 4.0],
            amplitudes_m: vec![0.0002, 0.0004, 0.0008],
            cycles: 3,
            seeds: None,
            budget: true,
        }
    }
}

/// The DEM runs a validation makes, by part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlannedRuns {
    /// The V3 grid's points.
    pub grid: usize,
    /// V1, V2 and V4 together (one tick).
    pub references: usize,
    /// The grid again per seed of the ensemble.
    pub ensemble: usize,
    /// The error budget's.
    pub budget: usize,
}

impl PlannedRuns {
    /// All of them: the ticks a validation's watch gets.
    pub fn total(&self) -> usize {
        self.grid + self.references + self.ensemble + self.budget
    }
}

/// A validation about to run: [`Validation::of`].
pub struct Validate<'a> {
    scene: &'a pidlab_scene::Scene,
    options: ValidationOptions,
    observers: Observers<'a>,
}

impl<'a> Observed<'a> for Validate<'a> {
    fn observers(&mut self) -> &mut Observers<'a> {
        &mut self.observers
    }
}

/// The validation of a scene's damper ([`Validation::of`]).
pub struct Validation;

impl Validation {
    /// The validation of `scene`'s damper, with [`ValidationOptions::default`] until changed:
    /// `.seeds(3).run()`.
    pub fn of(scene: &pidlab_scene::Scene) -> Validate<'_> {
        Validate {
            scene,
            options: ValidationOptions::default(),
            observers: Observers::default(),
        }
    }
}

impl<'a> Validate<'a> {
    /// All the options at once.
    pub fn options(mut self, options: ValidationOptions) -> Self {
        self.options = options;
        self
    }

    /// The V3 grid's frequencies (Hz) and amplitudes (m), in any order.
    pub fn grid(mut self, frequencies_hz: Vec<f64>, amplitudes_m: Vec<f64>) -> Self {
        self.options.frequencies_hz = frequencies_hz;
        self.options.amplitudes_m = amplitudes_m;
        self
    }

    /// Steady cycles per run ([`ValidationOptions::cycles`]).
    pub fn cycles(mut self, cycles: usize) -> Self {
        self.options.cycles = cycles;
        self
    }

    /// The ensemble over `seeds` packings ([`ValidationOptions::seeds`]).
    pub fn seeds(mut self, seeds: u64) -> Self {
        self.options.seeds = Some(seeds);
        self
    }

    /// With or without the error budget ([`ValidationOptions::budget`]).
    pub fn budget(mut self, budget: bool) -> Self {
        self.options.budget = budget;
        self
    }

    /// The V3 grid it will run, checked (sorted, deduplicated).
    pub fn planned_grid(&self) -> Result<Grid, Error> {
        let o = &self.options;
        Grid::new(o.frequencies_hz.clone(), o.amplitudes_m.clone(), o.cycles)
    }

    /// The ensemble's seeds, if it runs one.
    pub fn planned_seeds(&self) -> Result<Option<Vec<u64>>, Error> {
        match self.options.seeds {
            None => Ok(None),
            Some(n) if n >= 2 => Ok(Some(pidlab_scene::ensemble_seeds(
                self.scene.valid().sim.seed,
                n,
            ))),
            Some(n) => Err(Error::OutOfRange {
                key: "seeds",
                value: n.to_string(),
                allowed: ">= 2 (one seed has no scatter)".into(),
            }),
        }
    }

    /// The DEM runs it will make, checked as [`Validate::run`] checks them.
    pub fn runs(&self) -> Result<PlannedRuns, Error> {
        let grid = self.planned_grid()?;
        let seeds = self.planned_seeds()?;
        Ok(PlannedRuns {
            grid: grid.len(),
            references: 1,
            ensemble: seeds.map_or(0, |s| s.len() * grid.len()),
            budget: if self.options.budget {
                report::budget_runs(&self.scene.valid().sim, &grid)
            } else {
                0
            },
        })
    }

    /// Runs it: V1–V4 (the V3 grid in parallel), then the ensemble and the budget if asked for.
    pub fn run(self) -> Result<(Report, Extras), Error> {
        self.run_inner(None)
    }

    /// [`Validate::run`] with the V3 grid's rows and loops already computed (a sharded grid
    /// from a task store, `pidlab_sweep`); `t0` starts the report's wall time.
    pub fn run_given(
        self,
        rows: Vec<CoefficientRow>,
        loops: Vec<ForceLoop>,
        t0: std::time::Instant,
    ) -> Result<(Report, Extras), Error> {
        self.run_inner(Some((rows, loops, t0)))
    }

    fn run_inner(
        self,
        given: Option<(Vec<CoefficientRow>, Vec<ForceLoop>, std::time::Instant)>,
    ) -> Result<(Report, Extras), Error> {
        let grid = self.planned_grid()?;
        let seeds = self.planned_seeds()?;
        let watch = self.observers.watch();
        let (loaded, valid) = (self.scene.loaded(), self.scene.valid());
        let (mut report, extras) = match given {
            None => report::validate(loaded, valid, &grid, &watch)?,
            Some((rows, loops, t0)) => {
                report::validate_given(loaded, valid, &grid, rows, loops, t0, &watch)?
            }
        };
        let part = |part: &'static str| {
            move |e: Error| match e {
                Error::Interrupted => e,
                e => Error::In {
                    part,
                    error: Box::new(e),
                },
            }
        };
        if let Some(seeds) = &seeds {
            report.ensemble = report::ensemble(&valid.sim, valid.settle_s, &grid, seeds, &watch)
                .map_err(part("the ensemble over seeds"))?;
        }
        if self.options.budget {
            report.budget = Some(
                report::budget(&valid.sim, valid.settle_s, &grid, &watch).map_err(part(
                    "the error budget (dt/2; other moduli; restitution and friction ± 0.1)",
                ))?,
            );
        }
        Ok((report, extras))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> pidlab_scene::Scene {
        let p = format!(
            "{}/../../scenes/quickstart.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        pidlab_scene::Scene::load(p).unwrap()
    }

    /// The plan counts what the run makes; bad options are refused by name before any run.
    #[test]
    fn plans_and_refusals() {
        let s = scene();
        let v = Validation::of(&s).budget(false);
        let r = v.runs().unwrap();
        assert_eq!((r.grid, r.references, r.ensemble, r.budget), (12, 1, 0, 0));
        let v = v.seeds(3).grid(vec![2.0, 1.0, 2.0], vec![1e-3]);
        assert_eq!(v.runs().unwrap().ensemble, 6);
        assert_eq!(
            v.planned_seeds().unwrap().unwrap(),
            pidlab_scene::ensemble_seeds(s.file().seed, 3)
        );
        let with_budget = Validation::of(&s).runs().unwrap();
        assert_eq!(
            with_budget.budget,
            report::budget_runs(&s.valid().sim, &Validation::of(&s).planned_grid().unwrap())
        );
        assert!(with_budget.budget > 0);
        let e = Validation::of(&s).seeds(1).run().unwrap_err().to_string();
        assert!(e.contains("seeds = 1"), "{e}");
        let e = Validation::of(&s).cycles(1).run().unwrap_err().to_string();
        assert!(e.contains("cycles = 1"), "{e}");
        let e = Validation::of(&s)
            .grid(vec![1.0], vec![1e-3])
            .runs()
            .unwrap_err()
            .to_string();
        assert!(e.contains("frequencies_hz"), "{e}");
    }
}
