//! The controller on a robot over real DDS on loopback: `palpate simhw` and
//! `palpate run --robot` as two processes (lockstep reproducibility and a bit-identical
//! replay, every injected fault held by the guard, the robot's own watchdog when the bridge
//! dies), a foreign DDS implementation (Cyclone DDS from Python) as the robot, the hardware
//! boundary in process, and bad robot files refused before anything is commanded.
//!
//! Every test uses its own ROS 2 domain (derived from the process id, so concurrent test runs
//! do not meet) and the loopback interface only; the robot tests run one at a time.
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use palpate::log::{read_all_steps, StepFrame};
use palpate::replay::{replay_file, ReplayOptions};
use palpate::robot::{run_robot, Robot, RobotRunRequest, SimRobot, BUILTIN_ALLEGRO_KUKA};
use palpate::scenario::{run, setup, start_sim, Method, RunConfig, RunRequest, Scenario, Watch};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// One robot test at a time: each runs two real-time processes.
static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|p| p.into_inner())
}

/// A ROS 2 domain of this test process (`offset` < 5), away from the default 0.
fn domain(offset: u32) -> String {
    (20 + (std::process::id() % 40) * 5 + offset).to_string()
}

fn palpate() -> Command {
    Command::new(env!("CARGO_BIN_EXE_palpate"))
}

