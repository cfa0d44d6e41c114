//! Lock-step over Zenoh on loopback against the in-process run of the same scenario: the traces must be equal at
//! zero tolerance (`spinal compare` semantics), with the controller split into its vestibular, cpg and reflex
//! nodes and with it combined in one node.

use std::path::{Path, PathBuf};
use std::process::Command;

use spinal_runner::{RunRecorder, Scenario, run};
use spinal_trace::compare::{Tolerance, compare};
use spinal_trace::read_trace;

const EXE: &str = env!("CARGO_BIN_EXE_spinal-zenoh-node");

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("spinal-zenoh-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The default scenario cut to `duration` seconds.
fn short_scenario(dir: &Path, duration: f64) -> PathBuf {
    let text = spinal_runner::DEFAULT_SCENARIO.replacen(
        "duration = 10.0",
        &format!("duration = {duration}"),
        1,
    );
    assert_ne!(
        text,
        spinal_runner::DEFAULT_SCENARIO,
        "the default scenario's duration line moved"
    );
    let path = dir.join("short.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn in_process(scenario: &Path, out: &Path) {
    let scenario = Scenario::load(scenario).unwrap();
    let lp = scenario.build().unwrap();
    let parameters = lp.controller.params().to_toml();
    let mut recorder = RunRecorder::create(out, &scenario, &lp.plant, &parameters).unwrap();
    let summary = run(&scenario, |p, plant| recorder.record(p, plant).unwrap()).unwrap();
    assert!(summary.stopped.is_none(), "{:?}", summary.stopped);
    recorder.finish().unwrap();
}

/// A port range of this test's own (tests of other runs may be listening too), `slot` apart per test.
fn ports(slot: u16) -> u16 {
    20000 + ((std::process::id() % 2000) as u16 * 16 + slot * 8) % 40000
}

#[test]
fn lockstep_trace_equals_in_process_exactly() {
    lockstep_equals_in_process("lockstep", 0, &[]);
}

#[test]
fn combined_controller_lockstep_trace_equals_in_process_exactly() {
    lockstep_equals_in_process("combined", 1, &["--combined"]);
}

fn lockstep_equals_in_process(name: &str, slot: u16, extra: &[&str]) {
    let dir = temp_dir(name);
    let scenario = short_scenario(&dir, 0.5);
    let reference = dir.join("run.mcap");
    let lockstep = dir.join("lockstep.mcap");
    in_process(&scenario, &reference);

    let status = Command::new(EXE)
        .args(["launch", "--robot", name, "--timeout", "60", "--port"])
        .arg(ports(slot).to_string())
        .args(extra)
        .arg("--scenario")
        .arg(&scenario)
        .arg("--out")
        .arg(&lockstep)
        .arg("--config")
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../zenoh_config/peer.json5"
        ))
        .status()
        .unwrap();
    assert!(status.success(), "spinal launch failed: {status}");

    let (a, cut_a) = read_trace(&reference).unwrap();
    let (b, cut_b) = read_trace(&lockstep).unwrap();
    assert!(!cut_a && !cut_b);
    let report = compare(&a, &b, Tolerance { abs: 0.0, rel: 0.0 }, None);
    assert!(
        report.only_in_first.is_empty() && report.only_in_second.is_empty(),
        "{report:?}"
    );
    assert!(
        report.mismatched_signals.is_empty(),
        "{:?}",
        report.mismatched_signals
    );
    assert!(!report.signals.is_empty());
    assert!(
        report.pass,
        "first divergence: {:?}",
        report.first_divergence()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A peer session of the test's own on the deployment at `port`: it connects to every node (peers do not route for
/// each other) and listens nowhere.
fn probe_session(port: u16, nodes: u16) -> zenoh::Session {
    use zenoh::Wait;
    let mut config = zenoh::Config::from_json5(spinal_zenoh::DEFAULT_PEER_CONFIG).unwrap();
    let connect: Vec<String> = (0..nodes)
        .map(|i| format!("tcp/127.0.0.1:{}", port + i))
        .collect();
    config.insert_json5("listen/endpoints", "[]").unwrap();
    config
        .insert_json5(
            "connect/endpoints",
            &serde_json::to_string(&connect).unwrap(),
        )
        .unwrap();
    zenoh::open(config).wait().unwrap()
}

#[test]
fn garbage_on_every_subscribed_key_is_dropped_and_the_trace_stays_exact() {
    use std::process::Stdio;
    use std::time::Duration;
    use zenoh::Wait;

    let dir = temp_dir("garbage");
    let scenario = short_scenario(&dir, 0.5);
    let reference = dir.join("run.mcap");
    let lockstep = dir.join("lockstep.mcap");
    in_process(&scenario, &reference);
    let port = ports(2);
    let robot = "garbage";
    let launch = Command::new(EXE)
        .args([
            "launch",
            "--robot",
            robot,
            "--timeout",
            "60",
            "--wait-for",
            "probe",
        ])
        .arg("--port")
        .arg(port.to_string())
        .arg("--scenario")
        .arg(&scenario)
        .arg("--out")
        .arg(&lockstep)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();

    let session = probe_session(port, 5);
    let (tx, rx) = std::sync::mpsc::channel();
    let _sensors = session
        .declare_subscriber(format!("spinal/{robot}/sensors"))
        .callback(move |s| {
            let _ = tx.send(s.payload().to_bytes().into_owned());
        })
        .wait()
        .unwrap();
    let _token = session
        .liveliness()
        .declare_token(format!("spinal/{robot}/alive/probe"))
        .wait()
        .unwrap();
    // Mid-run: a real sensors envelope of period 10.
    let real = loop {
        let bytes = rx.recv_timeout(Duration::from_secs(60)).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        if v["seq"] == 10 {
            break v;
        }
    };
    let mut wrong_version = real.clone();
    wrong_version["version"] = 99.into();
    // An end-of-run event of the wrong version must not end the run.
    let mut wrong_end = serde_json::json!({
        "schema": "spinal.RunEvent", "version": 99, "robot": robot, "seq": 10,
        "data": {"kind": "end", "periods": 11, "stopped": null}
    });
    let subscribed = [
        "sensors",
        "attitude",
        "cpg",
        "commands",
        "reflex/feedback",
        "plant/state",
        "events",
    ];
    for suffix in subscribed {
        let key = format!("spinal/{robot}/{suffix}");
        let versioned = if suffix == "events" {
            &mut wrong_end
        } else {
            &mut wrong_version
        };
        for _ in 0..3 {
            session.put(&key, b"\x00garbage{".to_vec()).wait().unwrap();
            session
                .put(&key, serde_json::to_vec(versioned).unwrap())
                .wait()
                .unwrap();
        }
    }
    let out = launch.wait_with_output().unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "spinal launch failed:\n{log}");
    drop(session);

    // Who subscribes to what: each drops every bad payload, logs each kind once and counts all three.
    let subscribers: &[(&str, &[&str])] = &[
        ("plant", &["commands"]),
        ("vestibular", &["sensors", "events"]),
        ("cpg", &["sensors", "attitude", "reflex/feedback", "events"]),
        ("reflex", &["sensors", "attitude", "cpg", "events"]),
        (
            "recorder",
            &[
                "sensors",
                "attitude",
                "cpg",
                "commands",
                "plant/state",
                "events",
            ],
        ),
    ];
    for (node, keys) in subscribers {
        let summary = log
            .lines()
            .find(|l| l.starts_with(&format!("[{node}] {node}: dropped: ")))
            .unwrap_or_else(|| panic!("{node} reported no drops:\n{log}"));
        for suffix in *keys {
            let key = format!("spinal/{robot}/{suffix}");
            for kind in ["malformed", "wrong version"] {
                let line = format!("[{node}] {node}: dropped a {kind} message on {key} ");
                let logged = log.lines().filter(|l| l.starts_with(&line)).count();
                assert_eq!(
                    logged, 1,
                    "{node} logged {kind} on {key} {logged} times:\n{log}"
                );
                assert!(
                    summary.contains(&format!("\"{key}: {kind}\": 3")),
                    "{node}: {summary}"
                );
            }
        }
    }

    let (a, _) = read_trace(&reference).unwrap();
    let (b, cut) = read_trace(&lockstep).unwrap();
    assert!(!cut);
    let report = compare(&a, &b, Tolerance { abs: 0.0, rel: 0.0 }, None);
    assert!(
        report.pass && report.only_in_first.is_empty() && report.only_in_second.is_empty(),
        "first divergence: {:?}",
        report.first_divergence()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
