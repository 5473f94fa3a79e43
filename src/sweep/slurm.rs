//! `sweep --emit slurm DIR --shards N`: the sbatch scripts that run a sweep's shards as a
//! Slurm array job (one task per shard) and merge them when every task succeeded, on a
//! cluster whose nodes share DIR, the program and the output's directory.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};

use crate::output::write_file;
use crate::sweep::runner::directory_of;

/// The array job's script in DIR.
pub const SWEEP_SCRIPT: &str = "sweep.sbatch";
/// The merge job's script in DIR.
pub const MERGE_SCRIPT: &str = "merge.sbatch";
/// The task logs' directory in DIR.
pub const LOG_DIR: &str = "logs";
/// Seconds added to every task's time limit: start-up, loading, a slow node.
const TIME_MARGIN_S: f64 = 300.0;
/// Factor on the estimated time of a task: runs of other settings may take longer than
/// the one measured.
const TIME_FACTOR: f64 = 2.0;
/// The merge job's time limit: it reads and writes CSVs.
const MERGE_TIME_S: u64 = 600;

/// The array job of a sweep and its merge.
#[derive(Debug, Clone)]
pub struct SlurmJob {
    /// DIR, absolute.
    pub dir: PathBuf,
    /// The `scantwin` that runs on the nodes, absolute.
    pub program: PathBuf,
    /// The sweep's own arguments (`--scene …`, `--param …`, `--duration …`).
    pub sweep_args: Vec<String>,
    /// `sweep merge`'s arguments after the shards (`--out …`, baseline).
    pub merge_args: Vec<String>,
    /// The grid's fingerprint.
    pub fingerprint: String,
    /// The scene's name.
    pub scene: String,
    /// Runs in the grid.
    pub runs: usize,
    /// Shards (array tasks).
    pub shards: usize,
    /// CPUs per task (the shard's `--jobs`).
    pub cpus: usize,
    /// The measured wall time of one run, s.
    pub run_s: f64,
}

impl SlurmJob {
    /// Writes `DIR/merge.sbatch` and `DIR/sweep.sbatch`, each staged.
    pub fn write(&self) -> anyhow::Result<()> {
        write_file(&self.dir.join(MERGE_SCRIPT), self.merge_script())?;
        write_file(&self.dir.join(SWEEP_SCRIPT), self.sweep_script())
    }

    /// Runs in the largest shard.
    pub fn runs_per_shard(&self) -> usize {
        self.runs.div_ceil(self.shards)
    }

    /// A task's time limit, s: `TIME_FACTOR` × (its rounds of `cpus` parallel runs ×
    /// the measured run time) + `TIME_MARGIN_S`, in whole minutes.
    pub fn time_limit_s(&self) -> u64 {
        let rounds = self.runs_per_shard().div_ceil(self.cpus) as f64;
        let seconds = TIME_FACTOR * rounds * self.run_s + TIME_MARGIN_S;
        ((seconds / 60.0).ceil() as u64).max(1) * 60
    }

