//! `sweep --emit slurm` on a real cluster: a single-node Slurm from Debian's packages
//! (installed by `scripts/setup-slurm.sh`), started by this test in a temporary
//! directory and stopped by it, runs the emitted array job of a 24-run sweep in 4 shards
//! and its merge job; the merged CSV equals the same sweep run here in one piece (apart
//! from `wall_s`). A shard cancelled mid-run with `scancel` makes merge fail naming it,
//! and the `sbatch` line merge gives completes the sweep.
//!
//! Needs root (to install the packages and to run `slurmd`) and apt-get: without them the
//! test fails, saying so, rather than pass without having run.

// A test crate: its helpers panic on purpose, like the tests that call them.
#![allow(clippy::unwrap_used, clippy::expect_used)]
// It waits on a real scheduler: it polls, and measures the runs' wall time.
#![allow(clippy::disallowed_methods)]

mod common;

use std::collections::BTreeMap;
use std::net::TcpListener;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{repo_root, run_ok, s, scantwin};

/// The grid: 3 slips × 2 IMU noise factors × 4 seeds = 24 runs of 3 s of the calibration
/// drive (a few tenths of a second each: a shard of 6 runs lasts long enough to be
/// cancelled while it runs).
const GRID: [&str; 12] = [
    "--scene",
    "calibration",
    "--param",
    "slip=0,0.02,0.04",
    "--param",
    "imu_noise=1,2",
    "--seeds",
    "4",
    "--duration",
    "3",
    "--out",
    "PLACEHOLDER",
];

/// How long a job may take before the test gives up.
const JOB_TIMEOUT: Duration = Duration::from_secs(300);

/// A single-node Slurm cluster (munged, slurmctld, slurmd) in a temporary directory;
/// stopped (its jobs cancelled, its daemons ended) when dropped, on failure too.
struct Cluster {
    dir: tempfile::TempDir,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

impl Cluster {
    fn start() -> Self {
        let setup = Command::new("bash")
            .arg(repo_root().join("scripts/setup-slurm.sh"))
            .output()
            .expect("bash runs");
        assert!(
            setup.status.success(),
            "scripts/setup-slurm.sh failed (the Slurm test needs root and apt-get to install \
             munge, slurmctld, slurmd and slurm-client):\n{}",
            String::from_utf8_lossy(&setup.stderr)
        );
        let uid = Command::new("id").arg("-u").output().expect("id runs");
        assert_eq!(
            String::from_utf8_lossy(&uid.stdout).trim(),
            "0",
            "the Slurm test runs slurmd, which needs root"
        );

        let dir = tempfile::Builder::new()
            .prefix("scantwin-slurm-")
            .tempdir()
            .unwrap();
        let root = dir.path().to_owned();
        // munged requires its socket's directories to be searchable by all.
        std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o755)).unwrap();
        for sub in ["state", "spool", "log", "munge", "key"] {
            std::fs::create_dir(root.join(sub)).unwrap();
        }
        std::fs::set_permissions(root.join("key"), std::fs::Permissions::from_mode(0o700)).unwrap();
        let key = root.join("key/munge.key");
        let made = Command::new("mungekey")
            .arg("--create")
            .arg(format!("--keyfile={}", key.display()))
            .output()
            .expect("mungekey runs");
        assert!(made.status.success(), "mungekey: {made:?}");
        let socket = root.join("munge/munge.socket");
        let conf = root.join("slurm.conf");
        let mut cluster = Self {
            dir,
            conf: conf.clone(),
            daemons: Vec::new(),
        };
        cluster.spawn(
            "munged",
            Command::new("munged").args([
                "-F",
                &format!("--socket={}", socket.display()),
                &format!("--key-file={}", key.display()),
                &format!("--pid-file={}", root.join("munge/munged.pid").display()),
                &format!("--log-file={}", root.join("log/munged.log").display()),
                &format!("--seed-file={}", root.join("key/munged.seed").display()),
            ]),
        );
        cluster.wait_for("munged's socket", || socket.exists());

