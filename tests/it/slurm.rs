//! The Slurm scripts of `scripts/slurm/` on a live one-node cluster: the
//! collision models, the training of the policy seeds and the sharded
//! sweep of the small study, submitted as one chain of array jobs, must
//! give the seeds, models, store and report of one process byte for byte;
//! and a shard killed by `scancel` leaves a store that `merge` calls
//! incomplete and `report` refuses, until the rerun task completes it to
//! the same result.
//!
//! The cluster is started here, from `scripts/slurm/test-cluster/slurm.conf.in`,
//! with a munged of its own, every file in a scratch folder, and stopped by
//! PID when the test ends, passed or not. Slurm is installed with apt where
//! it is missing and the test runs as root (`.ci/run` installs it too);
//! where it cannot be, the test says why and passes without checking.

use std::collections::BTreeMap;
use std::io::Read;
use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use bunkerlab::sweep::store_path;

use crate::common::{bunkerlab_in, dump, ok, partial_report_is_refused, repo, study_dir};

/// The daemons and client commands the cluster needs.
const PROGRAMS: [&str; 8] = [
    "munged",
    "slurmctld",
    "slurmd",
    "sbatch",
    "scontrol",
    "scancel",
    "sinfo",
    "squeue",
];

/// `name` on PATH or in the system folders a non-login root shell may
/// lack on its PATH.
fn program(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/sbin"].map(PathBuf::from))
        .map(|dir| dir.join(name))
        .find(|file| file.is_file())
}