    /// DIR/sweep.sbatch.
    pub fn sweep_script(&self) -> String {
        let dir = self.dir.display();
        let script = self.dir.join(SWEEP_SCRIPT);
        let merge = self.dir.join(MERGE_SCRIPT);
        let mut out = String::new();
        let _ = writeln!(out, "#!/bin/bash");
        let _ = writeln!(
            out,
            "# scantwin sweep of `{}` as a Slurm array job: {} runs (grid {}) in {} shards of up to {},",
            self.scene,
            self.runs,
            self.fingerprint,
            self.shards,
            self.runs_per_shard()
        );
        let _ = writeln!(
            out,
            "# one task per shard; the array's lowest task submits {MERGE_SCRIPT}, which merges the"
        );
        let _ = writeln!(out, "# shards when every task succeeded (afterok).");
        let _ = writeln!(out, "#   submit:               sbatch {}", script.display());
        let _ = writeln!(
            out,
            "#   resubmit shards 1, 3: sbatch --array=1,3 {}   (`scantwin sweep merge` names them)",
            script.display()
        );
        let _ = writeln!(
            out,
            "# Time limit: {TIME_FACTOR} × {} rounds of {} parallel runs × {:.1} s (one run, measured) + {} min;",
            self.runs_per_shard().div_ceil(self.cpus),
            self.cpus,
            self.run_s,
            TIME_MARGIN_S / 60.0
        );
        let _ = writeln!(out, "# `sbatch --time=…` overrides it.");
        let _ = writeln!(out, "#SBATCH --job-name=scantwin-sweep");
        let _ = writeln!(out, "#SBATCH --array=0-{}", self.shards - 1);
        let _ = writeln!(out, "#SBATCH --cpus-per-task={}", self.cpus);
        let _ = writeln!(out, "#SBATCH --time={}", slurm_time(self.time_limit_s()));
        let _ = writeln!(out, "#SBATCH --output={dir}/{LOG_DIR}/shard-%a-%A.out");
        let _ = writeln!(
            out,
            "# A task lost with its node (or preempted) is queued again and runs its shard anew:"
        );
        let _ = writeln!(
            out,
            "# the shard's CSV appears only when complete, and the merge waits for it."
        );
        let _ = writeln!(out, "#SBATCH --requeue");
        let _ = writeln!(out, "set -euo pipefail");
        let _ = writeln!(
            out,
            "k=${{SLURM_ARRAY_TASK_ID:?submit with sbatch, as an array job}}"
        );
        let _ = writeln!(
            out,
            "if [ \"$k\" = \"${{SLURM_ARRAY_TASK_MIN:-$k}}\" ] && [ \"${{SLURM_RESTART_COUNT:-0}}\" = 0 ]; then"
        );
        let _ = writeln!(
            out,
            "  merge=$(sbatch --parsable --dependency=afterok:\"$SLURM_ARRAY_JOB_ID\" --kill-on-invalid-dep=yes {})",
            shell_quote(&merge.display().to_string())
        );
        let _ = writeln!(
            out,
            "  echo \"submitted the merge job $merge (after array job $SLURM_ARRAY_JOB_ID)\""
        );
        let _ = writeln!(out, "fi");
        let mut command = vec![
            shell_quote(&self.program.display().to_string()),
            "sweep".to_owned(),
        ];
        command.extend(self.sweep_args.iter().map(|a| shell_quote(a)));
        command.extend([
            "--jobs".to_owned(),
            "\"${SLURM_CPUS_PER_TASK:-1}\"".to_owned(),
            "--shard".to_owned(),
            format!("\"$k/{}\"", self.shards),
            "--out".to_owned(),
            format!(
                "{}/shard-\"$k\".csv",
                shell_quote(&self.dir.display().to_string())
            ),
        ]);
        let _ = writeln!(out, "exec {}", command.join(" "));
        out
    }

    /// DIR/merge.sbatch.
    pub fn merge_script(&self) -> String {
        let dir = self.dir.display();
        let mut out = String::new();
        let _ = writeln!(out, "#!/bin/bash");
        let _ = writeln!(
            out,
            "# Merges the {} shards of {SWEEP_SCRIPT} (grid {}); its lowest task submits this job.",
            self.shards, self.fingerprint
        );
        let _ = writeln!(out, "#SBATCH --job-name=scantwin-sweep-merge");
        let _ = writeln!(out, "#SBATCH --cpus-per-task=1");
        let _ = writeln!(out, "#SBATCH --time={}", slurm_time(MERGE_TIME_S));
        let _ = writeln!(out, "#SBATCH --output={dir}/{LOG_DIR}/merge-%j.out");
        let _ = writeln!(out, "set -euo pipefail");
        let _ = writeln!(out, "shards=()");
        let _ = writeln!(
            out,
            "for ((k = 0; k < {}; k++)); do shards+=({}/shard-\"$k\".csv); done",
            self.shards,
            shell_quote(&self.dir.display().to_string())
        );
        let mut command = vec![
            shell_quote(&self.program.display().to_string()),
            "sweep".to_owned(),
            "merge".to_owned(),
            "\"${shards[@]}\"".to_owned(),
        ];
        command.extend(self.merge_args.iter().map(|a| shell_quote(a)));
        let _ = writeln!(out, "exec {}", command.join(" "));
        out
    }
}

/// `path` with its directory made absolute (the directory must exist).
pub fn absolute_file(path: &Path) -> anyhow::Result<PathBuf> {
    let dir = directory_of(path)?
        .canonicalize()
        .with_context(|| format!("{}: cannot resolve its directory", path.display()))?;
    let name = path
        .file_name()
        .ok_or_else(|| anyhow!("{}: not a file name", path.display()))?;
    Ok(dir.join(name))
}

