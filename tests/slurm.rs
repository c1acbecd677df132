//! `palpate slurm experiment`: the batch scripts run under any engine that hands out an
//! index, and — against a real SLURM, a one-node cluster this test starts (munged,
//! slurmctld, slurmd from Debian's slurm-wlm, on loopback, in a temporary folder) — a
//! submitted grid's collect job writes the `results.json` of a local run of the same grid.
//!
//! Without root or without the programs the cluster test says it is skipped (on the
//! terminal, not only in the captured output); with `CI=true` it fails instead.
use std::io::Write as _;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn palpate(args: &[&str], env: &[(&str, &Path)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_palpate"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("the palpate binary runs")
}

fn ok(out: Output, what: &str) -> String {
    assert!(
        out.status.success(),
        "{what} failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `results.json` without what depends on how the grid was run: wall time and job counts.
fn comparable(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("results.json"))
        .unwrap_or_else(|e| panic!("{}: {e}", dir.join("results.json").display()));
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for k in ["wall_time_s", "jobs", "ran", "skipped"] {
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

/// The small grid of both tests: Exp 2's 4 cups × 3 controllers, one seed, 6 s each (every run touches its cup).
const GRID: [&str; 5] = ["exp2", "--seeds", "1", "--duration", "6"];

fn args<'a>(head: &[&'a str], out: &'a str, tail: &[&'a str]) -> Vec<&'a str> {
    head.iter()
        .copied()
        .chain(GRID)
        .chain(["--out-dir", out])
        .chain(tail.iter().copied())
        .collect()
}

#[test]
fn the_batch_scripts_run_under_any_engine_that_hands_out_an_index() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let text = ok(
        palpate(
            &args(
                &["slurm", "experiment"],
                o,
                &[
                    "--tasks",
                    "3",
                    "--partition",
                    "debug",
                    "--time",
                    "0:10:00",
                    "--cpus-per-task",
                    "2",
                    "--array-limit",
                    "2",
                ],
            ),
            &[],
        ),
        "palpate slurm experiment",
    );
    assert!(text.contains("12 runs of exp2 in 3 array tasks"), "{text}");
    let array = std::fs::read_to_string(out.join("slurm/array.sbatch")).unwrap();
    let collect = std::fs::read_to_string(out.join("slurm/collect.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-2%2",
        "#SBATCH --partition=debug",
        "#SBATCH --time=0:10:00",
        "#SBATCH --cpus-per-task=2",
        "--shard \"$SLURM_ARRAY_TASK_ID/3\"",
        "--jobs 2",
    ] {
        assert!(array.contains(line), "no `{line}` in\n{array}");
    }
    assert!(array.contains(&format!("--out-dir {o} ")), "{array}");
    assert!(collect.contains("--collect") && !collect.contains("--array"));
    // Another engine: the array script's task body with the index it hands out (as GNU
    // parallel or a Kubernetes Indexed Job would set it), then the collect script.
    for k in 0..3 {
        let status = Command::new("bash")
            .arg(out.join("slurm/array.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .stdout(Stdio::null())
            .status()
            .unwrap();
        assert!(status.success(), "task {k}");
    }
    let status = Command::new("bash")
        .arg(out.join("slurm/collect.sbatch"))
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let local = tmp.path().join("local");
    ok(
        palpate(
            &args(
                &["experiment"],
                local.to_str().unwrap(),
                &["--jobs", "2", "--quiet"],
            ),
            &[],
        ),
        "local run",
    );
    assert_eq!(comparable(&out), comparable(&local));
    // Bad SLURM options are named.
    for (bad, name) in [
        (["--time", "1h"], "--time"),
        (["--tasks", "0"], "--tasks"),
        (["--partition", "a b"], "--partition"),
    ] {
        let r = palpate(&args(&["slurm", "experiment"], o, &bad), &[]);
        assert!(!r.status.success());
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.starts_with("error: ") && err.contains(name), "{err}");
    }
}

/// Skips visibly, or fails on CI.
fn unavailable(why: &str) {
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("the SLURM test must run on CI (CI=true) but cannot: {why}");
    }
    // Straight to the terminal: cargo test captures the output of passing tests.
    let _ = writeln!(
        std::io::stderr(),
        "SKIPPED: slurm_job_array_merges_into_the_local_result: {why}"
    );
}

fn find(prog: &str) -> Option<PathBuf> {
    let path = std::env::var("PATH").unwrap_or_default();
    let found = path
        .split(':')
        .chain(["/usr/sbin", "/sbin", "/usr/bin"])
        .map(|d| Path::new(d).join(prog))
        .find(|p| p.is_file());
    found
}

/// Two distinct free ports on 127.0.0.1 (both held while picked, so they differ).
fn free_ports() -> (u16, u16) {
    let a = TcpListener::bind("127.0.0.1:0").unwrap();
    let b = TcpListener::bind("127.0.0.1:0").unwrap();
    (
        a.local_addr().unwrap().port(),
        b.local_addr().unwrap().port(),
    )
}

