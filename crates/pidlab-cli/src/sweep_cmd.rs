//! `pidlab sweep …` and `pidlab settle`: arguments, progress and tables; the sweep itself is
//! `pidlab_sweep`.

use crate::output::{print_json, table_of};
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use pidlab_sweep::{Plan, RunOptions, Selection, Spec};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

/// `pidlab sweep …`.
#[derive(Debug, Subcommand)]
pub enum SweepCommand {
    /// Print the tasks of a sweep file: id, overrides, cost (particle-steps).
    Plan(PlanArgs),
    /// Run the tasks (all, a shard or one) into DIR; finished tasks are skipped, so running the
    /// same command again resumes an interrupted or failed sweep.
    Run(SweepRunArgs),
    /// Merge the summaries under DIR into results.csv (axes as columns) and plots/*.svg.
    Collect(CollectArgs),
    /// Write a Slurm job array of shards and a collect job after it; print the sbatch command.
    Slurm(SlurmArgs),
    /// Write a Kubernetes Indexed Job of shards and a collect Job.
    K8s(K8sArgs),
}

/// Arguments of `pidlab sweep plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The sweep file (TOML, docs/sweeps.md).
    sweep: PathBuf,
    /// Only the tasks of shard i/n (0-based).
    #[arg(long, value_name = "i/n")]
    shard: Option<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// Arguments of `pidlab sweep run`.