fn run_text(command: &mut Command) -> Option<String> {
    let out = command.output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// Why no cluster can start here, after installing Slurm and munge with
/// apt when they are missing; `None` when one can.
fn slurm_unavailable() -> Option<String> {
    if run_text(Command::new("id").arg("-u")).as_deref() != Some("0") {
        return Some(
            "not root: the cluster runs munged as user munge and slurmd as root".to_string(),
        );
    }
    if PROGRAMS.iter().any(|p| program(p).is_none()) {
        if program("apt-get").is_none() {
            return Some("Slurm is not installed and there is no apt-get to install it".into());
        }
        let install = || {
            Command::new("apt-get")
                .args(["install", "-y", "-q", "slurm-wlm", "munge"])
                .env("DEBIAN_FRONTEND", "noninteractive")
                .output()
                .expect("apt-get runs")
        };
        let mut out = install();
        if !out.status.success() {
            // The package lists may be missing or old.
            let _ = Command::new("apt-get").args(["update", "-q"]).output();
            out = install();
        }
        if !out.status.success() {
            return Some(format!(
                "`apt-get install slurm-wlm munge` failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
    }
    PROGRAMS
        .iter()
        .find(|p| program(p).is_none())
        .map(|p| format!("slurm-wlm and munge are installed, yet `{p}` is not found"))
}

/// A one-node cluster of our own: munged, slurmctld and slurmd run in the
/// foreground as children of the test, so that their PIDs are known from
/// the start and they are stopped by PID on drop, also when a check fails.
struct Cluster {
    dir: tempfile::TempDir,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

impl Cluster {
    fn start() -> Cluster {
        let dir = tempfile::tempdir().unwrap();
        // munged, which runs as user munge, must reach its own folder.
        std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o711)).unwrap();
        for folder in ["state", "spool", "log"] {
            std::fs::create_dir(dir.path().join(folder)).unwrap();
        }
        let conf = dir.path().join("slurm.conf");
        let mut cluster = Cluster {
            dir,
            conf,
            daemons: Vec::new(),
        };
        let socket = cluster.start_munged();
        let node = node_facts();
        let ports = free_ports();
        let memory: u64 = node["RealMemory"].parse().unwrap();
        let template =
            std::fs::read_to_string(repo("scripts/slurm/test-cluster/slurm.conf.in")).unwrap();
        let mut text = template;
        for (field, value) in [
            ("@NODE@", node["NodeName"].clone()),
            ("@CPUS@", node["CPUs"].clone()),
            // Below the machine's, or slurmd would report less than its config.
            ("@MEMORY@", (memory - memory / 10).to_string()),
            ("@CTLD_PORT@", ports[0].clone()),
            ("@SLURMD_PORT@", ports[1].clone()),
            ("@MUNGE_SOCKET@", socket.display().to_string()),
            ("@DIR@", cluster.dir.path().display().to_string()),
        ] {
            assert!(text.contains(field), "slurm.conf.in has no {field}");
            text = text.replace(field, &value);
        }
        assert!(
            !text.lines().any(|l| !l.starts_with('#') && l.contains('@')),
            "a field of slurm.conf.in is not filled:\n{text}"
        );
        std::fs::write(&cluster.conf, text).unwrap();
        let conf = cluster.conf.display().to_string();
        cluster.spawn("slurmctld", &["-D", "-f", &conf], None);
        cluster.spawn(
            "slurmd",
            &["-D", "-f", &conf, "-N", &node["NodeName"]],
            None,
        );
        cluster.wait_until("the node is idle", Duration::from_secs(30), |c| {
            run_text(c.command("sinfo").args(["-h", "-N", "-o", "%t"])).as_deref() == Some("idle")
        });
        cluster
    }

    /// munged with a fresh key, as user munge, its files in `munge/`; the
    /// path of its socket once it listens.
    fn start_munged(&mut self) -> PathBuf {
        let id = |flag: &str| -> u32 {
            run_text(Command::new("id").args([flag, "munge"]))
                .expect("the munge package made user munge")
                .parse()
                .unwrap()
        };
        let (uid, gid) = (id("-u"), id("-g"));
        let home = self.dir.path().join("munge");
        std::fs::create_dir(&home).unwrap();
        std::os::unix::fs::chown(&home, Some(uid), Some(gid)).unwrap();
        // A key is random bytes that only munged may read.
        let mut key = vec![0u8; 1024];
        std::fs::File::open("/dev/urandom")
            .unwrap()
            .read_exact(&mut key)
            .unwrap();
        let key_file = home.join("munge.key");
        std::fs::write(&key_file, key).unwrap();
        std::fs::set_permissions(&key_file, std::fs::Permissions::from_mode(0o600)).unwrap();
        std::os::unix::fs::chown(&key_file, Some(uid), Some(gid)).unwrap();
        let socket = home.join("munge.socket");
        let at = |name: &str| home.join(name).display().to_string();
        let args = [
            "-F".to_string(),
            format!("--key-file={}", key_file.display()),
            format!("--socket={}", socket.display()),
            format!("--pid-file={}", at("munged.pid")),
            format!("--log-file={}", at("munged.log")),
            format!("--seed-file={}", at("munged.seed")),
        ];
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        self.spawn("munged", &args, Some((uid, gid)));
        self.wait_until("munged listens", Duration::from_secs(10), |_| {
            socket.exists()
        });
        socket
    }

    fn spawn(&mut self, name: &'static str, args: &[&str], user: Option<(u32, u32)>) {
        let log = |suffix: &str| {
            std::fs::File::create(self.dir.path().join(format!("log/{name}.{suffix}"))).unwrap()
        };
        let mut command = self.command(program(name).unwrap());
        command
            .args(args)
            .stdin(Stdio::null())
            .stdout(log("out"))
            .stderr(log("err"));
        if let Some((uid, gid)) = user {
            command.uid(uid).gid(gid);
        }
        let child = command.spawn().unwrap();
        self.daemons.push((name, child));
    }

    /// A Slurm client command (or script) aimed at this cluster, without
    /// the Slurm settings of the test's own environment (run inside a job,
    /// or with a default partition that this cluster lacks).
    fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut command = Command::new(program);
        for (name, _) in std::env::vars_os() {
            let text = name.to_string_lossy();
            if text.starts_with("SLURM_") || text.starts_with("SBATCH_") {
                command.env_remove(&name);
            }
        }
        command.env("SLURM_CONF", &self.conf);
        command
    }

    /// Polls `ready` every 100 ms; fails with the daemons' logs when it
    /// takes longer than `limit` or a daemon has exited.
    fn wait_until(&mut self, what: &str, limit: Duration, ready: impl Fn(&Cluster) -> bool) {
        let start = Instant::now();
        loop {
            if ready(self) {
                return;
            }
            let exited: Vec<&str> = self
                .daemons
                .iter_mut()
                .filter_map(|(name, child)| child.try_wait().unwrap().map(|_| *name))
                .collect();
            assert!(
                exited.is_empty() && start.elapsed() < limit,
                "waiting until {what}: {exited:?} exited, {:.1} s passed\n{}",
                start.elapsed().as_secs_f64(),
                self.logs()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// The daemons' logs, for a failure's message.
    fn logs(&self) -> String {
        let mut text = String::new();
        let mut files: Vec<PathBuf> = std::fs::read_dir(self.dir.path().join("log"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for file in files {
            let content = std::fs::read_to_string(&file).unwrap_or_default();
            let lines: Vec<&str> = content.lines().collect();
            let tail = lines[lines.len().saturating_sub(30)..].join("\n");
            text += &format!("--- {}\n{tail}\n", file.display());
        }
        text
    }

    /// Each task's (or job's) state and exit code once none is pending or
    /// running, keyed by its id (`12_3` for task 3 of array 12).
    fn wait_for(&mut self, job: &str) -> BTreeMap<String, (String, String)> {
        let show = |c: &Cluster| -> Vec<(String, String, String)> {
            let text = run_text(c.command("scontrol").args(["show", "job", "-o", job]))
                .expect("scontrol shows the job");
            text.lines()
                .map(|line| {
                    let field = |key: &str| {
                        line.split_whitespace()
                            .find_map(|w| w.strip_prefix(key))
                            .unwrap_or_default()
                            .to_string()
                    };
                    let id = match field("ArrayTaskId=").as_str() {
                        "" => field("JobId="),
                        task => format!("{}_{task}", field("ArrayJobId=")),
                    };
                    (id, field("JobState="), field("ExitCode="))
                })
                .collect()
        };
        let finished = [
            "COMPLETED",
            "FAILED",
            "CANCELLED",
            "TIMEOUT",
            "NODE_FAIL",
            "OUT_OF_MEMORY",
        ];
        self.wait_until(&format!("job {job} ends"), Duration::from_secs(300), |c| {
            show(c)
                .iter()
                .all(|(_, state, _)| finished.contains(&state.as_str()))
        });
        show(self)
            .into_iter()
            .map(|(id, state, exit)| (id, (state, exit)))
            .collect()
    }

    /// The id of the array a job waits for (`afterok:12_*`).
    fn dependency(&self, job: &str) -> String {
        let text = run_text(self.command("scontrol").args(["show", "job", "-o", job])).unwrap();
        let dependency = text
            .split_whitespace()
            .find_map(|w| w.strip_prefix("Dependency=afterok:"))
            .unwrap_or_else(|| panic!("job {job} waits for no array: {text}"));
        dependency.split('_').next().unwrap().to_string()
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let controller_runs = self
            .daemons
            .iter_mut()
            .any(|(name, child)| *name == "slurmctld" && child.try_wait().unwrap().is_none());
        if std::thread::panicking() && controller_runs {
            // A failed check may leave jobs behind: no job step may outlive slurmd.
            let _ = self.command("scancel").args(["--user", "root"]).status();
        }
        // The reverse of their start: slurmd, slurmctld, munged.
        while let Some((name, mut child)) = self.daemons.pop() {
            let _ = Command::new("kill").arg(child.id().to_string()).status();
            let start = Instant::now();
            while child.try_wait().unwrap().is_none() && start.elapsed() < Duration::from_secs(10) {
                std::thread::sleep(Duration::from_millis(50));
            }
            if child.try_wait().unwrap().is_none() {
                eprintln!("{name} (pid {}) ignored SIGTERM: killed", child.id());
                let _ = child.kill();
                let _ = child.wait();
            }
        }
    }
}

/// `slurmd -C`'s facts about this machine: NodeName, CPUs, RealMemory, ….
fn node_facts() -> BTreeMap<String, String> {
    let text = run_text(Command::new(program("slurmd").unwrap()).arg("-C")).expect("slurmd -C");
    text.lines()
        .next()
        .unwrap()
        .split_whitespace()
        .filter_map(|w| w.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// Two TCP ports no one listens on now (both held while they are chosen,
/// so that they differ).
fn free_ports() -> [String; 2] {
    let bind = || std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let listeners = [bind(), bind()];
    listeners.map(|l| l.local_addr().unwrap().port().to_string())
}

/// Runs `scripts/slurm/<script>` in `dir` against the cluster with
/// `BUNKERLAB` and the other variables in `env`; the job id it prints.
fn submit(
    cluster: &Cluster,
    dir: &Path,
    env: &[(&str, &str)],
    script: &str,
    args: &[&str],
) -> String {
    let mut command = cluster.command("bash");
    command
        .arg(repo(&format!("scripts/slurm/{script}")))
        .args(args)
        .current_dir(dir)
        .env("BUNKERLAB", env!("CARGO_BIN_EXE_bunkerlab"))
        // One CPU a task: the node's two run two tasks at once.
        .env("CPUS", "1");
    for (name, value) in env {
        command.env(name, value);
    }
    let out = command.output().unwrap();
    assert!(
        out.status.success(),
        "{script} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let id = String::from_utf8_lossy(&out.stdout).trim().to_string();
    assert!(
        id.parse::<u64>().is_ok(),
        "{script} printed `{id}`, not a job id"
    );
    id
}

/// Every job and task completed with exit code 0, or the jobs' logs.
fn all_completed(jobs: &BTreeMap<String, (String, String)>, logs: &[&Path]) {
    let failed: Vec<_> = jobs
        .iter()
        .filter(|(_, (state, exit))| state != "COMPLETED" || exit != "0:0")
        .collect();
    if failed.is_empty() {
        return;
    }
    let mut text = String::new();
    for folder in logs {
        for entry in std::fs::read_dir(folder).into_iter().flatten() {
            let path = entry.unwrap().path();
            let content = std::fs::read_to_string(&path).unwrap_or_default();
            text += &format!("--- {}\n{content}\n", path.display());
        }
    }
    panic!("jobs failed: {failed:?}\n{text}");
}

/// Every report file of a sweep folder (its files but the store), by name.
fn report_files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && !p.to_string_lossy().contains("results.sqlite"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect()
}

/// The store and every report file in `dir` are the one-process run's.
fn same_study(here: &Path, dir: &str) {
    let (rows, want_rows) = (dump(&here.join(dir)), dump(&here.join("full")));
    if rows != want_rows {
        // The first row that differs: whole stores are megabytes of text.
        let at = rows.iter().zip(&want_rows).position(|(a, b)| a != b);
        let row = |rows: &[String]| at.map(|i| rows[i].chars().take(300).collect::<String>());
        panic!(
            "{dir}: the store differs from full's: {} rows against {}; first difference at row {at:?}:\n{:?}\n{:?}",
            rows.len(),
            want_rows.len(),
            row(&rows),
            row(&want_rows)
        );
    }
    let (got, want) = (
        report_files(&here.join(dir)),
        report_files(&here.join("full")),
    );
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>(),
        "{dir}: the report's files"
    );
    for (name, bytes) in &want {
        assert!(&got[name] == bytes, "{dir}/{name} differs from full/{name}");
    }
}

/// A seed's JSON without its wall time, the one field two runs differ in.
fn seed_meta(path: &Path) -> serde_json::Value {
    let mut meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let wall = meta.as_object_mut().unwrap().remove("wall_time_s");
    assert!(wall.is_some(), "{} records no wall time", path.display());
    meta
}

#[test]
fn slurm_arrays_give_the_one_process_study_and_recover_a_cancelled_shard() {
    if let Some(why) = slurm_unavailable() {
        eprintln!("skipped: {why}; .ci/run installs slurm-wlm and munge");
        return;
    }
    let study = study_dir(7);
    let here = study.path();
    // The reference: one process trains the seeds, fits the collision
    // models and runs the whole grid.
    ok(bunkerlab_in(
        here,
        &[
            "sweep",
            "small.toml",
            "--out",
            "full",
            "--models",
            "one-process",
            "--train-missing",
        ],
    ));
    let start = Instant::now();
    let mut cluster = Cluster::start();
    let up = start.elapsed();
    the_chain_of_arrays_gives_the_one_process_study(&mut cluster, here);
    a_cancelled_shard_leaves_an_incomplete_store_until_it_is_rerun(&mut cluster, here);
    drop(cluster);
    eprintln!(
        "slurm: cluster up in {:.1} s, both checks and shutdown in {:.1} s",
        up.as_secs_f64(),
        start.elapsed().as_secs_f64()
    );
}

/// collision.sh, train.sh (2 layouts × 2 seeds, one seed a task, one seed
/// there already) and sweep.sh (3 shards, waiting for both) submitted at
/// once.
fn the_chain_of_arrays_gives_the_one_process_study(cluster: &mut Cluster, here: &Path) {
    // A seed the models folder holds already: its task trains nothing, and
    // the gather checks it with the others.
    let present = here.join("models/2b1p/ppo-cl");
    std::fs::create_dir_all(&present).unwrap();
    for suffix in [".safetensors", ".json", ".log.csv.gz", ".curve.svg"] {
        let name = format!("seed1{suffix}");
        std::fs::copy(
            here.join("one-process/2b1p/ppo-cl").join(&name),
            present.join(&name),
        )
        .unwrap();
    }
    let models = submit(
        cluster,
        here,
        &[],
        "collision.sh",
        &["small.toml", "models"],
    );
    let seeds = submit(
        cluster,
        here,
        &[("AGENTS", "ppo-cl")],
        "train.sh",
        &["small.toml", "models", "2", "1"],
    );
    let after = format!("{models}:{seeds}");
    let merge = submit(
        cluster,
        here,
        &[("AFTER", &after)],
        "sweep.sh",
        &["small.toml", "cluster", "3"],
    );
    let arrays = [cluster.dependency(&seeds), cluster.dependency(&merge)];
    let mut jobs = cluster.wait_for(&merge);
    for job in [&models, &seeds, &arrays[0], &arrays[1]] {
        jobs.extend(cluster.wait_for(job));
    }
    let logs = [
        here.join("data/logs"),
        here.join("models-tasks/logs"),
        here.join("cluster/logs"),
    ];
    all_completed(
        &jobs,
        &logs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
    );
    // 2 collision tasks, 4 training tasks and the gather, 3 shards and the merge.
    assert_eq!(jobs.len(), 2 + 4 + 1 + 3 + 1, "{jobs:?}");

    // Each training task trained its one seed into its own folder, but
    // the one whose seed was there.
    let mut trained = Vec::new();
    for task in 0..4 {
        for layout in ["2b1p", "3b1p"] {
            for seed in 0..2 {
                let meta = format!("models-tasks/task-{task}/{layout}/ppo-cl/seed{seed}.json");
                if here.join(&meta).exists() {
                    trained.push(meta);
                }
            }
        }
    }
    assert_eq!(
        trained,
        [0, 2, 3].map(|task| format!(
            "models-tasks/task-{task}/{}/ppo-cl/seed{}.json",
            ["2b1p", "3b1p"][task / 2],
            task % 2
        ))
    );
    // The gathered seeds are the seeds of one process, to the byte.
    for layout in ["2b1p", "3b1p"] {
        for seed in 0..2 {
            let file = |root: &str, suffix: &str| {
                here.join(format!("{root}/{layout}/ppo-cl/seed{seed}{suffix}"))
            };
            for suffix in [".safetensors", ".log.csv.gz", ".curve.svg"] {
                assert!(
                    std::fs::read(file("models", suffix)).unwrap()
                        == std::fs::read(file("one-process", suffix)).unwrap(),
                    "{layout} seed {seed}: {suffix} differs"
                );
            }
            let meta = seed_meta(&file("models", ".json"));
            assert_eq!(meta, seed_meta(&file("one-process", ".json")));
            assert_eq!(meta["weights_sha256"].as_str().unwrap().len(), 64);
            assert!(meta["facility"].is_object(), "{meta}");
        }
        let model = format!("cm-{layout}.json");
        assert!(
            std::fs::read(here.join("models").join(&model)).unwrap()
                == std::fs::read(here.join("one-process").join(&model)).unwrap(),
            "{model} differs"
        );
    }
    same_study(here, "cluster");
}

/// Shard 1 of three sleeps and is cancelled: the array fails, the merge
/// never runs, the shards there merge into a store that is incomplete and
/// that `report` refuses; `TASKS=1` reruns the shard and merges again.
fn a_cancelled_shard_leaves_an_incomplete_store_until_it_is_rerun(
    cluster: &mut Cluster,
    here: &Path,
) {
    let slow = here.join("slow-bunkerlab");
    std::fs::write(
        &slow,
        format!(
            "#!/bin/sh\n# Shard 1 waits, as on a slow node, until it is cancelled.\nif [ \"$SLURM_ARRAY_TASK_ID\" = 1 ]; then sleep 300; fi\nexec {} \"$@\"\n",
            env!("CARGO_BIN_EXE_bunkerlab")
        ),
    )
    .unwrap();
    std::fs::set_permissions(&slow, std::fs::Permissions::from_mode(0o755)).unwrap();
    let slow = slow.display().to_string();
    let merge = submit(
        cluster,
        here,
        &[("BUNKERLAB", &slow)],
        "sweep.sh",
        &["small.toml", "faulty", "3"],
    );
    let array = cluster.dependency(&merge);
    cluster.wait_until("shard 1 alone runs", Duration::from_secs(120), |c| {
        run_text(
            c.command("squeue")
                .args(["-h", "-o", "%i %T", "-j", &array]),
        )
        .is_some_and(|text| text == format!("{array}_1 RUNNING"))
    });
    ok(cluster
        .command("scancel")
        .arg(format!("{array}_1"))
        .output()
        .unwrap());
    let shards = cluster.wait_for(&array);
    let states: Vec<&str> = shards.values().map(|(state, _)| state.as_str()).collect();
    assert_eq!(
        states,
        ["COMPLETED", "CANCELLED", "COMPLETED"],
        "{shards:?}"
    );
    let merged = cluster.wait_for(&merge);
    assert_eq!(
        merged[&merge].0, "CANCELLED",
        "afterok never holds: {merged:?}"
    );
    assert!(!store_path(&here.join("faulty")).exists());

    // The cancelled shard wrote nothing; the others merge into a store
    // that says it is incomplete.
    let mut left: Vec<String> = std::fs::read_dir(here.join("faulty/shards"))
        .unwrap()
        .map(|e| format!("faulty/shards/{}", e.unwrap().file_name().to_string_lossy()))
        .collect();
    left.sort();
    assert_eq!(left, ["faulty/shards/shard-0", "faulty/shards/shard-2"]);
    let mut args = vec!["merge", "faulty"];
    args.extend(left.iter().map(String::as_str));
    let log = ok(bunkerlab_in(here, &args));
    assert!(
        log.contains("warning: faulty/results.sqlite: incomplete"),
        "{log}"
    );
    partial_report_is_refused(here, "faulty");

    let merge = submit(
        cluster,
        here,
        &[("TASKS", "1")],
        "sweep.sh",
        &["small.toml", "faulty", "3"],
    );
    let array = cluster.dependency(&merge);
    let mut jobs = cluster.wait_for(&merge);
    jobs.extend(cluster.wait_for(&array));
    all_completed(&jobs, &[&here.join("faulty/logs")]);
    assert_eq!(jobs.len(), 2, "{jobs:?}");
    same_study(here, "faulty");
}
