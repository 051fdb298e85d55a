//! The V3 grid's points kept in a task directory (resumable, shardable), for `validate` and
//! `calibrate`.

use anyhow::Result;
use pidlab_scene::LoadedScene;
use pidlab_validate::report::Grid;
use std::path::Path;

/// Runs this shard's points of the V3 grid in the task directory `dir` (resumable, shardable)
/// and returns every row and loop once the grid is complete, or `None` after saying on stderr
/// how far the grid is (`what` names the points, `then` what the completing run writes).
#[allow(clippy::too_many_arguments)]
pub fn tasks_v3(
    dir: &Path,
    shard: Option<&str>,
    jobs: usize,
    loaded: &LoadedScene,
    valid: &pidlab_scene::ValidScene,
    grid: &Grid,
    bar: &crate::output::Progress,
    what: &str,
    then: &str,
) -> Result<
    Option<(
        Vec<pidlab_validate::runs::CoefficientRow>,
        Vec<pidlab_validate::runs::ForceLoop>,
    )>,
> {
    let (selection, jobs) = crate::args::shard_and_jobs(shard, jobs)?;
    match pidlab_sweep::grid::v3(dir, loaded, valid, grid, &selection, jobs, &|| bar.inc())
        .map_err(crate::args::sweep_error)?
    {
        pidlab_sweep::grid::V3::Partial { done, total } => {
            bar.finish();
            eprintln!(
                "{}: {done} of {total} {what} done in {}; {then}",
                loaded.file,
                dir.display(),
            );
            Ok(None)
        }
        pidlab_sweep::grid::V3::Complete(rows, loops) => Ok(Some((rows, loops))),
    }
}
