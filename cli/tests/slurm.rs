//! The bake on a real scheduler: a one-node Slurm cluster started by the test (munged,
//! slurmctld and slurmd on local ports, their files in a scratch folder), an array job of
//! three shards, then the merge as a job that depends on it; the merged portrait is byte
//! for byte the unsharded bake's. Skips without Slurm; fails then under
//! QUAVER_REQUIRE_TOOLS (.ci/run installs slurmctld, slurmd, slurm-client and munge).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A daemon or a tool, looked up on PATH and in the sbin folders Debian puts them in.
fn tool(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path).chain(["/usr/sbin", "/usr/local/sbin", "/sbin"].map(PathBuf::from)).map(|d| d.join(name)).find(|p| p.is_file())
}

/// The cluster's daemons, stopped when the test ends however it ends.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    daemons: Vec<Child>,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for d in &mut self.daemons {
            let _ = d.kill();
            let _ = d.wait();
        }
    }
}

impl Cluster {
    /// munged, slurmctld and slurmd in `dir` (short: munge's socket path has a limit),
    /// on ports no other test uses, with one node of this machine's cores.
    fn start(dir: &Path, tools: &Tools) -> Cluster {
        let _ = std::fs::remove_dir_all(dir);
        for sub in ["state", "spool"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        let key = dir.join("munge.key");
        let made = Command::new(&tools.mungekey).arg("-c").arg("-k").arg(&key).status().unwrap();
        assert!(made.success(), "mungekey could not write {}", key.display());
        let socket = dir.join("munge.sock");
        let mut cluster = Cluster { dir: dir.to_path_buf(), conf: dir.join("slurm.conf"), daemons: Vec::new() };
        cluster.spawn(
            Command::new(&tools.munged)
                .args(["--foreground", "--force", "-S"])
                .arg(&socket)
                .arg("--key-file")
                .arg(&key)
                .arg("--pid-file")
                .arg(dir.join("munged.pid"))
                .arg("--log-file")
                .arg(dir.join("munged.log"))
                .arg("--seed-file")
                .arg(dir.join("munge.seed")),
        );
        wait_for(|| socket.exists(), "munged's socket");
        let port = 20_000 + 2 * (std::process::id() % 10_000);
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let d = dir.display();
        let conf = format!(
            "ClusterName=quaver\nSlurmctldHost=localhost\nAuthType=auth/munge\nAuthInfo=socket={d}/munge.sock\nCredType=cred/munge\n\
             SlurmctldPort={port}\nSlurmdPort={}\nStateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\n\
             SlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\nSlurmctldLogFile={d}/slurmctld.log\nSlurmdLogFile={d}/slurmd.log\n\
             ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nJobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n\
             SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nReturnToService=2\nMpiDefault=none\nSchedulerType=sched/builtin\n\
             NodeName=quaver NodeHostname=localhost CPUs={cpus} State=UNKNOWN\nPartitionName=bake Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
            port + 1
        );
        std::fs::write(&cluster.conf, conf).unwrap();
        let conf = cluster.conf.clone();
        cluster.spawn(Command::new(&tools.slurmctld).arg("-D").arg("-f").arg(&conf));
        cluster.spawn(Command::new(&tools.slurmd).arg("-D").arg("-f").arg(&conf).args(["-N", "quaver"]));
        wait_for(
            || {
                let out = Command::new(&tools.sinfo).args(["-h", "-o", "%t"]).env("SLURM_CONF", &conf).output();
                out.is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
            },
            "the node to be idle in sinfo",
        );
        cluster
    }

    fn spawn(&mut self, command: &mut Command) {
        let log = std::fs::File::create(self.dir.join(format!("daemon-{}.out", self.daemons.len()))).unwrap();
        self.daemons.push(command.stdout(log.try_clone().unwrap()).stderr(log).spawn().unwrap());
    }

    /// `sbatch` with these arguments and the job script `script`; returns its stdout.
    fn sbatch(&self, tools: &Tools, args: &[&str], script: &str) -> String {
        let path = self.dir.join(format!("job-{}.sh", args.len() + script.len()));
        std::fs::write(&path, format!("#!/bin/sh\nset -e\n{script}\n")).unwrap();
        let out = Command::new(&tools.sbatch).args(args).arg(&path).env("SLURM_CONF", &self.conf).stdin(Stdio::null()).output().unwrap();
        assert!(
            out.status.success(),
            "sbatch {args:?} failed:\n{}\n{}\nlogs in {}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr),
            self.dir.display()
        );
        String::from_utf8(out.stdout).unwrap()
    }
}

fn wait_for(mut ready: impl FnMut() -> bool, what: &str) {
    let start = Instant::now();
    while !ready() {
        assert!(start.elapsed() < Duration::from_secs(60), "no {what} after 60 s");
        std::thread::sleep(Duration::from_millis(200));
    }
}

struct Tools {
    munged: PathBuf,
    mungekey: PathBuf,
    slurmctld: PathBuf,
    slurmd: PathBuf,
    sbatch: PathBuf,
    sinfo: PathBuf,
}

fn tools() -> Option<Tools> {
    Some(Tools {
        munged: tool("munged")?,
        mungekey: tool("mungekey")?,
        slurmctld: tool("slurmctld")?,
        slurmd: tool("slurmd")?,
        sbatch: tool("sbatch")?,
        sinfo: tool("sinfo")?,
    })
}

/// The tiny beam of the pipeline tests with six walks, so three shards hold more than
/// one run each.
fn scene(dir: &Path) -> PathBuf {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../bake/tests/scenes/tiny_beam.toml")).unwrap().replace("walks = 2", "walks = 6");
    let path = dir.join("beam.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn an_array_job_of_shards_and_a_merge_on_slurm_give_the_unsharded_portrait() {
    let Some(tools) = tools() else {
        assert!(std::env::var_os("QUAVER_REQUIRE_TOOLS").is_none(), "Slurm is missing (.ci/run installs slurmctld, slurmd, slurm-client and munge)");
        eprintln!("skipped: no Slurm (apt-get install slurmctld slurmd slurm-client munge)");
        return;
    };
    let cluster = Cluster::start(&std::env::temp_dir().join(format!("quaver-slurm-{}", std::process::id())), &tools);
    let work = Path::new(env!("CARGO_TARGET_TMPDIR")).join("slurm");
    let _ = std::fs::remove_dir_all(&work);
    for sub in ["whole", "farm"] {
        std::fs::create_dir_all(work.join(sub)).unwrap();
    }
    let scene = scene(&work);
    let quaver = env!("CARGO_BIN_EXE_quaver");

    let whole = work.join("whole/beam.qvp");
    let run = Command::new(quaver).arg("bake").arg(&scene).arg("-o").arg(&whole).env("QUAVER_PROGRESS", "off").output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));

