//! Numbers on the command line that once panicked (`--timeout inf`, `--stale-after 1e20` in
//! `Duration::from_secs_f64`) or hung (`plant bench --seconds nan`) are refused with the flag and the value.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn refused(args: &[&str], flag: &str) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_spinal"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // A refusal comes at once; a process still running after a minute hangs (as `--seconds nan` once did), and is
    // killed rather than left to hang the test.
    let give_up = Instant::now() + Duration::from_secs(60);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > give_up {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{args:?}: still running after 60 s, not refused");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let run = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{args:?}: {stderr}");
    // An error, not a panic (exit status 101 and a "panicked at" line).
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    assert!(stderr.contains(flag), "{args:?}: {stderr}");
}

#[test]
fn plant_bench_refuses_seconds_out_of_range() {
    for s in ["nan", "0", "-2", "1e9"] {
        refused(&["plant", "bench", &format!("--seconds={s}")], "--seconds");
    }
}

#[test]
fn node_refuses_seconds_a_duration_cannot_hold() {
    refused(&["node", "plant", "--timeout", "inf"], "--timeout inf");
    refused(
        &["node", "plant", "--stale-after", "1e20"],
        "--stale-after 100000000000000000000",
    );
    refused(&["launch", "--timeout", "inf"], "--timeout inf");
}

#[test]
fn cpg_refuses_a_set_it_cannot_apply() {
    refused(
        &["cpg", "--set", "cpg.oscillator.tau_prime"],
        "--set \"cpg.oscillator.tau_prime\"",
    );
    refused(
        &["cpg", "--set", "cpg.oscillator.no_such_key=1"],
        "no_such_key",
    );
    refused(&["cpg", "--set", "cpg.oscillator.tau=-1"], "tau");
}