        // slurmctld and slurmd know this machine by its short host name.
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
        let host = host.trim().split('.').next().unwrap().to_owned();
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let port = || {
            TcpListener::bind("127.0.0.1:0")
                .unwrap()
                .local_addr()
                .unwrap()
                .port()
        };
        let (ctld_port, d_port) = (port(), port());
        let r = root.display();
        std::fs::write(
            &conf,
            format!(
                "ClusterName=scantwin-test
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={d_port}
AuthType=auth/munge
AuthInfo=socket={socket}
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation={r}/state
SlurmdSpoolDir={r}/spool
SlurmctldPidFile={r}/slurmctld.pid
SlurmdPidFile={r}/slurmd.pid
SlurmctldLogFile={r}/log/slurmctld.log
SlurmdLogFile={r}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
MailProg=/bin/true
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
SwitchType=switch/none
SchedulerParameters=sched_interval=1
MinJobAge=600
KillWait=10
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory=1000 State=UNKNOWN
PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP
",
                socket = socket.display()
            ),
        )
        .unwrap();
        let slurmctld = cluster
            .command("slurmctld")
            .args(["-D", "-i"])
            .output_to(&root, "slurmctld");
        cluster.daemons.push(("slurmctld", slurmctld));
        let slurmd = cluster
            .command("slurmd")
            .arg("-D")
            .output_to(&root, "slurmd");
        cluster.daemons.push(("slurmd", slurmd));
        cluster.wait_for("the node to be idle", || {
            let out = cluster.command("sinfo").args(["-h", "-o", "%T"]).output();
            out.is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        });
        cluster
    }

    /// Spawns a daemon in the foreground, its output in log/NAME.out.
    fn spawn(&mut self, name: &'static str, command: &mut Command) {
        let child = command.output_to(self.dir.path(), name);
        self.daemons.push((name, child));
    }

    /// A Slurm command against this cluster.
    fn command(&self, program: &str) -> Command {
        let mut command = Command::new(program);
        command.env("SLURM_CONF", &self.conf);
        command
    }

    /// Runs a Slurm command, panicking with its output if it fails.
    fn run(&self, program: &str, args: &[&str]) -> String {
        let out = self.command(program).args(args).output().expect("runs");
        assert!(
            out.status.success(),
            "{program} {args:?}: {out:?}\n{}",
            self.logs()
        );
        String::from_utf8(out.stdout).unwrap()
    }

    /// Submits a script; returns its job id.
    fn sbatch(&self, args: &[&str]) -> String {
        let mut full = vec!["--parsable"];
        full.extend_from_slice(args);
        let id = self.run("sbatch", &full);
        id.trim().split(';').next().unwrap().to_owned()
    }

    /// The states of the cluster's jobs (array tasks one by one) as `ID STATE` lines.
    fn queue(&self) -> String {
        self.run("squeue", &["-h", "-r", "-o", "%i %T"])
    }

    /// Waits until no job is queued or running.
    fn wait_idle(&self) {
        self.wait_for("every job to end", || self.queue().trim().is_empty());
    }

    fn wait_for(&self, what: &str, mut done: impl FnMut() -> bool) {
        let started = Instant::now();
        while !done() {
            assert!(
                started.elapsed() < JOB_TIMEOUT,
                "waited {JOB_TIMEOUT:?} for {what}\n{}",
                self.logs()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Every daemon log, for a failure's message.
    fn logs(&self) -> String {
        let mut text = String::new();
        for entry in std::fs::read_dir(self.dir.path().join("log"))
            .unwrap()
            .flatten()
        {
            let body = std::fs::read_to_string(entry.path()).unwrap_or_default();
            let tail: Vec<&str> = body.lines().rev().take(20).collect();
            text.push_str(&format!("--- {}\n", entry.path().display()));
            for line in tail.into_iter().rev() {
                text.push_str(line);
                text.push('\n');
            }
        }
        text
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if let Ok(out) = self.command("scancel").args(["--user", "root"]).output()
            && out.status.success()
        {
            let started = Instant::now();
            while started.elapsed() < Duration::from_secs(30) {
                let queue = self.command("squeue").arg("-h").output();
                if queue_empty(&queue) {
                    break;
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        }
        // slurmd first (it ends the job steps it started), then the controller, then munge.
        for (_, child) in self.daemons.iter_mut().rev() {
            let _ = Command::new("kill")
                .arg("-TERM")
                .arg(child.id().to_string())
                .status();
            let started = Instant::now();
            while started.elapsed() < Duration::from_secs(10) {
                if let Ok(Some(_)) = child.try_wait() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Whether squeue's output says no job is left (or squeue no longer answers).
fn queue_empty(out: &std::io::Result<Output>) -> bool {
    match out {
        Ok(out) => !out.status.success() || out.stdout.iter().all(u8::is_ascii_whitespace),
        Err(_) => true,
    }
}

/// Spawns with stdout and stderr to `DIR/log/NAME.out`.
trait OutputTo {
    fn output_to(&mut self, dir: &Path, name: &str) -> Child;
}

impl OutputTo for Command {
    fn output_to(&mut self, dir: &Path, name: &str) -> Child {
        let log = std::fs::File::create(dir.join(format!("log/{name}.out"))).unwrap();
        self.stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"))
    }
}

/// The grid's arguments with `--out out`.
fn grid(out: &Path) -> Vec<&str> {
    let mut args = GRID.to_vec();
    *args.last_mut().unwrap() = s(out);
    args
}

/// A sweep CSV's rows without `wall_s`, column → cell.
fn without_wall(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|line| {
            // Cells of this grid's rows hold no commas but in `notes`, the last column.
            let cells: Vec<&str> = line.splitn(header.len(), ',').collect();
            header
                .iter()
                .zip(cells)
                .filter(|(h, _)| **h != "wall_s")
                .map(|(h, c)| ((*h).to_owned(), c.to_owned()))
                .collect()
        })
        .collect()
}

/// The task logs of an emitted job directory, for a failure's message.
fn task_logs(jobs: &Path) -> String {
    let mut text = String::new();
    if let Ok(entries) = std::fs::read_dir(jobs.join("logs")) {
        for entry in entries.flatten() {
            text.push_str(&format!(
                "--- {}\n{}\n",
                entry.path().display(),
                std::fs::read_to_string(entry.path()).unwrap_or_default()
            ));
        }
    }
    text
}

#[test]
fn an_emitted_array_job_on_slurm_merges_to_the_local_sweep_and_a_cancelled_shard_resubmits() {
    let cluster = Cluster::start();
    let work = tempfile::tempdir().unwrap();
    let w = work.path();

    // The sweep in one piece, here.
    let local = w.join("local.csv");
    let mut args = vec!["sweep"];
    args.extend(grid(&local));
    args.extend(["--jobs", "2"]);
    let started = Instant::now();
    run_ok(&args);
    let local_s = started.elapsed().as_secs_f64();
    let expected = without_wall(&local);
    assert_eq!(expected.len(), 24);

    // The same grid as an array job of 4 shards and its merge.
    let emit = |jobs: &Path, results: &Path| {
        let mut args = vec!["sweep"];
        args.extend(grid(results));
        args.extend(["--emit", "slurm", s(jobs), "--shards", "4"]);
        run_ok(&args);
        jobs.join("sweep.sbatch")
    };
    let jobs = w.join("jobs");
    let results = w.join("results.csv");
    let script = emit(&jobs, &results);
    let started = Instant::now();
    cluster.sbatch(&[s(&script)]);
    cluster.wait_idle();
    let slurm_s = started.elapsed().as_secs_f64();
    assert!(
        results.exists(),
        "the merge job wrote no {}\n{}\n{}",
        results.display(),
        task_logs(&jobs),
        cluster.logs()
    );
    assert_eq!(
        without_wall(&results),
        expected,
        "Slurm's merge vs one piece"
    );
    eprintln!(
        "24 runs: {local_s:.1} s in one piece on 2 threads, {slurm_s:.1} s as a Slurm array \
         job of 4 shards (1 CPU each) and its merge, submission to merged CSV"
    );

    // Shard 1 cancelled while it runs: no CSV of it, no merge; merge says what to resubmit.
    let jobs = w.join("jobs-cancelled");
    let results = w.join("results-cancelled.csv");
    let script = emit(&jobs, &results);
    let array = cluster.sbatch(&[s(&script)]);
    let task = format!("{array}_1");
    cluster.wait_for("shard 1 to run", || {
        cluster
            .queue()
            .lines()
            .any(|l| l == format!("{task} RUNNING"))
    });
    cluster.run("scancel", &[&task]);
    cluster.wait_idle();
    assert!(!results.exists(), "merged although shard 1 was cancelled");
    assert!(
        !jobs.join("shard-1.csv").exists(),
        "a cancelled shard left its CSV"
    );
    let shards: Vec<PathBuf> = (0..4)
        .map(|k| jobs.join(format!("shard-{k}.csv")))
        .collect();
    let mut merge = vec!["sweep", "merge"];
    merge.extend(shards.iter().map(|p| s(p)));
    merge.extend(["--out", s(&results)]);
    let out = scantwin().args(&merge).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("shard 1/4 (all its 6 runs)"), "{err}");
    let line = err
        .split('`')
        .find(|part| part.starts_with("sbatch "))
        .unwrap_or_else(|| panic!("no sbatch line in: {err}"));
    let jobs_abs = jobs.canonicalize().unwrap();
    assert_eq!(
        line,
        format!(
            "sbatch --array=1 {}",
            jobs_abs.join("sweep.sbatch").display()
        )
    );
    let words: Vec<&str> = line.split_whitespace().skip(1).collect();
    cluster.sbatch(&words);
    cluster.wait_idle();
    assert!(
        results.exists(),
        "resubmitting shard 1 did not complete the sweep\n{}",
        task_logs(&jobs)
    );
    assert_eq!(without_wall(&results), expected, "resubmitted vs one piece");
}
