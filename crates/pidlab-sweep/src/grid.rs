//! The validator's V3 grid through the sweep machinery: every (f, X) point is a task with a
//! stable id whose result is written atomically under `DIR/points/ID.json`, the grid's one bed
//! is settled once under `DIR/beds/`, a shard runs only its points (balanced like a sweep's), and
//! a run that finds every point done assembles the rows. So `pidlab validate --tasks DIR` can be
//! interrupted and resumed, and split over a job array.

use crate::run::Selection;
use crate::{Error, Result, io_err, write_atomic};
use pidlab_scene::{LoadedScene, ValidScene};
use pidlab_validate::report::Grid;
use pidlab_validate::runs::{self, CoefficientRow, ForceLoop, PointResult};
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
    crate::fnv(&[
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
    let selected: Vec<usize> =
        match selection {
            Selection::All => (0..points.len()).collect(),
            Selection::Shard { index, count } => {
                crate::plan::balance(&vec![1.0; points.len()], *index, *count)
            }
            Selection::Task(id) => vec![ids.iter().position(|i| i == id).ok_or_else(|| {
                Error::Selection(format!("--task {id}: not a point of this grid"))
            })?],
        };
    let pending: Vec<usize> = selected
        .into_iter()
        .filter(|&i| !point_path(dir, &ids[i]).exists())
        .collect();
    if !pending.is_empty() {
        // The grid's bed: settled once, whichever shard needs it first.
        let fp = pidlab_dem::Bed::fingerprint_of(&cfg)
            .map_err(|e| Error::Task(format!("{}: {e}", loaded.file)))?;
        let bed_path = dir.join("beds").join(format!(
            "{fp}-{}.json",
            crate::fnv(&[format!("{:?}", valid.settle_s).as_bytes()])
        ));
        let bed = match std::fs::read(&bed_path) {
            Ok(b) => serde_json::from_slice(&b).map_err(|e| io_err(&bed_path, e))?,
            Err(_) => {
                let (_, bed) =
                    runs::shared_bed(&valid.sim, valid.settle_s, &points).map_err(task)?;
                write_atomic(
                    &bed_path,
                    &serde_json::to_vec(&bed).map_err(|e| io_err(&bed_path, e))?,
                )?;
                bed
            }
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs)
            .build()
            .map_err(|e| Error::Selection(format!("--jobs {jobs}: {e}")))?;
        pool.install(|| {
            pending.par_iter().try_for_each(|&i| -> Result<()> {
                let (f, x) = points[i];
                let r = runs::run_point(&cfg, &bed, f, x, grid.cycles).map_err(task)?;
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
    for id in &ids {
        let path = point_path(dir, id);
        match std::fs::read(&path) {
            Ok(b) => {
                done.push(serde_json::from_slice::<PointResult>(&b).map_err(|e| io_err(&path, e))?)
            }
            Err(_) => {
                return Ok(V3::Partial {
                    done: ids.iter().filter(|i| point_path(dir, i).exists()).count(),
                    total: ids.len(),
                });
            }
        }
    }
    let (rows, loops) =
        runs::assemble(&grid.frequencies_hz, &grid.amplitudes_m, done).map_err(task)?;
    Ok(V3::Complete(rows, loops))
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
            crate::fnv(&[
                loaded.hash().as_bytes(),
                format!("stepped-sine|{a:?}").as_bytes(),
            ])
        })
        .collect();
    let selected: Vec<usize> = match selection {
        Selection::All => (0..alphas.len()).collect(),
        Selection::Shard { index, count } => {
            crate::plan::balance(&vec![1.0; alphas.len()], *index, *count)
        }
        Selection::Task(id) => vec![ids.iter().position(|i| i == id).ok_or_else(|| {
            Error::Selection(format!("--task {id}: not a point of this stepped sine"))
        })?],
    };
    let pending: Vec<usize> = selected
        .into_iter()
        .filter(|&i| !point_path(dir, &ids[i]).exists())
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Selection(format!("--jobs {jobs}: {e}")))?;
    pool.install(|| {
        pending.par_iter().try_for_each(|&i| -> Result<()> {
            let p = pidlab_validate::coupled::stepped_sine_point(loaded, alphas[i])
                .map_err(|e| Error::Task(format!("{}: {e}", loaded.file)))?;
            let path = point_path(dir, &ids[i]);
            write_atomic(
                &path,
                &serde_json::to_vec(&p).map_err(|e| io_err(&path, e))?,
            )?;
            progress();
            Ok(())
        })
    })?;
    let mut done = Vec::new();
    for id in &ids {
        let path = point_path(dir, id);
        match std::fs::read(&path) {
            Ok(b) => done.push(serde_json::from_slice(&b).map_err(|e| io_err(&path, e))?),
            Err(_) => {
                return Ok(SteppedSine::Partial {
                    done: ids.iter().filter(|i| point_path(dir, i).exists()).count(),
                    total: ids.len(),
                });
            }
        }
    }
    Ok(SteppedSine::Complete(done))
}