/// The job's directory, absolute, checked: a path `#SBATCH` lines can carry, without
/// the shard CSVs of an earlier sweep.
pub fn job_directory(dir: &Path) -> anyhow::Result<PathBuf> {
    let dir =
        std::path::absolute(dir).with_context(|| format!("{}: cannot resolve", dir.display()))?;
    let shown = dir.display().to_string();
    if shown.contains(|c: char| c.is_whitespace() || "%'\"\\".contains(c)) {
        bail!(
            "{shown}: sbatch's #SBATCH lines cannot carry this path: use a directory without spaces, quotes or %"
        );
    }
    if dir.is_dir() {
        let stale: Vec<String> = std::fs::read_dir(&dir)
            .with_context(|| format!("{shown}: cannot list"))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|name| name.starts_with("shard-") && name.ends_with(".csv"))
            .collect();
        if !stale.is_empty() {
            bail!(
                "{shown}: holds shard CSVs of an earlier sweep ({}): emit into another directory or remove them",
                stale.join(", ")
            );
        }
    }
    Ok(dir)
}

/// A time limit as sbatch takes it: `D-HH:MM:SS`, or `HH:MM:SS` under a day.
pub fn slurm_time(seconds: u64) -> String {
    let (days, rest) = (seconds / 86_400, seconds % 86_400);
    let hms = format!(
        "{:02}:{:02}:{:02}",
        rest / 3600,
        rest % 3600 / 60,
        rest % 60
    );
    if days > 0 {
        format!("{days}-{hms}")
    } else {
        hms
    }
}

/// `text` as one bash word: as is when it is safe, else in single quotes.
pub fn shell_quote(text: &str) -> String {
    let safe = !text.is_empty()
        && text
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=,:+@%".contains(c));
    if safe {
        text.to_owned()
    } else {
        format!("'{}'", text.replace('\'', "'\\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job() -> SlurmJob {
        SlurmJob {
            dir: PathBuf::from("/shared/sweep"),
            program: PathBuf::from("/opt/scantwin/bin/scantwin"),
            sweep_args: ["--scene", "calibration", "--param", "slip=0,0.03"]
                .map(str::to_owned)
                .to_vec(),
            merge_args: ["--out", "/shared/results.csv"].map(str::to_owned).to_vec(),
            fingerprint: "0123456789abcdef".to_owned(),
            scene: "calibration".to_owned(),
            runs: 24,
            shards: 4,
            cpus: 2,
            run_s: 30.0,
        }
    }

    #[test]
    fn the_time_limit_follows_the_grid_and_the_measured_run() {
        let job = job();
        assert_eq!(job.runs_per_shard(), 6);
        // 2 × (3 rounds × 30 s) + 300 s = 480 s.
        assert_eq!(job.time_limit_s(), 480);
        let one = SlurmJob {
            shards: 1,
            cpus: 1,
            ..job
        };
        // 2 × 24 × 30 s + 300 s = 1740 s = 29 min.
        assert_eq!(one.time_limit_s(), 29 * 60);
        assert_eq!(slurm_time(29 * 60), "00:29:00");
        assert_eq!(slurm_time(86_400 + 3661), "1-01:01:01");
    }

    #[test]
    fn the_scripts_run_each_shard_and_submit_the_merge_after_the_array() {
        let job = job();
        let sweep = job.sweep_script();
        for line in [
            "#SBATCH --array=0-3",
            "#SBATCH --cpus-per-task=2",
            "#SBATCH --time=00:08:00",
            "#SBATCH --output=/shared/sweep/logs/shard-%a-%A.out",
            "#SBATCH --requeue",
            "--dependency=afterok:\"$SLURM_ARRAY_JOB_ID\"",
            "/shared/sweep/merge.sbatch",
            "--shard \"$k/4\" --out /shared/sweep/shard-\"$k\".csv",
            "0123456789abcdef",
        ] {
            assert!(sweep.contains(line), "`{line}` not in\n{sweep}");
        }
        let merge = job.merge_script();
        assert!(merge.contains("k < 4"), "{merge}");
        assert!(
            merge.contains("sweep merge \"${shards[@]}\" --out /shared/results.csv"),
            "{merge}"
        );
    }

    #[test]
    fn words_are_quoted_for_bash_when_needed() {
        assert_eq!(shell_quote("slip=0,0.03"), "slip=0,0.03");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
        assert_eq!(shell_quote(""), "''");
    }
}
