//! A Slurm job array for a study: one array task per case, each running
//! `tilth study run-case STUDY --case $SLURM_ARRAY_TASK_ID`. Cases write only their own
//! folders, so the tasks never contend for a file; `tilth study collect` gathers them after.

use crate::spec::Study;
use std::path::Path;

/// What goes into the script besides the study.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    /// The `tilth` executable the tasks run (absolute, so the job finds it).
    pub exe: String,
    pub cpus_per_task: usize,
    /// `--time` (e.g. "02:00:00"), if any.
    pub time: Option<String>,
    pub partition: Option<String>,
    /// `--mem`, if any (e.g. "8G").
    pub mem: Option<String>,
    /// The folder the tasks run in: saved soil bins go to `bins/` there and are shared.
    pub workdir: String,
}

fn quote(s: &str) -> String {
    if s.chars().all(|c| c.is_ascii_alphanumeric() || "/._-+=:,".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The job-array script for `cases` cases of `study` (file at `study_file`, absolute).
pub fn script(study: &Study, study_file: &Path, cases: usize, o: &SlurmOptions) -> String {
    let out = std::path::absolute(study.out_dir()).unwrap_or_else(|_| study.out_dir());
    let mut s = String::from("#!/bin/bash\n");
    s.push_str(&format!("# tilth study {}: {} case(s), one array task each.\n", study.name, cases));
    s.push_str("# Submit with `sbatch` this file; when all tasks have ended, gather the results with\n");
    s.push_str(&format!(
        "#   {} study collect {}\n",
        quote(&o.exe),
        quote(&study_file.display().to_string())
    ));
    s.push_str(&format!("#SBATCH --job-name={}\n", study.name));
    s.push_str(&format!("#SBATCH --array=0-{}\n", cases.saturating_sub(1)));
    s.push_str("#SBATCH --ntasks=1\n");
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", o.cpus_per_task));
    if let Some(t) = &o.time {
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    if let Some(p) = &o.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(m) = &o.mem {
        s.push_str(&format!("#SBATCH --mem={m}\n"));
    }
    s.push_str(&format!("#SBATCH --output={}/slurm/case_%a.out\n", out.display()));
    s.push_str("set -euo pipefail\n");
    s.push_str(&format!("cd {}\n", quote(&o.workdir)));
    s.push_str(&format!(
        "{} study run-case {} --case \"$SLURM_ARRAY_TASK_ID\" --threads \"${{SLURM_CPUS_PER_TASK:-{}}}\"\n",
        quote(&o.exe),
        quote(&study_file.display().to_string()),
        o.cpus_per_task
    ));
    s
}
