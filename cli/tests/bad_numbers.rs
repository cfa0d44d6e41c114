//! Numbers on the command line that once panicked (`--timeout inf`, `--stale-after 1e20` in
//! `Duration::from_secs_f64`) or hung (`plant bench --seconds nan`) are refused with the flag and the value.

use std::process::Command;
use std::time::{Duration, Instant};

fn refused(args: &[&str], flag: &str) {
    let start = Instant::now();
    let run = Command::new(env!("CARGO_BIN_EXE_spinal"))
        .args(args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{args:?}: {stderr}");
    // An error, not a panic (exit status 101 and a "panicked at" line).
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    assert!(stderr.contains(flag), "{args:?}: {stderr}");
    assert!(start.elapsed() < Duration::from_secs(20), "{args:?}");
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