/// The daemons of a one-node cluster, stopped (killed and reaped) when dropped.
struct Cluster {
    dir: tempfile::TempDir,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for (_, child) in self.daemons.iter_mut().rev() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Cluster {
    fn log(&self, name: &str) -> String {
        let p = self.dir.path().join("log").join(name);
        let text = std::fs::read_to_string(&p).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(15)..].join("\n")
    }

    fn logs(&self) -> String {
        ["munged.log", "slurmctld.log", "slurmd.log"]
            .iter()
            .map(|n| format!("--- {n}\n{}", self.log(n)))
            .collect::<Vec<_>>()
            .join("\n")
    }

    fn tool(&self, prog: &str, args: &[&str]) -> Output {
        Command::new(find(prog).unwrap())
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .output()
            .unwrap()
    }

    fn spawn(&mut self, name: &'static str, prog: &Path, args: &[&str]) -> Result<(), String> {
        let child = Command::new(prog)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| format!("cannot start {name}: {e}"))?;
        self.daemons.push((name, child));
        Ok(())
    }

    fn wait_for(
        &mut self,
        what: &str,
        secs: u64,
        ready: impl Fn(&Self) -> bool,
    ) -> Result<(), String> {
        let end = Instant::now() + Duration::from_secs(secs);
        while Instant::now() < end {
            if ready(self) {
                return Ok(());
            }
            for (name, child) in &mut self.daemons {
                if let Ok(Some(status)) = child.try_wait() {
                    return Err(format!("{name} exited ({status}) before {what}"));
                }
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        Err(format!("no {what} after {secs} s"))
    }

    /// munged with its own key and socket, slurmctld and slurmd with their own
    /// configuration, ports, state, spool, logs and pid files, all under a temporary folder.
    fn start() -> Result<Cluster, String> {
        let uid = Command::new("id")
            .arg("-u")
            .output()
            .map_err(|e| e.to_string())?;
        if String::from_utf8_lossy(&uid.stdout).trim() != "0" {
            return Err("not root (slurmd and munged need it)".into());
        }
        let mut progs = Vec::new();
        for p in [
            "munged",
            "slurmctld",
            "slurmd",
            "sbatch",
            "scontrol",
            "sinfo",
        ] {
            progs.push(find(p).ok_or_else(|| {
                format!("{p} not found (scripts/setup-slurm.sh installs slurm-wlm and munge)")
            })?);
        }
        let host = Command::new("hostname")
            .arg("-s")
            .output()
            .map_err(|e| format!("hostname: {e}"))?;
        let host = String::from_utf8_lossy(&host.stdout).trim().to_string();
        let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
        let root = dir.path().to_path_buf();
        let d = root.as_path();
        for sub in ["state", "spool", "log", "run"] {
            std::fs::create_dir_all(d.join(sub)).map_err(|e| e.to_string())?;
        }
        let key = d.join("munge.key");
        let mut bytes = vec![0u8; 1024];
        std::fs::File::open("/dev/urandom")
            .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut bytes))
            .map_err(|e| format!("/dev/urandom: {e}"))?;
        std::fs::write(&key, bytes).map_err(|e| e.to_string())?;
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o400))
                .map_err(|e| e.to_string())?;
        }
        let p = |s: &str| d.join(s).display().to_string();
        let socket = p("run/munge.sock");
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let (ctld_port, d_port) = free_ports();
        let conf = d.join("slurm.conf");
        let text = format!(
            "ClusterName=palpatetest\n\
             SlurmctldHost={host}(127.0.0.1)\n\
             SlurmctldPort={ctld_port}\n\
             SlurmdPort={d_port}\n\
             CommunicationParameters=NoInAddrAny,NoCtldInAddrAny\n\
             SlurmUser=root\n\
             SlurmdUser=root\n\
             AuthType=auth/munge\n\
             CredType=cred/munge\n\
             AuthInfo=socket={socket}\n\
             StateSaveLocation={}\n\
             SlurmdSpoolDir={}\n\
             SlurmctldPidFile={}\n\
             SlurmdPidFile={}\n\
             SlurmctldLogFile={}\n\
             SlurmdLogFile={}\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             JobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\n\
             JobCompType=jobcomp/none\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_CPU\n\
             MpiDefault=none\n\
             ReturnToService=2\n\
             NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN\n\
             PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
            p("state"),
            p("spool"),
            p("run/slurmctld.pid"),
            p("run/slurmd.pid"),
            p("log/slurmctld.log"),
            p("log/slurmd.log"),
        );
        std::fs::write(&conf, text).map_err(|e| e.to_string())?;
        let mut c = Cluster {
            dir,
            conf,
            daemons: Vec::new(),
        };
        let conf_s = c.conf.display().to_string();
        c.spawn(
            "munged",
            &progs[0],
            &[
                "--foreground",
                "--force",
                &format!("--socket={socket}"),
                &format!("--key-file={}", key.display()),
                &format!("--log-file={}", p("log/munged.log")),
                &format!("--pid-file={}", p("run/munged.pid")),
                &format!("--seed-file={}", p("state/munged.seed")),
            ],
        )?;
        let sock = PathBuf::from(&socket);
        c.wait_for("munge socket", 20, |_| sock.exists())
            .map_err(|e| format!("{e}\n{}", c.logs()))?;
        c.spawn("slurmctld", &progs[1], &["-D", "-i", "-f", &conf_s])?;
        c.spawn("slurmd", &progs[2], &["-D", "-f", &conf_s, "-N", &host])?;
        c.wait_for("idle node", 60, |c| {
            let o = c.tool("sinfo", &["-h", "-o", "%T"]);
            String::from_utf8_lossy(&o.stdout).trim() == "idle"
        })
        .map_err(|e| format!("{e}\n{}", c.logs()))?;
        Ok(c)
    }

    /// `JobState=` of every line of `scontrol show job -o ID` (one per array task).
    fn states(&self, id: &str) -> Vec<String> {
        let o = self.tool("scontrol", &["show", "job", "-o", id]);
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter_map(|l| {
                l.split_whitespace()
                    .find_map(|w| w.strip_prefix("JobState="))
                    .map(str::to_string)
            })
            .collect()
    }

    /// Waits until job `id` (every task of it) ended; its states.
    fn wait_job(&self, id: &str, secs: u64) -> Vec<String> {
        let end = Instant::now() + Duration::from_secs(secs);
        loop {
            let s = self.states(id);
            let done = !s.is_empty()
                && s.iter().all(|x| {
                    !matches!(
                        x.as_str(),
                        "PENDING" | "RUNNING" | "CONFIGURING" | "COMPLETING"
                    )
                });
            if done || Instant::now() > end {
                return s;
            }
            std::thread::sleep(Duration::from_millis(500));
        }
    }
}

