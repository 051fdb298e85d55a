//! Handing a sweep to a cluster's scheduler: a Slurm job array of shards with a collect job
//! that depends on it (`afterok`), or a Kubernetes Indexed Job and a collect Job. Each shard is
//! `pidlab sweep run SWEEP --out DIR --shard i/N`, so a failed shard is resubmitted alone and
//! finished tasks are never redone.

use crate::{Result, io_err};
use std::path::{Path, PathBuf};

/// The settings of a Slurm submission.
#[derive(Debug, Clone)]
pub struct Slurm {
    /// The `pidlab` executable the nodes run (absolute).
    pub pidlab: PathBuf,
    /// The sweep file (absolute).
    pub sweep: PathBuf,
    /// The output folder (absolute, on a file system the nodes share).
    pub out: PathBuf,
    /// Array tasks (shards).
    pub shards: usize,
    /// `--partition`, if any.
    pub partition: Option<String>,
    /// `--time` of one shard, if any (Slurm's formats: `30`, `2:00:00`, `1-00:00:00`).
    pub time: Option<String>,
    /// `--cpus-per-task`: the tasks one shard runs at once.
    pub cpus_per_task: usize,
}

/// What was written.
#[derive(Debug, Clone)]
pub struct Written {
    /// The files, in order.
    pub files: Vec<PathBuf>,
    /// The command that submits them.
    pub submit: String,
    /// How to resubmit one failed shard.
    pub resubmit: String,
}

fn sh_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-=:,+@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

fn write(path: &Path, text: &str) -> Result<()> {
    crate::write_atomic(path, text.as_bytes())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))
            .map_err(|e| io_err(path, e))?;
    }
    Ok(())
}

impl Slurm {
    /// Writes `OUT/slurm/array.sbatch`, `collect.sbatch` and `submit.sh`.
    pub fn write(&self) -> Result<Written> {
        let dir = self.out.join("slurm");
        let q = |p: &Path| sh_quote(&p.display().to_string());
        let mut common = String::new();
        if let Some(p) = &self.partition {
            common += &format!("#SBATCH --partition={}\n", sh_quote(p));
        }
        if let Some(t) = &self.time {
            common += &format!("#SBATCH --time={}\n", sh_quote(t));
        }
        let array = format!(
            "#!/bin/bash\n\
             # One shard of the sweep per array task; a finished task is skipped, so a resubmitted\n\
             # shard only runs what is missing. Written by pidlab sweep slurm.\n\
             #SBATCH --job-name=pidlab-sweep\n\
             #SBATCH --array=0-{last}\n\
             #SBATCH --cpus-per-task={cpus}\n\
             #SBATCH --ntasks=1\n\
             {common}\
             #SBATCH --output={log}/shard-%a.out\n\
             set -euo pipefail\n\
             exec {pidlab} sweep run {sweep} --out {out} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" \\\n  \
             --jobs \"${{SLURM_CPUS_PER_TASK:-{cpus}}}\" --quiet\n",
            last = self.shards.max(1) - 1,
            cpus = self.cpus_per_task.max(1),
            log = q(&dir),
            pidlab = q(&self.pidlab),
            sweep = q(&self.sweep),
            out = q(&self.out),
            n = self.shards.max(1),
        );
        let collect = format!(
            "#!/bin/bash\n\
             # Collects the sweep once every shard has succeeded (submitted with afterok).\n\
             #SBATCH --job-name=pidlab-collect\n\
             #SBATCH --ntasks=1\n\
             #SBATCH --cpus-per-task=1\n\
             {common}\
             #SBATCH --output={log}/collect.out\n\
             set -euo pipefail\n\
             exec {pidlab} sweep collect {out}\n",
            log = q(&dir),
            pidlab = q(&self.pidlab),
            out = q(&self.out),
        );
        let submit = format!(
            "#!/bin/bash\n\
             # Submits the shards as one job array and the collect job after it (afterok).\n\
             set -euo pipefail\n\
             cd {dir}\n\
             array=$(sbatch --parsable array.sbatch)\n\
             array=${{array%%;*}}\n\
             collect=$(sbatch --parsable --dependency=afterok:\"$array\" --kill-on-invalid-dep=yes collect.sbatch)\n\
             echo \"array job $array, collect job ${{collect%%;*}}\"\n",
            dir = q(&dir),
        );
        std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
        let files = vec![
            dir.join("array.sbatch"),
            dir.join("collect.sbatch"),
            dir.join("submit.sh"),
        ];
        write(&files[0], &array)?;
        write(&files[1], &collect)?;
        write(&files[2], &submit)?;
        Ok(Written {
            submit: format!("bash {}", q(&files[2])),
            resubmit: format!(
                "sbatch --array=K {}   # K: the failed shard; then: sbatch {}",
                q(&files[0]),
                q(&files[1])
            ),
            files,
        })
    }
}

