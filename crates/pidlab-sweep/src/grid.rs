//! The validator's V3 grid, the stepped sine and the calibration check through the sweep
//! machinery: every (f, X) point (α; excitation × seed) is a task with a stable id whose result
//! is written atomically under `DIR/points/ID.json`, the grid's one bed is settled once under
//! `DIR/beds/`, a shard runs only its points (balanced like a sweep's), and a run that finds
//! every point done assembles the rows. So `pidlab validate --tasks DIR` can be interrupted and
//! resumed, and split over a job array.

use crate::run::Selection;
use crate::{Error, Result, io_err, write_atomic};
use pidlab_scene::{LoadedScene, ValidScene};
use pidlab_validate::report::Grid;
use pidlab_validate::runs::{self, CoefficientRow, ForceLoop};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// What a sharded V3 run found.
#[derive(Debug, Clone)]
pub enum V3 {
    /// Every point is done: the rows and loops, as `runs::coefficients` gives them.
    Complete(Vec<CoefficientRow>, Vec<ForceLoop>),
    /// Some points are still to run (other shards).
    Partial {
        /// Points done.
        done: usize,
        /// Points of the grid.
        total: usize,
    },
}

/// The stable id of a grid point: the scene (text after overrides), the grid's step, f, X and
/// the cycles.
pub fn point_id(loaded: &LoadedScene, dt_s: f64, f: f64, x: f64, cycles: usize) -> String {
    pidlab_scene::fnv(&[
        loaded.hash().as_bytes(),
        format!("{dt_s:?}|{f:?}|{x:?}|{cycles}").as_bytes(),
    ])
}

fn point_path(dir: &Path, id: &str) -> PathBuf {
    dir.join("points").join(format!("{id}.json"))
}

/// Runs the selected points of the V3 grid of `valid` into `dir` (those already there are
/// skipped), then assembles the rows if every point is done.
pub fn v3(
    dir: &Path,
    loaded: &LoadedScene,
    valid: &ValidScene,
    grid: &Grid,
    selection: &Selection,
    jobs: usize,
    progress: &(dyn Fn() + Sync),
) -> Result<V3> {
    let task = |e: pidlab_validate::runs::Error| Error::Task(format!("{}: {e}", loaded.file));
    let points = runs::grid_points(&grid.frequencies_hz, &grid.amplitudes_m);
    let cfg = runs::grid_config(&valid.sim, &points).map_err(task)?;
    let dt = pidlab_dem::Simulation::derive(&cfg)
        .map_err(|e| Error::Task(format!("{}: {e}", loaded.file)))?
        .dt_s;
    let ids: Vec<String> = points
        .iter()
        .map(|&(f, x)| point_id(loaded, dt, f, x, grid.cycles))
        .collect();
    // The grid's bed: settled once, whichever shard needs it first (and only if a point of
    // this selection still has to run).
    let bed = std::sync::OnceLock::new();
    let bed_of = || -> Result<&pidlab_dem::Bed> {
        if let Some(b) = bed.get() {
            return Ok(b);
        }
        let fp = pidlab_dem::Bed::fingerprint_of(&cfg)
            .map_err(|e| Error::Task(format!("{}: {e}", loaded.file)))?;
        let path = dir.join("beds").join(format!(
            "{fp}-{}.json",
            pidlab_scene::fnv(&[format!("{:?}", valid.settle_s).as_bytes()])
        ));
        let b = match std::fs::read(&path) {
            Ok(b) => serde_json::from_slice(&b).map_err(|e| io_err(&path, e))?,
            Err(_) => {
                let (_, b) = runs::shared_bed(&valid.sim, valid.settle_s, &points).map_err(task)?;
                write_atomic(
                    &path,
                    &serde_json::to_vec(&b).map_err(|e| io_err(&path, e))?,
                )?;
                b
            }
        };
        Ok(bed.get_or_init(|| b))
    };
    // One thread settles the bed; the others wait for it.
    let settling = std::sync::Mutex::new(());
    let done = stored(dir, &ids, selection, jobs, progress, |i| {
        let b = {
            let _one = settling.lock().expect("bed lock");
            bed_of()?
        };
        let (f, x) = points[i];
        runs::run_point(&cfg, b, f, x, grid.cycles).map_err(task)
    })?;
    Ok(match done {
        Stored::Complete(done) => {
            let (rows, loops) =
                runs::assemble(&grid.frequencies_hz, &grid.amplitudes_m, done).map_err(task)?;
            V3::Complete(rows, loops)
        }
        Stored::Partial { done, total } => V3::Partial { done, total },
    })
}

/// The results of a store's points, or how many are done.
enum Stored<T> {
    Complete(Vec<T>),
    Partial { done: usize, total: usize },
}