#[derive(Debug, Args)]
pub struct SweepRunArgs {
    /// The sweep file.
    sweep: PathBuf,
    /// Output folder (tasks/ID/summary.json, beds/, plan.json).
    #[arg(long)]
    out: PathBuf,
    /// Only shard i of n (0-based), balanced by the cost estimate.
    #[arg(long, value_name = "i/n", conflicts_with = "task")]
    shard: Option<String>,
    /// Only the task with this id.
    #[arg(long, value_name = "ID")]
    task: Option<String>,
    /// Tasks at once (default: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Arguments of `pidlab sweep collect`.
#[derive(Debug, Args)]
pub struct CollectArgs {
    /// The output folder of `pidlab sweep run`.
    dir: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// Arguments of `pidlab sweep slurm`.
#[derive(Debug, Args)]
pub struct SlurmArgs {
    /// The sweep file.
    sweep: PathBuf,
    /// Output folder, on a file system the nodes share.
    #[arg(long)]
    out: PathBuf,
    /// Array tasks (default: one per task, at most 1000).
    #[arg(long)]
    shards: Option<usize>,
    /// Slurm partition.
    #[arg(long)]
    partition: Option<String>,
    /// Time limit of one shard (Slurm's format: 30, 2:00:00, 1-00:00:00).
    #[arg(long)]
    time: Option<String>,
    /// CPUs of one shard (the tasks it runs at once).
    #[arg(long, default_value_t = 1)]
    cpus_per_task: usize,
}

/// Arguments of `pidlab sweep k8s`.
#[derive(Debug, Args)]
pub struct K8sArgs {
    /// The sweep file (on this machine: it is planned here to count the shards).
    sweep: PathBuf,
    /// Where the YAML goes.
    #[arg(long)]
    out: PathBuf,
    /// Container image with pidlab on its PATH.
    #[arg(long)]
    image: String,
    /// PersistentVolumeClaim holding the sweep, its scene and the results.
    #[arg(long)]
    claim: String,
    /// Where the claim is mounted in the containers.
    #[arg(long, default_value = "/data")]
    mount: String,
    /// The sweep file as the containers see it (default: MOUNT/<file name>).
    #[arg(long)]
    sweep_in_pod: Option<String>,
    /// The results folder as the containers see it (default: MOUNT/results).
    #[arg(long)]
    out_in_pod: Option<String>,
    /// Shards (default: one per task, at most 1000).
    #[arg(long)]
    shards: Option<usize>,
    /// Shards at once.
    #[arg(long, default_value_t = 8)]
    parallelism: usize,
    /// CPUs of one shard.
    #[arg(long, default_value_t = 1)]
    cpus_per_task: usize,
    /// Name of the Job.
    #[arg(long, default_value = "pidlab-sweep")]
    name: String,
}

fn load(path: &Path) -> Result<(Spec, Plan)> {
    let spec = Spec::load(path).map_err(crate::args::sweep_error)?;
    let plan = Plan::new(&spec).map_err(crate::args::sweep_error)?;
    Ok((spec, plan))
}

fn shards_for(plan: &Plan, shards: Option<usize>) -> Result<usize> {
    match shards {
        Some(0) => anyhow::bail!("--shards = 0 is out of range: allowed >= 1"),
        Some(n) => Ok(n.min(plan.tasks.len().max(1))),
        None => Ok(plan.tasks.len().clamp(1, 1000)),
    }
}

pub fn run(c: SweepCommand) -> Result<()> {
    match c {
        SweepCommand::Plan(a) => plan(a),
        SweepCommand::Run(a) => sweep_run(a),
        SweepCommand::Collect(a) => collect(a),
        SweepCommand::Slurm(a) => slurm(a),
        SweepCommand::K8s(a) => k8s(a),
    }
}

fn plan(a: PlanArgs) -> Result<()> {
    let (_, plan) = load(&a.sweep)?;
    let shard = match &a.shard {
        Some(s) => match Selection::shard(s).map_err(crate::args::sweep_error)? {
            Selection::Shard { index, count } => Some((index, count)),
            _ => unreachable!("shard parses to a shard"),
        },
        None => None,
    };
    let s = plan.selected(shard);
    if a.json {
        return print_json(&s);
    }
    let rows = s.tasks.iter().map(|task| {
        let (i, cost) = (
            task.index.to_string(),
            format!("{:.3e}", task.particle_steps),
        );
        vec![i, task.id.clone(), task.sets.join(" "), cost]
    });
    println!(
        "{}",
        table_of(&["#", "id", "overrides", "particle-steps"], rows)
    );
    println!(
        "{} tasks, {} distinct beds (each settled once), {:.3e} particle-steps",
        s.tasks.len(),
        s.beds,
        s.particle_steps
    );
    Ok(())
}

fn sweep_run(a: SweepRunArgs) -> Result<()> {
    let (_, plan) = load(&a.sweep)?;
    pidlab_run::OutputPaths::new()
        .input("sweep", &a.sweep)
        .folder("--out", Some(&a.out))
        .check()?;
    let selection = match (&a.shard, &a.task) {
        (Some(s), _) => Selection::shard(s).map_err(crate::args::sweep_error)?,
        (None, Some(id)) => Selection::Task(id.clone()),
        (None, None) => Selection::All,
    };
    if crate::output::dry_run_stops(format_args!(
        "run the sweep's {} tasks ({:?}) into {}",
        plan.tasks.len(),
        selection,
        a.out.display()
    )) {
        return Ok(());
    }
    let stop = crate::output::ctrl_c_flag();
    let template = "{spinner} [{bar:40}] {pos}/{len} tasks {msg} ETA {eta}";
    let bar = crate::output::bar(a.quiet, template);
    let opts = RunOptions {
        jobs: a.jobs,
        stop: Some(stop.clone()),
    };
    let report = pidlab_sweep::run(&plan, &a.out, &selection, &opts, &|p| {
        bar.set_length((p.selected - p.skipped) as u64);
        bar.set_position(p.finished as u64);
        bar.set_message(format!("({} failed)", p.failed));
    })
    .map_err(crate::args::sweep_error)?;
    bar.finish_and_clear();
    if !a.quiet {
        eprintln!(
            "{}: {} tasks selected, {} already complete, {} completed now, {} failed, {} interrupted; {} beds settled",
            a.sweep.display(),
            report.selected,
            report.skipped,
            report.completed,
            report.failed.len(),
            report.interrupted,
            report.beds_settled
        );
        for (id, e) in &report.failed {
            eprintln!("  failed {id}: {e}");
        }
    }
    if stop.load(Ordering::SeqCst) || report.interrupted > 0 {
        anyhow::bail!(
            "interrupted: {} tasks not finished (run the same command again to resume)",
            report.interrupted
        );
    }
    if !report.failed.is_empty() {
        anyhow::bail!(
            "{} of {} tasks failed (their summaries in {}/tasks/ID/summary.json say why)",
            report.failed.len(),
            report.selected,
            a.out.display()
        );
    }
    Ok(())
}

fn collect(a: CollectArgs) -> Result<()> {
    if !a.dir.is_dir() {
        anyhow::bail!(
            "{}: not a folder (the --out DIR of `pidlab sweep run`)",
            a.dir.display()
        );
    }
    if crate::output::dry_run_stops(format_args!(
        "collect the summaries in {} into results.csv, results.arrow, timing.csv and plots",
        a.dir.display()
    )) {
        return Ok(());
    }
    let c = pidlab_sweep::collect(&a.dir).map_err(crate::args::sweep_error)?;
    if a.json {
        return print_json(&c);
    }
    println!(
        "{}: {} of {} tasks completed, {} missing, {} failed",
        a.dir.display(),
        c.completed,
        c.tasks,
        c.missing.len(),
        c.failed.len()
    );
    for id in &c.missing {
        println!("  missing {id}");
    }
    for (id, e) in &c.failed {
        println!("  failed {id}: {e}");
    }
    println!(
        "wrote {}, {} (the same table, typed, for pandas, polars or R) and {}",
        c.results_csv.display(),
        c.results_arrow.display(),
        c.timing_csv.display()
    );
    for p in &c.plots {
        println!("wrote {}", p.display());
    }
    Ok(())
}

fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("{}", p.display()))
}

