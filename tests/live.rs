//! Live view end to end: `palpate run --live` watched by an independent Foxglove WebSocket
//! client (`tests/fixtures/live_client.py`, Python `websockets` from the project's `.venv`),
//! whose received bytes must be the log's; a stuck client that must not change the log; and
//! the bad-input errors. Servers listen on loopback, on ports the OS picks.
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::thread::JoinHandle;

use serde_json::Value as Json;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn python() -> PathBuf {
    let python = Path::new(ROOT).join(".venv/bin/python");
    assert!(
        python.exists(),
        "{} is missing: run scripts/setup-python.sh first (`make test` does)",
        python.display()
    );
    python
}

/// `palpate ARGS` with stdout piped; returns the child, the URL of its `live:` line and
/// the rest of its standard output once it ends.
fn start_live(args: &[&str]) -> (Child, String, JoinHandle<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("palpate starts");
    let stdout = child.stdout.take().unwrap();
    let mut lines = BufReader::new(stdout).lines();
    let first = lines.next().expect("a first line").expect("stdout is text");
    let url = first
        .strip_prefix("live: ")
        .unwrap_or_else(|| panic!("expected a `live:` line, got {first:?}"))
        .to_string();
    // Drained as it comes, so the child never blocks on a full pipe.
    let rest =
        std::thread::spawn(move || lines.map_while(Result::ok).collect::<Vec<_>>().join("\n"));
    (child, url, rest)
}

/// [`start_live`] when only the URL matters.
fn start_live_run(args: &[&str]) -> (Child, String) {
    let (child, url, _rest) = start_live(args);
    (child, url)
}

fn client(url: &str, out: &Path, topics: &[&str], mode: &str, timeout: f64) -> Child {
    Command::new(python())
        .arg(Path::new(ROOT).join("tests/fixtures/live_client.py"))
        .arg(url)
        .arg(out)
        .arg("--topics")
        .arg(topics.join(","))
        .arg("--mode")
        .arg(mode)
        .arg("--timeout")
        .arg(timeout.to_string())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the client starts")
}

fn finished(child: Child, what: &str) -> Output {
    let out = child.wait_with_output().expect("wait");
    assert!(
        out.status.success(),
        "{what} failed: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    out
}

/// The client's record: (topic, log time, payload) in arrival order.
fn received(path: &Path) -> Vec<(String, u64, Vec<u8>)> {
    let b = std::fs::read(path).unwrap();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let n = u16::from_le_bytes([b[i], b[i + 1]]) as usize;
        i += 2;
        let topic = String::from_utf8(b[i..i + n].to_vec()).unwrap();
        i += n;
        let t = u64::from_le_bytes(b[i..i + 8].try_into().unwrap());
        let len = u32::from_le_bytes(b[i + 8..i + 12].try_into().unwrap()) as usize;
        i += 12;
        out.push((topic, t, b[i..i + len].to_vec()));
        i += len;
    }
    out
}

/// Every message of an MCAP file: (topic, log time, payload), in file order.
fn log_messages(path: &Path) -> Vec<(String, u64, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.channel.topic.clone(), m.log_time, m.data.into_owned())
        })
        .collect()
}

#[test]
fn an_independent_client_receives_the_logs_bytes_while_the_run_goes() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("live.mcap");
    let recv = dir.path().join("received.bin");
    // Paced, so every step is streamed; the run waits for the client's subscription.
    let (run, url) = start_live_run(&[
        "run",
        "exp1",
        "--duration",
        "3",
        "--seed",
        "0",
        "--quiet",
        "--live",
        "--live-port",
        "0",
        "--live-wait",
        "60",
        "--pace",
        "2",
        "--out",
        log.to_str().unwrap(),
    ]);
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    let topics = [
        "/palpate/step",
        "/palpate/stats",
        "/tf",
        "/tactile/contacts",
        "/log",
    ];
    let c = client(&url, &recv, &topics, "read", 120.0);
    finished(run, "palpate run --live");
    let c = finished(c, "the live client");
    let summary: Json = serde_json::from_slice(&c.stdout).unwrap();
    eprintln!("client summary: {summary}");
    assert!(
        summary["server_name"]
            .as_str()
            .is_some_and(|n| n.starts_with("palpate")),
        "{summary}"
    );
    let advertised: Vec<&str> = summary["advertised"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(Json::as_str)
        .collect();
    for t in topics
        .iter()
        .chain(&["/scene", "/tactile/cloud", "/palpate/header"])
    {
        assert!(advertised.contains(t), "{t} not advertised: {advertised:?}");
    }

    let got = received(&recv);
    let file = log_messages(&log);
    let in_file: BTreeMap<(&str, u64), &[u8]> = file
        .iter()
        .map(|(t, ns, d)| ((t.as_str(), *ns), d.as_slice()))
        .collect();
    let file_steps = file.iter().filter(|m| m.0 == "/palpate/step").count();
    let mut per_topic: BTreeMap<&str, Vec<u64>> = BTreeMap::new();
    for (topic, t, data) in &got {
        per_topic.entry(topic).or_default().push(*t);
        if topic == "/palpate/step" || topic == "/palpate/stats" {
            let logged = in_file
                .get(&(topic.as_str(), *t))
                .unwrap_or_else(|| panic!("{topic} at {t} ns is not in the log"));
            assert_eq!(*logged, data.as_slice(), "{topic} at {t} ns differs");
        }
    }
    // A paced run streams every step (the run waited for the subscription); a client that
    // falls behind by more than the server's backlog may lose a few on a loaded machine,
    // while an unpaced stream would carry about 150 of these 3000.
    let steps = per_topic.get("/palpate/step").map_or(0, Vec::len);
    assert_eq!(file_steps, 3000);
    assert!(
        steps * 10 >= file_steps * 9,
        "{steps} of {file_steps} steps streamed"
    );
    assert!(
        per_topic.get("/tf").map_or(0, Vec::len) >= 50,
        "{per_topic:?}"
    );
    assert!(
        per_topic.get("/tactile/contacts").map_or(0, Vec::len) >= 1,
        "no contact arrows: {:?}",
        per_topic.keys()
    );
    assert!(
        per_topic.get("/log").map_or(0, Vec::len) >= 1,
        "no log line"
    );
    for (topic, times) in &per_topic {
        assert!(
            times.windows(2).all(|w| w[0] <= w[1]),
            "{topic}: timestamps decrease"
        );
    }
}