    // The command lines of docs/SCENE.md: the shards as an array job, the merge after it.
    let farm = work.join("farm/beam.qvp");
    let (scene, farm) = (scene.display(), farm.display());
    let logs = cluster.dir.display();
    let array = cluster.sbatch(
        &tools,
        &["--parsable", "--array=0-2", &format!("--output={logs}/shard-%a.log")],
        &format!("{quaver} bake {scene} -o {farm} --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT"),
    );
    let array = array.trim().split(';').next().unwrap();
    cluster.sbatch(
        &tools,
        &["--wait", &format!("--dependency=afterok:{array}"), &format!("--output={logs}/merge.log")],
        &format!("{quaver} bake {scene} -o {farm}"),
    );

    for shard in 0..3 {
        let log = std::fs::read_to_string(cluster.dir.join(format!("shard-{shard}.log"))).unwrap();
        assert!(log.contains("shard sampled"), "shard {shard} did not sample:\n{log}");
    }
    let merge = std::fs::read_to_string(cluster.dir.join("merge.log")).unwrap();
    assert!(merge.contains("(0 runs simulated, "), "the merge simulated what the shards had:\n{merge}");
    let (a, b) = (std::fs::read(&whole).unwrap(), std::fs::read(work.join("farm/beam.qvp")).unwrap());
    assert!(a == b, "the portrait merged from Slurm's shards differs from the unsharded bake ({} and {} bytes)", b.len(), a.len());
    let dir = cluster.dir.clone();
    drop(cluster);
    let _ = std::fs::remove_dir_all(dir);
}
