//! A failed deployment keeps what explains its failure (review 17, finding 4): the recorder asked to stop
//! finishes its trace, and a plant whose peer is gone still ends the run with the reason, for every other node.

// Not every shared helper is used here.
#[allow(dead_code)]
mod common;

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use common::{
    EXE, SensorProbe, node_by_node, ports, probe_session, scratch, short_scenario, start,
};
use spinal_zenoh::cli::{LaunchArgs, Mode, Role, deployment, node_args};
use spinal_zenoh::envelope::{Envelope, RunEvent};
use zenoh::Wait;

/// The combined deployment in lock-step, its plant patient with a gone peer for 3 s only (the test waits that
/// long for the end).
fn lockstep_deployment(robot: &str, scenario: PathBuf, out: PathBuf, port: u16) -> LaunchArgs {
    let mut args = node_by_node(robot, scenario, out, port, Mode::Lockstep);
    args.common.combined = true;
    args.common.timeout = 3.0;
    args
}

fn signal(child: &Child, signal: &str) {
    assert!(
        Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
}

/// SIGTERM to the recorder mid-run: it finishes its trace (the summary written, nothing cut short) and says why
/// it stopped. Then SIGKILL to the controller: the plant, whose commands stop, ends the run with the reason on
/// the events instead of leaving the others to time out.
#[test]
fn a_stopped_recorder_finishes_its_trace_and_the_plant_ends_a_failed_run() {
    let dir = scratch("robust");
    let port = ports(0);
    let robot = "robust";
    let out = dir.join("robust.mcap");
    let args = lockstep_deployment(
        robot,
        short_scenario(&dir, "robust", 5.0),
        out.clone(),
        port,
    );
    let mut nodes: Vec<_> = deployment(true)
        .iter()
        .map(|&r| (r, start(&args, r, &dir, 0)))
        .collect();
    let session = probe_session(port, 3);
    let (tx, events) = std::sync::mpsc::channel();
    let _events = session
        .declare_subscriber(format!("spinal/{robot}/events"))
        .callback(move |s| {
            if let Ok(e) = serde_json::from_slice::<Envelope<RunEvent>>(&s.payload().to_bytes()) {
                let _ = tx.send(e.data);
            }
        })
        .wait()
        .unwrap();
    let probe = SensorProbe::join(&session, robot);
    probe.period(300);
    let at = |role: Role| deployment(true).iter().position(|r| *r == role).unwrap();

    let recorder = at(Role::Recorder);
    signal(&nodes[recorder].1, "-TERM");
    let status = nodes[recorder].1.wait().unwrap();
    let log = std::fs::read_to_string(dir.join("recorder-0.log")).unwrap();
    assert!(!status.success(), "{log}");
    assert!(log.contains("stopped by SIGTERM"), "{log}");
    let (trace, truncated) = spinal_trace::read_trace(&out).unwrap();
    assert!(
        !truncated,
        "the trace was not finished: {:?}",
        trace.warnings
    );
    let sensors = trace
        .topics
        .iter()
        .find(|(t, _)| t.contains("sensors"))
        .map_or(0, |(_, m)| m.len());
    assert!(sensors >= 300, "{sensors} sensor messages:\n{log}");

    probe.period(sensors as u64 + 100);
    let controller = at(Role::Controller);
    signal(&nodes[controller].1, "-KILL");
    nodes[controller].1.wait().unwrap();
    let stopped = loop {
        match events
            .recv_timeout(Duration::from_secs(60))
            .expect("the plant ended the run")
        {
            RunEvent::End { stopped, .. } => break stopped,
            e => eprintln!("event {e:?}"),
        }
    };
    let reason = stopped.expect("the run stopped early");
    assert!(reason.contains("no commands"), "{reason}");
    let plant = at(Role::Plant);
    let status = nodes[plant].1.wait().unwrap();
    let log = std::fs::read_to_string(dir.join("plant-0.log")).unwrap();
    assert!(!status.success(), "{log}");
    assert!(log.contains("the run stopped early"), "{log}");
}

/// A recorder started on an existing trace refuses it by name and leaves it as it was.
#[test]
fn a_restarted_recorder_keeps_the_trace_it_finds() {
    let dir = scratch("keep");
    let out = dir.join("kept.mcap");
    std::fs::write(&out, b"an earlier trace").unwrap();
    let args = lockstep_deployment("keep", dir.join("none.toml"), out.clone(), ports(1));
    let output = Command::new(EXE)
        .args(node_args(&args, Role::Recorder))
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    assert!(stderr.contains("--force"), "{stderr}");
    assert_eq!(std::fs::read(&out).unwrap(), b"an earlier trace");
}