/// Waits for a child, killing it after `limit`.
fn wait(mut child: Child, limit: Duration, what: &str) -> Output {
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().expect("output");
            panic!(
                "{what} did not end within {limit:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn ok(out: &Output, what: &str) -> String {
    assert!(
        out.status.success(),
        "{what} failed: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn simhw(dom: &str, extra: &[&str]) -> Child {
    palpate()
        .args(["simhw", "--loopback", "--domain-id", dom, "--json"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start simhw")
}

fn bridge(dom: &str, out: &Path, extra: &[&str]) -> Child {
    palpate()
        .args([
            "run",
            "exp1",
            "--loopback",
            "--domain-id",
            dom,
            "--quiet",
            "--json",
        ])
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the bridge")
}

/// A lock-stepped run of `secs` seconds: (simhw report, bridge log).
fn lockstep_run(dir: &Path, dom: &str, name: &str, secs: &str) -> (serde_json::Value, PathBuf) {
    let log = dir.join(format!("{name}.mcap"));
    let sim = simhw(dom, &["--lockstep", "--duration", secs]);
    let br = bridge(
        dom,
        &log,
        &[
            "--robot",
            BUILTIN_ALLEGRO_KUKA,
            "--lockstep",
            "--duration",
            secs,
        ],
    );
    ok(&wait(br, Duration::from_secs(120), "bridge"), "bridge");
    let report = ok(&wait(sim, Duration::from_secs(60), "simhw"), "simhw");
    (serde_json::from_str(&report).expect("simhw report"), log)
}

fn mean_force(steps: &[StepFrame]) -> f64 {
    let (sum, n) = steps
        .iter()
        .flat_map(|s| s.contacts.iter())
        .fold((0.0, 0usize), |(s, n), c| (s + c.force, n + 1));
    sum / n.max(1) as f64
}

#[test]
fn lockstep_runs_are_reproducible_and_replay_bit_for_bit() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let dom = domain(0);
    let (report, a) = lockstep_run(dir.path(), &dom, "a", "1.5");
    assert_eq!(report["ended"], "duration reached");
    assert_eq!(report["non_finite_values"], 0);
    let (_, b) = lockstep_run(dir.path(), &dom, "b", "1.5");
    let (ha, sa, da) = read_all_steps(&a).unwrap();
    let (_, sb, _) = read_all_steps(&b).unwrap();
    assert!(da.is_none());
    assert_eq!(ha.scenario, "hardware");
    assert_eq!(sa.len(), 1500);
    assert_eq!(sa.len(), sb.len());
    for (x, y) in sa.iter().zip(&sb) {
        assert_eq!(x.t.to_bits(), y.t.to_bits());
        let same = x
            .tau
            .iter()
            .zip(&y.tau)
            .all(|(p, q)| p.to_bits() == q.to_bits());
        assert!(same, "step {}: the two lock-stepped runs differ", x.step);
        let g = x
            .guard
            .as_ref()
            .expect("a robot run records the guard every step");
        assert_eq!(g.sensor_age, 0.0);
    }
    // The first cycles are gated, then the controller's torque goes out.
    assert_eq!(sa[0].guard.as_ref().unwrap().state, "starting");
    assert_eq!(sa.last().unwrap().guard.as_ref().unwrap().state, "running");
    // Contacts happen, at forces like the in-process run's.
    let inproc = dir.path().join("inproc.mcap");
    let req = RunRequest {
        scenario: Scenario::Exp1,
        seed: 0,
        duration: 1.5,
        hand: palpate::model::HandKind::Allegro,
        object: None,
        method: Method::Active,
        config: RunConfig::preset("exp1"),
        out: inproc.clone(),
        progress: false,
    };
    run(&req).unwrap();
    let (_, si, _) = read_all_steps(&inproc).unwrap();
    let (fa, fi) = (mean_force(&sa), mean_force(&si));
    eprintln!("mean contact force: bridge {fa:.3} N, in process {fi:.3} N");
    assert!(fa > 0.1 && fi > 0.1, "no contact force: {fa} {fi}");
    assert!(
        (fa / fi - 1.0).abs() < 0.5,
        "bridge {fa} N vs in process {fi} N"
    );
    // The replay reproduces every torque the bridge sent.
    let rep = replay_file(&a, None, &[], &ReplayOptions::default()).unwrap();
    assert_eq!(rep.steps, 1500);
    assert!(rep.identical, "replay differs: {:?}", rep.torques);
}

/// The texts of a log's `foxglove.Log` messages.
fn log_messages(path: &Path) -> Vec<String> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter_map(|m| m.ok())
        .filter(|m| m.channel.topic == palpate::log::topic::LOG)
        .map(|m| {
            <palpate::log::foxglove::Log as prost::Message>::decode(&m.data[..])
                .unwrap()
                .message
        })
        .collect()
}

/// The record of what the simulated robot received.
fn record(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Every command the robot received is finite and within its device's limits (the arm's
/// received torque leaves gravity out, so it may exceed the effort by the gravity torque;
/// the hand's may not).
fn check_received(rec: &[serde_json::Value], robot: &Robot) {
    let mut n = 0;
    for line in rec.iter().filter(|l| l["event"] == "command") {
        let device = robot
            .devices
            .iter()
            .find(|d| d.spec.name == line["device"].as_str().unwrap())
            .unwrap();
        let values = line["values"].as_array().unwrap();
        assert_eq!(values.len(), device.model_index.len());
        for (v, &i) in values.iter().zip(&device.model_index) {
            let v = v.as_f64().expect("a finite number (JSON has no NaN)");
            let effort = robot.spec.joints[i].effort;
            let slack = if device.spec.gravity_compensated {
                60.0
            } else {
                1e-12
            };
            assert!(
                v.abs() <= effort + slack,
                "{} joint {i}: {v}",
                device.spec.name
            );
        }
        n += 1;
    }
    assert!(n > 100, "only {n} commands received");
}

#[test]
fn every_fault_drives_the_bridge_to_hold_with_its_reason() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let robot = Robot::load(BUILTIN_ALLEGRO_KUKA).unwrap();
    let cases = [
        ("drop", "stale_sensor"),
        ("delay", "stale_sensor"),
        ("freeze", "stale_sensor"),
        ("nan", "non_finite_state"),
    ];
    for (k, (fault, reason)) in cases.into_iter().enumerate() {
        let dom = domain(1 + (k as u32 % 2));
        let log = dir.path().join(format!("{fault}.mcap"));
        let rec = dir.path().join(format!("{fault}.jsonl"));
        let spec = format!("{fault}@0.6+0.3");
        let sim = simhw(
            &dom,
            &[
                "--duration",
                "1.2",
                "--fault",
                &spec,
                "--record",
                rec.to_str().unwrap(),
            ],
        );
        // A loaded test machine may miss many 1 ms deadlines; the deadline fault has a unit
        // test of its own.
        let br = bridge(
            &dom,
            &log,
            &[
                "--robot",
                BUILTIN_ALLEGRO_KUKA,
                "--duration",
                "1.0",
                "--set",
                "safety.max_deadline_misses=100000",
            ],
        );
        let out = wait(br, Duration::from_secs(60), "bridge");
        ok(&out, &format!("bridge under {fault}"));
        ok(&wait(sim, Duration::from_secs(60), "simhw"), "simhw");
        let (_, steps, _) = read_all_steps(&log).unwrap();
        // The first hold for the fault's reason once it started (a stale state keeps the
        // stamp of its last message, just before the start)...
        let hold = steps
            .iter()
            .find(|s| {
                s.t >= 0.59
                    && s.guard.as_ref().is_some_and(|g| {
                        g.state == "holding" && g.interventions.iter().any(|r| r == reason)
                    })
            })
            .unwrap_or_else(|| panic!("{fault}: the guard never held for {reason}"));
        assert!(hold.t <= 0.61, "{fault}: first hold at t = {}", hold.t);
        // ... within the watchdog time: the data were at most one cycle past it.
        let g = hold.guard.as_ref().unwrap();
        let watchdog = RunConfig::default().safety.stale_after;
        if reason == "stale_sensor" {
            assert!(
                g.sensor_age > watchdog && g.sensor_age <= watchdog + 0.005,
                "{fault}: held with data {} s old",
                g.sensor_age
            );
        }
        // The bridge said why on its log channel.
        let said = log_messages(&log)
            .iter()
            .any(|m| m.contains("guard: running -> holding") && m.contains(reason));
        assert!(said, "{fault}: no guard message on /log");
        // Every command that left the bridge was finite and within limits, as the robot saw.
        check_received(&record(&rec), &robot);
    }
}

/// A latched fault fails the run: with a joint-speed limit no motion can keep
/// (`safety.max_velocity` = 1e-4 rad/s), the guard latches over-velocity in the first
/// cycles of a lockstep run; the bridge runs to the end holding, prints its summary and
/// exits non-zero naming the fault.
#[test]
fn a_latched_fault_fails_the_robot_run() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let dom = domain(4);
    let log = dir.path().join("latched.mcap");
    let sim = simhw(&dom, &["--lockstep", "--duration", "0.4"]);
    let br = bridge(
        &dom,
        &log,
        &[
            "--robot",
            BUILTIN_ALLEGRO_KUKA,
            "--lockstep",
            "--duration",
            "0.3",
            "--set",
            "safety.max_velocity=0.0001",
        ],
    );
    let out = wait(br, Duration::from_secs(120), "bridge");
    let _ = wait(sim, Duration::from_secs(60), "simhw");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a latched run exited 0: {err}");
    assert!(
        err.contains("latched") && err.contains("over_velocity"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    // The summary still came out, and the log is readable to its end.
    let report: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("the JSON summary is printed");
    assert_eq!(report["robot"]["fault"][0], "over_velocity", "{report}");
    let (_, steps, _) = read_all_steps(&log).unwrap();
    assert!(!steps.is_empty());
}

#[test]
fn a_killed_bridge_trips_the_robot_watchdog() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let dom = domain(3);
    let rec = dir.path().join("kill.jsonl");
    let sim = simhw(
        &dom,
        &["--duration", "2.0", "--record", rec.to_str().unwrap()],
    );
    let mut br = bridge(
        &dom,
        &dir.path().join("killed.mcap"),
        &[
            "--robot",
            BUILTIN_ALLEGRO_KUKA,
            "--duration",
            "10",
            "--set",
            "safety.max_deadline_misses=100000",
        ],
    );
    // Let commands flow, then kill the bridge without warning.
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(20) {
        if rec.exists() && std::fs::metadata(&rec).unwrap().len() > 0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(500));
    br.kill().unwrap();
    br.wait().unwrap();
    ok(&wait(sim, Duration::from_secs(60), "simhw"), "simhw");
    let rec = record(&rec);
    for device in ["kuka", "allegro"] {
        let last_command = rec
            .iter()
            .filter(|l| l["device"] == device && l["event"] == "command")
            .map(|l| l["t"].as_f64().unwrap())
            .fold(f64::NAN, f64::max);
        let trip = rec
            .iter()
            .find(|l| {
                l["device"] == device
                    && l["event"] == "watchdog"
                    && l["t"].as_f64().unwrap() > last_command
            })
            .unwrap_or_else(|| panic!("{device}: the watchdog never tripped after the kill"));
        let t = trip["t"].as_f64().unwrap();
        // Watchdog 20 ms, plus a loaded machine's late steps.
        assert!(
            t > last_command && t - last_command <= 0.02 + 0.015,
            "{device}: last command at {last_command} s, watchdog at {t} s"
        );
    }
}

#[test]
fn a_cyclone_dds_robot_drives_the_bridge() {
    let _g = serial();
    let dir = tempfile::tempdir().unwrap();
    let dom = domain(4);
    let builtin = Robot::load(BUILTIN_ALLEGRO_KUKA).unwrap();
    let names = |k: usize| builtin.file.devices[k].joints.clone();
    let model_joints = |k: usize| builtin.file.devices[k].model_joints.clone();
    // The robot file of the peer: no gravity compensation, so what it receives is what the
    // bridge logged.
    let file = format!(
        "name = \"cyclone\"\nrate_hz = 100.0\n\
         [[device]]\nname = \"arm\"\nstate_topic = \"/peer/arm/joint_states\"\n\
         command_topic = \"/peer/arm/commands\"\ncommand_type = \"float64_multi_array\"\n\
         joints = {:?}\nmodel_joints = {:?}\nrate_hz = 100.0\n\
         [[device]]\nname = \"hand\"\nstate_topic = \"/peer/hand/joint_states\"\n\
         command_topic = \"/peer/hand/torque_cmd\"\ncommand_type = \"joint_state_effort\"\n\
         joints = {:?}\nmodel_joints = {:?}\nrate_hz = 100.0\n",
        names(0),
        model_joints(0),
        names(1),
        model_joints(1)
    );
    let robot_file = dir.path().join("cyclone.toml");
    std::fs::write(&robot_file, file).unwrap();
    // The peer holds the robot at Exp 1's start posture.
    let req = RunRequest {
        scenario: Scenario::Exp1,
        seed: 0,
        duration: 1.0,
        hand: palpate::model::HandKind::Allegro,
        object: None,
        method: Method::Active,
        config: RunConfig::preset("exp1"),
        out: PathBuf::new(),
        progress: false,
    };
    let (s, _) = setup(&req).unwrap();
    let (_, q) = start_sim(&s, &req.config, 0).unwrap();
    let steps = 30;
    let spec = serde_json::json!({
        "steps": steps,
        "period_ns": 10_000_000,
        "arm": {"state": "/peer/arm/joint_states", "command": "/peer/arm/commands",
                "joints": names(0), "q": &q[..7]},
        "hand": {"state": "/peer/hand/joint_states", "command": "/peer/hand/torque_cmd",
                 "joints": names(1), "q": &q[7..]},
    });
    let spec_path = dir.path().join("spec.json");
    std::fs::write(&spec_path, spec.to_string()).unwrap();
    let got_path = dir.path().join("received.json");
    let log = dir.path().join("cyclone.mcap");
    // Load Cyclone DDS's Python package once before the bridge starts its 10 s wait for the
    // peer's first states: on a fresh venv the first import (bytecode compilation, the C
    // library) can take most of that, and the peer then starts too late.
    let warm = Command::new(Path::new(ROOT).join(".venv/bin/python"))
        .args([
            "-c",
            "import cyclonedds.core, cyclonedds.domain, cyclonedds.idl.types, cyclonedds.pub, cyclonedds.sub, cyclonedds.topic, cyclonedds.util",
        ])
        .output()
        .expect("start the venv's Python (scripts/setup-python.sh makes it)");
    assert!(
        warm.status.success(),
        "importing cyclonedds: {}",
        String::from_utf8_lossy(&warm.stderr)
    );
    let br = bridge(
        &dom,
        &log,
        &[
            "--robot",
            robot_file.to_str().unwrap(),
            "--lockstep",
            "--duration",
            "0.3",
        ],
    );
    let peer = Command::new(Path::new(ROOT).join(".venv/bin/python"))
        .arg(Path::new(ROOT).join("tests/fixtures/dds_peer.py"))
        .arg(&dom)
        .arg(&spec_path)
        .arg(&got_path)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the Cyclone DDS peer (scripts/setup-python.sh installs it)");
    ok(
        &wait(peer, Duration::from_secs(90), "peer"),
        "Cyclone DDS peer",
    );
    ok(&wait(br, Duration::from_secs(90), "bridge"), "bridge");
    let got: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&got_path).unwrap()).unwrap();
    let (_, logged, _) = read_all_steps(&log).unwrap();
    assert_eq!(logged.len(), steps);
    let arm = got["arm"].as_array().unwrap();
    let hand = got["hand"].as_array().unwrap();
    assert_eq!(arm.len(), steps);
    for (k, step) in logged.iter().enumerate() {
        let a: Vec<f64> = arm[k]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(a, step.tau[..7], "arm command of step {k}");
        let h = &hand[k];
        assert_eq!(h["stamp_ns"], k as u64 * 10_000_000, "hand command stamp");
        let hn: Vec<String> = serde_json::from_value(h["name"].clone()).unwrap();
        assert_eq!(hn, names(1), "hand command names and order");
        let he: Vec<f64> = serde_json::from_value(h["effort"].clone()).unwrap();
        assert_eq!(he, step.tau[7..], "hand command of step {k}");
    }
    // The logged positions are the peer's, in the model's order.
    let want = q[3] + 0.01 * (5.0 / 20.0);
    assert_eq!(logged[5].q[3], want);
}

