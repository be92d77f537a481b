//! `sweep slurm`: a plan made ready for a Slurm cluster. The folder gets the plan as
//! a file that stands alone (its base scene beside it), an array job with one task
//! per shard, and a merge job; the scripts need nothing on the cluster but the
//! vibrogrind binary and the shared folder.

use std::path::{Path, PathBuf};

use super::plan::Plan;
use super::study::StudyError;

/// The job's shape.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SlurmOptions {
    pub tasks: usize,
    pub partition: Option<String>,
    /// Slurm's time limit per task, as `sbatch --time` takes it.
    pub time: Option<String>,
    pub cpus_per_task: usize,
}

/// What was written, and how to submit it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Scripts {
    pub sweep: PathBuf,
    pub merge: PathBuf,
    /// The shell command that submits the array and the merge after it.
    pub submit: String,
}

/// Writes `plan.toml`, `base.toml`, `sweep.sbatch` and `merge.sbatch` into `out`.
/// `binary` is the vibrogrind the tasks run (an absolute path on the shared file
/// system, or a name on the nodes' PATH).
pub fn write(
    plan: &Plan,
    out: &Path,
    binary: &Path,
    opts: &SlurmOptions,
) -> Result<Scripts, StudyError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |cause| StudyError::Io { path, cause }
    };
    let logs = out.join("logs");
    std::fs::create_dir_all(&logs).map_err(io(&logs))?;
    let out = std::fs::canonicalize(out).map_err(io(out))?;
    let (plan_text, base_text) = plan.to_standalone("base.toml");
    for (name, text) in [("plan.toml", plan_text), ("base.toml", base_text)] {
        let file = out.join(name);
        std::fs::write(&file, text).map_err(io(&file))?;
    }
    let quote = |p: &Path| format!("'{}'", p.display().to_string().replace('\'', r"'\''"));
    let (bin, dir) = (quote(binary), quote(&out));
    let mut head = String::new();
    if let Some(p) = &opts.partition {
        head.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &opts.time {
        head.push_str(&format!("#SBATCH --time={t}\n"));
    }
    let n = opts.tasks.max(1);
    let sweep = format!(
        "#!/bin/bash\n\
         #SBATCH --job-name=vibrogrind-sweep\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --output={logs}/sweep-%A_%a.out\n\
         {head}\
         # Task I runs shard I of {n} on its CPUs. A task killed or pre-empted and\n\
         # submitted again (sbatch --array=I this-file) runs only the points it lacks.\n\
         set -eu\n\
         export RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-{cpus}}}\"\n\
         exec {bin} sweep {dir}/plan.toml --out {dir} --shard \"$SLURM_ARRAY_TASK_ID/{n}\"\n",
        last = n - 1,
        cpus = opts.cpus_per_task.max(1),
        logs = out.join("logs").display(),
    );
    let merge = format!(
        "#!/bin/bash\n\
         #SBATCH --job-name=vibrogrind-merge\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --output={logs}/merge-%j.out\n\
         {head}\
         # Checks that every point is there exactly once and writes merged.parquet and\n\
         # merged.csv; it names the missing points if a task did not finish.\n\
         set -eu\n\
         exec {bin} sweep merge {dir} --csv {dir}/merged.csv\n",
        logs = out.join("logs").display(),
    );
    let (sweep_file, merge_file) = (out.join("sweep.sbatch"), out.join("merge.sbatch"));
    for (file, text) in [(&sweep_file, sweep), (&merge_file, merge)] {
        std::fs::write(file, text).map_err(io(file))?;
    }
    let submit = format!(
        "jid=$(sbatch --parsable {}) && sbatch --dependency=afterany:$jid {}",
        quote(&sweep_file),
        quote(&merge_file)
    );
    Ok(Scripts {
        sweep: sweep_file,
        merge: merge_file,
        submit,
    })
}