/// The store behind the grid and the stepped sine: the selected points whose
/// `DIR/points/ID.json` is missing are run (`jobs` at once) and written atomically; then, if every
/// point is there, all results in order.
fn stored<T, F>(
    dir: &Path,
    ids: &[String],
    selection: &Selection,
    jobs: usize,
    progress: &(dyn Fn() + Sync),
    run: F,
) -> Result<Stored<T>>
where
    T: serde::Serialize + serde::de::DeserializeOwned + Send,
    F: Fn(usize) -> Result<T> + Sync,
{
    let selected: Vec<usize> = match selection {
        Selection::All => (0..ids.len()).collect(),
        Selection::Shard { index, count } => {
            crate::plan::balance(&vec![1.0; ids.len()], *index, *count)
        }
        Selection::Task(id) => {
            vec![
                ids.iter()
                    .position(|i| i == id)
                    .ok_or_else(|| Error::NoTask {
                        id: id.clone(),
                        of: "this grid".into(),
                    })?,
            ]
        }
    };
    let pending: Vec<usize> = selected
        .into_iter()
        .filter(|&i| !point_path(dir, &ids[i]).exists())
        .collect();
    if !pending.is_empty() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs)
            .build()
            .map_err(|e| Error::Jobs {
                jobs,
                message: e.to_string(),
            })?;
        pool.install(|| {
            pending.par_iter().try_for_each(|&i| -> Result<()> {
                let r = run(i)?;
                let path = point_path(dir, &ids[i]);
                write_atomic(
                    &path,
                    &serde_json::to_vec(&r).map_err(|e| io_err(&path, e))?,
                )?;
                progress();
                Ok(())
            })
        })?;
    }
    let mut done = Vec::new();
    for id in ids {
        let path = point_path(dir, id);
        match std::fs::read(&path) {
            Ok(b) => done.push(serde_json::from_slice::<T>(&b).map_err(|e| io_err(&path, e))?),
            Err(_) => {
                return Ok(Stored::Partial {
                    done: ids.iter().filter(|i| point_path(dir, i).exists()).count(),
                    total: ids.len(),
                });
            }
        }
    }
    Ok(Stored::Complete(done))
}

/// What a sharded stepped sine found.
#[derive(Debug, Clone)]
pub enum SteppedSine {
    /// Every point is done, in α order.
    Complete(Vec<pidlab_validate::coupled::TransferPoint>),
    /// Some points are still to run.
    Partial {
        /// Points done.
        done: usize,
        /// Points of the sweep.
        total: usize,
    },
}

/// `compare --sweep` through the same store: each α is a task (`DIR/points/ID.json`), skipped
/// when done, a shard runs its share.
pub fn stepped_sine(
    dir: &Path,
    loaded: &LoadedScene,
    alphas: &[f64],
    selection: &Selection,
    jobs: usize,
    progress: &(dyn Fn() + Sync),
) -> Result<SteppedSine> {
    let ids: Vec<String> = alphas
        .iter()
        .map(|a| {
            pidlab_scene::fnv(&[
                loaded.hash().as_bytes(),
                format!("stepped-sine|{a:?}").as_bytes(),
            ])
        })
        .collect();
    let done = stored(dir, &ids, selection, jobs, progress, |i| {
        pidlab_validate::coupled::stepped_sine_point(loaded, alphas[i])
            .map_err(|e| Error::Task(format!("{}: {e}", loaded.file)))
    })?;
    Ok(match done {
        Stored::Complete(t) => SteppedSine::Complete(t),
        Stored::Partial { done, total } => SteppedSine::Partial { done, total },
    })
}

/// What a sharded calibration check found.
#[derive(Debug, Clone)]
pub enum CalibrationCheck {
    /// Every (case, seed) run is done: each case's row, as `check::check` gives them.
    Complete(Vec<pidlab_calibrate::check::CheckRow>),
    /// Some runs are still to do (other shards, or a later session).
    Partial {
        /// Runs done.
        done: usize,
        /// Runs of the check.
        total: usize,
    },
}

/// `compare --calibration` through the same store: each (case, seed) coupled DEM run is a task
/// (`DIR/points/ID.json`, its id from the scene it runs and the calibration it is held
/// against), skipped when done, a shard runs its share; the run that finds them all assembles
/// the rows, the same to the bit as an unstored check.
pub fn calibration_check(
    dir: &Path,
    loaded: &LoadedScene,
    cal: &pidlab_calibrate::Calibration,
    cleared: pidlab_calibrate::check::Cleared<'_>,
    selection: &Selection,
    jobs: usize,
    watch: &dyn pidlab_validate::Watch,
) -> Result<CalibrationCheck> {
    use pidlab_calibrate::check;
    let task = |e: pidlab_calibrate::Error| Error::Task(format!("{}: {e}", loaded.file));
    let ids: Vec<String> = (0..cleared.runs())
        .map(|i| {
            cleared
                .job_key(loaded, cal, i)
                .map(|k| pidlab_scene::fnv(&[k.as_bytes()]))
                .map_err(task)
        })
        .collect::<Result<_>>()?;
    let done = stored(dir, &ids, selection, jobs, &|| watch.tick(), |i| {
        check::run_job(loaded, cal, &cleared, i, watch).map_err(task)
    })?;
    Ok(match done {
        Stored::Complete(outcomes) => {
            CalibrationCheck::Complete(check::assemble(&cleared, &outcomes))
        }
        Stored::Partial { done, total } => CalibrationCheck::Partial { done, total },
    })
}