fn job_id(stdout: &str, what: &str) -> String {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix(what))
        .and_then(|rest| rest.split_whitespace().next())
        .unwrap_or_else(|| panic!("no `{what}` in {stdout}"))
        .to_string()
}

/// SLURM's output files of the jobs: (file name, contents), sorted.
fn slurm_outputs(out: &Path) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = std::fs::read_dir(out.join("slurm/logs"))
        .map(|entries| {
            entries
                .map(|e| {
                    let p = e.unwrap().path();
                    let name = p.file_name().unwrap().to_string_lossy().into_owned();
                    (name, std::fs::read_to_string(&p).unwrap_or_default())
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn slurm_output(out: &Path) -> String {
    slurm_outputs(out)
        .iter()
        .map(|(n, t)| format!("--- {n}\n{t}"))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn slurm_job_array_merges_into_the_local_result() {
    let started = Instant::now();
    let cluster = match Cluster::start() {
        Ok(c) => c,
        Err(why) => return unavailable(&why),
    };
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("slurm-out");
    let o = out.to_str().unwrap();
    let env = [("SLURM_CONF", cluster.conf.as_path())];
    let text = ok(
        palpate(
            &args(&["slurm", "experiment"], o, &["--tasks", "4", "--submit"]),
            &env,
        ),
        "palpate slurm experiment --submit",
    );
    let array = job_id(&text, "array job ");
    let collect = job_id(&text, "collect job ");
    let states = cluster.wait_job(&collect, 240);
    assert_eq!(
        states,
        ["COMPLETED"],
        "collect job {collect}\n{}\n{}",
        slurm_output(&out),
        cluster.logs()
    );
    let tasks = cluster.states(&array);
    assert_eq!(tasks.len(), 4, "{tasks:?}");
    assert!(tasks.iter().all(|s| s == "COMPLETED"), "{tasks:?}");
    let merged = comparable(&out);
    let slurm_secs = started.elapsed().as_secs_f64();

    let local = tmp.path().join("local");
    let t = Instant::now();
    ok(
        palpate(
            &args(
                &["experiment"],
                local.to_str().unwrap(),
                &["--jobs", "2", "--quiet"],
            ),
            &[],
        ),
        "local run",
    );
    let local_secs = t.elapsed().as_secs_f64();
    assert_eq!(merged, comparable(&local));
    assert_eq!(merged["groups"].as_array().unwrap().len(), 12);

    // Resubmitted, every task finds its logs up to date.
    let text = ok(
        palpate(
            &args(&["slurm", "experiment"], o, &["--tasks", "4", "--submit"]),
            &env,
        ),
        "resubmission",
    );
    let again = job_id(&text, "array job ");
    let collect = job_id(&text, "collect job ");
    assert_eq!(cluster.wait_job(&collect, 120), ["COMPLETED"]);
    let prefix = format!("palpate-exp2_{again}_");
    let reruns: Vec<(String, String)> = slurm_outputs(&out)
        .into_iter()
        .filter(|(n, _)| n.starts_with(&prefix))
        .collect();
    assert_eq!(reruns.len(), 4, "{}", slurm_output(&out));
    assert!(
        reruns.iter().all(|(_, t)| t.contains(" 0 ran, ")),
        "{reruns:?}"
    );
    let _ = writeln!(
        std::io::stderr(),
        "slurm test: cluster start and grid through SLURM {slurm_secs:.1} s, local run \
         {local_secs:.1} s, total {:.1} s",
        started.elapsed().as_secs_f64()
    );
}