/// The settings of a Kubernetes submission.
#[derive(Debug, Clone)]
pub struct Kubernetes {
    /// Container image holding `pidlab` (on its PATH).
    pub image: String,
    /// The sweep file, as the containers see it.
    pub sweep: String,
    /// The output folder, as the containers see it (on the volume).
    pub out: String,
    /// The PersistentVolumeClaim mounted at `mount`.
    pub claim: String,
    /// Where the claim is mounted.
    pub mount: String,
    /// Shards (completions of the Indexed Job).
    pub shards: usize,
    /// Shards running at once.
    pub parallelism: usize,
    /// CPUs of one shard (requests and `--jobs`).
    pub cpus_per_task: usize,
    /// Name prefix of the Jobs.
    pub name: String,
}

impl Kubernetes {
    /// Writes `OUT/k8s/sweep-job.yaml` (the Indexed Job) and `collect-job.yaml` into `local`.
    pub fn write(&self, local: &Path) -> Result<Written> {
        let dir = local.join("k8s");
        let yaml_str = |s: &str| serde_json::Value::from(s).to_string();
        let volume = format!(
            "      volumes:\n        - name: results\n          persistentVolumeClaim:\n            claimName: {claim}\n",
            claim = yaml_str(&self.claim)
        );
        let mounts = format!(
            "          volumeMounts:\n            - name: results\n              mountPath: {}\n",
            yaml_str(&self.mount)
        );
        let job = format!(
            "# The sweep's shards as one Indexed Job: completion index i runs shard i/{n}. A failed\n\
             # index is retried by Kubernetes (backoffLimitPerIndex); finished tasks are skipped.\n\
             # Written by pidlab sweep k8s.\n\
             apiVersion: batch/v1\n\
             kind: Job\n\
             metadata:\n  name: {name}\n\
             spec:\n  completionMode: Indexed\n  completions: {n}\n  parallelism: {par}\n  backoffLimitPerIndex: 2\n  template:\n    spec:\n      restartPolicy: Never\n      containers:\n        - name: shard\n          image: {image}\n          command: [\"/bin/sh\", \"-c\"]\n          args:\n            - {command}\n          resources:\n            requests:\n              cpu: \"{cpus}\"\n{mounts}{volume}",
            name = yaml_str(&self.name),
            n = self.shards.max(1),
            par = self.parallelism.clamp(1, self.shards.max(1)),
            image = yaml_str(&self.image),
            command = yaml_str(&format!(
                "exec pidlab sweep run {} --out {} --shard \"$JOB_COMPLETION_INDEX/{}\" --jobs {} --quiet",
                sh_quote(&self.sweep),
                sh_quote(&self.out),
                self.shards.max(1),
                self.cpus_per_task.max(1)
            )),
            cpus = self.cpus_per_task.max(1),
        );
        let collect = format!(
            "# Collects the sweep: apply once the Indexed Job has completed\n\
             # (kubectl wait --for=condition=complete job/{name_raw}).\n\
             apiVersion: batch/v1\n\
             kind: Job\n\
             metadata:\n  name: {name}\n\
             spec:\n  backoffLimit: 1\n  template:\n    spec:\n      restartPolicy: Never\n      containers:\n        - name: collect\n          image: {image}\n          command: [\"pidlab\", \"sweep\", \"collect\", {out}]\n{mounts}{volume}",
            name_raw = self.name,
            name = yaml_str(&format!("{}-collect", self.name)),
            image = yaml_str(&self.image),
            out = yaml_str(&self.out),
        );
        std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
        let files = vec![dir.join("sweep-job.yaml"), dir.join("collect-job.yaml")];
        crate::write_atomic(&files[0], job.as_bytes())?;
        crate::write_atomic(&files[1], collect.as_bytes())?;
        let f0 = sh_quote(&files[0].display().to_string());
        let f1 = sh_quote(&files[1].display().to_string());
        Ok(Written {
            submit: format!(
                "kubectl apply -f {f0} && kubectl wait --for=condition=complete --timeout=-1s job/{n} && kubectl apply -f {f1}",
                n = self.name
            ),
            resubmit: "a failed index is retried by the Job (backoffLimitPerIndex); to rerun it by hand, run its shard: pidlab sweep run SWEEP --out DIR --shard I/N".to_string(),
            files,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("pidlab-sched-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn the_slurm_array_runs_one_shard_per_task_and_collect_waits_for_all() {
        let out = tmp("slurm");
        let w = Slurm {
            pidlab: "/opt/pidlab/bin/pidlab".into(),
            sweep: "/shared/my sweep.toml".into(),
            out: out.clone(),
            shards: 6,
            partition: Some("batch".into()),
            time: Some("2:00:00".into()),
            cpus_per_task: 4,
        }
        .write()
        .unwrap();
        let array = std::fs::read_to_string(&w.files[0]).unwrap();
        assert!(array.contains("#SBATCH --array=0-5"), "{array}");
        assert!(
            array.contains("#SBATCH --cpus-per-task=4")
                && array.contains("#SBATCH --partition=batch")
        );
        assert!(array.contains("#SBATCH --time=2:00:00"));
        // The path with a space is quoted; the shard index comes from Slurm.
        assert!(array.contains("'/shared/my sweep.toml'"), "{array}");
        assert!(
            array.contains("--shard \"${SLURM_ARRAY_TASK_ID}/6\""),
            "{array}"
        );
        let submit = std::fs::read_to_string(&w.files[2]).unwrap();
        assert!(
            submit.contains("--dependency=afterok:\"$array\"")
                && submit.contains("--kill-on-invalid-dep=yes")
        );
        assert!(w.resubmit.contains("--array=K"));
        let collect = std::fs::read_to_string(&w.files[1]).unwrap();
        assert!(collect.contains("sweep collect"));
    }

    #[test]
    fn the_kubernetes_job_is_indexed_with_one_shard_per_completion() {
        let local = tmp("k8s");
        let w = Kubernetes {
            image: "registry/pidlab:0.1".into(),
            sweep: "/data/grid.toml".into(),
            out: "/data/results".into(),
            claim: "pidlab-data".into(),
            mount: "/data".into(),
            shards: 3,
            parallelism: 8,
            cpus_per_task: 2,
            name: "grid".into(),
        }
        .write(&local)
        .unwrap();
        let job = std::fs::read_to_string(&w.files[0]).unwrap();
        for needle in [
            "completionMode: Indexed",
            "completions: 3",
            "parallelism: 3",
            "claimName: \"pidlab-data\"",
            "--shard \\\"$JOB_COMPLETION_INDEX/3\\\" --jobs 2",
        ] {
            assert!(job.contains(needle), "{needle} not in\n{job}");
        }
        let collect = std::fs::read_to_string(&w.files[1]).unwrap();
        assert!(
            collect.contains("[\"pidlab\", \"sweep\", \"collect\", \"/data/results\"]"),
            "{collect}"
        );
        assert!(w.submit.contains("kubectl wait --for=condition=complete"));
    }
}