#[test]
fn a_stuck_client_does_not_change_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("plain.mcap");
    let watched = dir.path().join("watched.mcap");
    let args = |out: &Path| {
        vec![
            "run".to_string(),
            "exp1".into(),
            "--duration".into(),
            "1.5".into(),
            "--seed".into(),
            "3".into(),
            "--quiet".into(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ]
    };
    let out = Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args(args(&plain))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // At real time every message goes to the client, which never reads: its socket and
    // the server's queue overflow within the run.
    let mut a = args(&watched);
    a.extend(
        [
            "--live",
            "--live-port",
            "0",
            "--live-wait",
            "60",
            "--realtime",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let (run, url) = start_live_run(&a);
    let recv = dir.path().join("stuck.bin");
    let c = client(
        &url,
        &recv,
        &["/palpate/step", "/palpate/stats", "/tf", "/tactile/cloud"],
        "stuck",
        8.0,
    );
    finished(run, "palpate run --live with a stuck client");
    finished(c, "the stuck client");

    let strip = |m: Vec<(String, u64, Vec<u8>)>| -> Vec<(String, u64, Vec<u8>)> {
        m.into_iter()
            .filter(|(t, _, _)| t != "/palpate/footer")
            .collect()
    };
    let a = strip(log_messages(&plain));
    let b = strip(log_messages(&watched));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((&x.0, x.1), (&y.0, y.1));
        assert!(x.2 == y.2, "{} at {} ns differs", x.0, x.1);
    }
}

#[test]
fn a_port_in_use_and_a_bad_address_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let out = dir.path().join("x.mcap");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "run",
            "exp1",
            "--duration",
            "0.01",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        Command::new(env!("CARGO_BIN_EXE_palpate"))
            .args(&args)
            .output()
            .unwrap()
    };
    let o = run(&["--live", "--live-port", &port]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains(&format!("127.0.0.1:{port}")), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");

    let o = run(&["--live", "--live-bind", "not-an-address"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("not-an-address"), "{err}");

    // The live flags need --live; a pace must be positive.
    assert!(!run(&["--live-port", "0"]).status.success());
    let o = run(&["--pace", "0"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--pace"));
}

#[test]
fn a_live_replay_streams_both_torque_streams() {
    let dir = tempfile::tempdir().unwrap();
    let recv = dir.path().join("replay.bin");
    let golden = Path::new(ROOT).join("data/golden/exp1.mcap");
    let (mut child, url, rest) = start_live(&[
        "replay",
        golden.to_str().unwrap(),
        "--quiet",
        "--check",
        "--live",
        "--live-port",
        "0",
        "--live-wait",
        "60",
        "--pace",
        "4",
    ]);
    let c = client(
        &url,
        &recv,
        &["/palpate/replay", "/palpate/step"],
        "read",
        120.0,
    );
    let status = child.wait().unwrap();
    let report = rest.join().unwrap();
    assert!(status.success(), "{report}");
    assert!(report.contains("bit-identical"), "{report}");
    finished(c, "the live client");
    let got = received(&recv);
    let logged_steps = log_messages(&golden)
        .iter()
        .filter(|m| m.0 == "/palpate/step")
        .count();
    let replay: Vec<palpate::log::ReplayFrame> = got
        .iter()
        .filter(|m| m.0 == "/palpate/replay")
        .map(|m| palpate::log::proto::decode_replay(&m.2).unwrap())
        .collect();
    // Paced: every replayed step is streamed (a few may be lost on a loaded machine).
    assert!(
        replay.len() * 10 >= logged_steps * 9,
        "{} of {logged_steps}",
        replay.len()
    );
    // The golden replays bit for bit: every difference is zero.
    assert!(replay.iter().all(|r| r.tau_diff.iter().all(|&d| d == 0.0)));
    let steps = got.iter().filter(|m| m.0 == "/palpate/step").count();
    assert!(steps * 10 >= logged_steps * 9, "{steps} of {logged_steps}");
}