#[test]
fn the_hardware_boundary_in_process_matches_the_simulated_run() {
    // The robot loop on the in-process world (kinematics from palpate's model at each
    // measured state) sends the same torques as the simulation's own run loop.
    let dir = tempfile::tempdir().unwrap();
    let robot = Robot::load(BUILTIN_ALLEGRO_KUKA).unwrap();
    let config = RunConfig::preset("exp1");
    let req = RunRequest {
        scenario: Scenario::Exp1,
        seed: 3,
        duration: 0.5,
        hand: palpate::model::HandKind::Allegro,
        object: None,
        method: Method::Active,
        config: config.clone(),
        out: dir.path().join("sim.mcap"),
        progress: false,
    };
    run(&req).unwrap();
    let (s, _) = setup(&req).unwrap();
    let (sim, _) = start_sim(&s, &config, 3).unwrap();
    let mut hw = SimRobot::new(sim);
    let rreq = RobotRunRequest {
        scenario: Scenario::Exp1,
        seed: 3,
        duration: 0.5,
        object: None,
        config,
        out: dir.path().join("boundary.mcap"),
        progress: false,
        robot,
    };
    let result = run_robot(&rreq, &mut hw, &Watch::default()).unwrap();
    assert_eq!(result.steps, 500);
    let (_, a, _) = read_all_steps(dir.path().join("sim.mcap")).unwrap();
    let (_, b, _) = read_all_steps(dir.path().join("boundary.mcap")).unwrap();
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        let same = x
            .tau
            .iter()
            .zip(&y.tau)
            .all(|(p, q)| p.to_bits() == q.to_bits());
        assert!(
            same,
            "step {}: the boundary changed the torque: {:?} {:?} vs {:?} {:?}",
            x.step, x.tau, x.guard, y.tau, y.guard
        );
        assert_eq!(x.contacts.len(), y.contacts.len());
    }
}

#[test]
fn bad_robot_files_fail_before_anything_is_commanded() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = palpate::robot::RobotFile::allegro_kuka();
    f.devices[0].model_joints[2] = "elbow_of_nobody".into();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, f.to_toml()).unwrap();
    for (robot, want) in [
        (
            bad.to_str().unwrap(),
            "model_joints not in the allegro model: elbow_of_nobody",
        ),
        ("builtin:nope", "unknown built-in robot `nope`"),
        ("/no/such/robot.toml", "/no/such/robot.toml"),
    ] {
        let out = palpate()
            .args(["run", "exp1", "--robot", robot, "--out"])
            .arg(dir.path().join("x.mcap"))
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want), "{robot}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(!dir.path().join("x.mcap").exists(), "nothing written");
    }
    let out = palpate()
        .args(["simhw", "--fault", "melt@1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown kind"));
}