fn slurm(a: SlurmArgs) -> Result<()> {
    let (_, plan) = load(&a.sweep)?;
    pidlab_run::OutputPaths::new()
        .folder("--out", Some(&a.out))
        .check()?;
    if a.cpus_per_task == 0 {
        anyhow::bail!("--cpus-per-task = 0 is out of range: allowed >= 1");
    }
    let s = pidlab_sweep::scheduler::Slurm {
        pidlab: std::env::current_exe().context("locating the pidlab executable")?,
        sweep: absolute(&a.sweep)?,
        out: absolute(&a.out)?,
        shards: shards_for(&plan, a.shards)?,
        partition: a.partition,
        time: a.time,
        cpus_per_task: a.cpus_per_task,
    };
    if crate::output::dry_run_stops(format_args!(
        "write the Slurm job array ({} shards) into {}",
        s.shards,
        s.out.display()
    )) {
        return Ok(());
    }
    let w = s.write().map_err(crate::args::sweep_error)?;
    for f in &w.files {
        println!("wrote {}", f.display());
    }
    println!("submit: {}", w.submit);
    println!("resubmit one shard: {}", w.resubmit);
    Ok(())
}

fn k8s(a: K8sArgs) -> Result<()> {
    let (_, plan) = load(&a.sweep)?;
    pidlab_run::OutputPaths::new()
        .folder("--out", Some(&a.out))
        .check()?;
    let name = a
        .sweep
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let mount = a.mount.trim_end_matches('/').to_string();
    let k = pidlab_sweep::scheduler::Kubernetes {
        image: a.image,
        sweep: a.sweep_in_pod.unwrap_or_else(|| format!("{mount}/{name}")),
        out: a.out_in_pod.unwrap_or_else(|| format!("{mount}/results")),
        claim: a.claim,
        mount,
        shards: shards_for(&plan, a.shards)?,
        parallelism: a.parallelism,
        cpus_per_task: a.cpus_per_task,
        name: a.name,
    };
    if crate::output::dry_run_stops(format_args!(
        "write the Kubernetes Indexed Job ({} shards) into {}",
        k.shards,
        a.out.display()
    )) {
        return Ok(());
    }
    let w = k.write(&a.out).map_err(crate::args::sweep_error)?;
    for f in &w.files {
        println!("wrote {}", f.display());
    }
    println!("submit: {}", w.submit);
    Ok(())
}
