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
