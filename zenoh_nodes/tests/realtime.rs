//! Real time on loopback: the deployment walks on the wall clock and the plant reports its deadline misses and the
//! sensor-to-command latency; the plant's watchdog takes the joints to the damped standing posture when the cpg
//! node is killed (measured from the liveliness loss), commands resume when it is restarted without restarting the
//! others, and the recorder killed with SIGKILL leaves a readable trace.

mod common;

use std::collections::BTreeSet;
use std::process::{Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::sample::SampleKind;

use common::{Reaped, launch, node_by_node, ports, probe_session, scratch, short_scenario, start};
use spinal_msgs::{Leg, LegJoint, Sensors};
use spinal_runner::Scenario;
use spinal_zenoh::cli::{Mode, Role, deployment};
use spinal_zenoh::envelope::{Envelope, RunEvent};

/// One real-time deployment at a time: two of them on a small machine lag each other's commands by several
/// periods, and the closed loop under such delays diverges (the plant then stops the run, as it should).
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn exclusive() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

/// Drops what `events` has queued so far: what comes next happened after this call (a stall earlier in the run
/// may have put a safe posture of its own in the queue, which is not the one a test provokes next).
fn drain<T>(events: &Receiver<T>) {
    while events.try_recv().is_ok() {}
}

/// Received samples stamped with the test's clock on arrival.
fn stamped<T: Send + 'static>(
    session: &zenoh::Session,
    key: String,
    decode: impl Fn(&zenoh::sample::Sample) -> Option<T> + Send + Sync + 'static,
) -> (zenoh::pubsub::Subscriber<()>, Receiver<(Instant, T)>) {
    let (tx, rx) = channel();
    let sub = session
        .declare_subscriber(key)
        .callback(move |s| {
            if let Some(v) = decode(&s) {
                let _ = tx.send((Instant::now(), v));
            }
        })
        .wait()
        .unwrap();
    (sub, rx)
}

fn envelope<T: serde::de::DeserializeOwned>(s: &zenoh::sample::Sample) -> Option<Envelope<T>> {
    serde_json::from_slice(&s.payload().to_bytes()).ok()
}

/// The largest distance of an actuated leg joint from the standing pose, rad.
fn posture_error(robot: &spinal_plant::robot::Robot, s: &Sensors) -> f64 {
    let mut worst = 0.0f64;
    for leg in Leg::ALL {
        for slot in LegJoint::ALL {
            if let Some(j) = robot.leg_joint(leg, slot)
                && robot.model.joint(j).actuated
            {
                worst = worst.max((s.leg(leg).joint(slot).angle - robot.standing_pose[j]).abs());
            }
        }
    }
    worst
}

/// The number after `label` in `text` (up to a space, comma, semicolon or parenthesis).
fn number_after(text: &str, label: &str) -> Option<f64> {
    let rest = &text[text.find(label)? + label.len()..];
    rest.split([' ', ',', ';', ')']).next()?.parse().ok()
}

/// Real time, the split deployment on the wall clock over the first 5 s of the default course (DESIGN.md §8's
/// separate vestibular, cpg and reflex nodes). What the real-time mode guarantees, asserted on any machine:
///
/// - the run goes the whole course on the wall clock (every period, no divergence) and the plant reports its
///   deadline misses and the sensors-to-commands latency, in its log and in the end-of-run event the other nodes
///   receive (the same count of late periods), the quantiles in order (p50 <= p99 <= max);
/// - the controller, not the watchdog, drives the plant: its commands come back (the latency has a median) and the
///   plant holds them, not the safe posture, in some periods (a broken chain, say a plant that never reads the
///   commands, gives 100 % in the safe posture; how many is the machine's, printed);
/// - the recorder's trace is complete and spans the course (how many periods it has is printed: a period some node
///   skipped to catch up after a stall, as it answers the newest, has no record, 5.8 % of them in a run at load 7).
///
/// The walk (over 1 m in 5 s, the trunk's ground truth in the trace; the in-process run and lock-step make
/// 1.78 m on the default run's tekken2-low-trot since session 23's gains, 1.88 m before, 1.457 m on tekken2-trot, where the figures below were measured) is asserted when the deployment met its deadlines, at most 10 % of the periods late. Then it is the
/// in-process loop but for rare one-period delays, and the in-process model of misses (`late_commands`,
/// runner/README.md) still walks over 1 m in 5 s with a quarter of the periods one period late. With more late
/// periods the walk is the machine's, not the code's: on this 2-core machine shared with other builds (load
/// average 5.6–9.4) the split deployment as it is had 65 %, 30 % and 82 % of its periods late in three runs
/// (sensors to commands p50 0.7–1.8 ms, p99 3–13 ms) and walked 0.06, 1.93 and −0.39 m in 5 s; the combined one,
/// 17–63 % late, 1.39, 0.49 and 0.20 m; idle, the split one 74.8 % late and 1.695 m. A delay of one period in many
/// periods, in bursts of several, is a perturbation this trot survives or not by its
/// margins (it falls at 11.4 s in process even without any). `examples/realtime_latency.rs` measures it. Idle, this
/// machine does not meet the 10 %: 4 runs at load 2 had 50–83 % late, p99 2.9–4.2 ms, and two of them fell (1.04,
/// 1.90, 1.45, 0.66 m), so a gate on the tail would not hold either; the low-latency transport did no better.
/// A late period now closes the held commands' servo laws on its fresh sensors instead of replaying their torques
/// (zenoh_nodes/README.md); in process that brought the held torques 2–500× nearer the on-time ones but did not make
/// the 5 s trot fall less (81 draws of the model, 16 falls before and 23 after: runner/README.md), so no late share
/// above 10 % has been measured at which the walk would hold, and the bar stays.
#[test]
fn realtime_deployment_walks_and_reports_its_deadline_misses() {
    let _exclusive = exclusive();
    let dir = scratch("walk");
    let scenario = short_scenario(&dir, "walk", 5.0);
    let out = dir.join("walk.mcap");
    let run = launch("walk", ports(0), &scenario, &out)
        .args(["--mode", "realtime"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "spinal launch failed:\n{log}");
    let periods = 5000.0;
    assert!(
        log.contains("[plant] plant: 5000 periods in "),
        "the plant did not run the whole course:\n{log}"
    );
    let report = log
        .lines()
        .find(|l| l.starts_with("[plant] plant: real time: deadline misses: "))
        .unwrap_or_else(|| panic!("the plant reported no deadline misses:\n{log}"));
    eprintln!("{report}");
    let late = number_after(report, "deadline misses: ").unwrap();
    let safe = report
        .split_once(" periods in the safe posture")
        .and_then(|(head, _)| head.rsplit(' ').next()?.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no safe periods in {report}"));
    let (p50, p99, max) = (
        number_after(report, "commands: p50 "),
        number_after(report, "ms, p99 "),
        number_after(report, "ms, max "),
    );
    let (Some(p50), Some(p99), Some(max)) = (p50, p99, max) else {
        panic!("no commands came back in time to be matched with their sensors: {report}");
    };
    assert!(p50 <= p99 && p99 <= max, "{report}");
    assert!(late <= periods, "{report}");
    // The end-of-run event as the reflex node received it carries the same report.
    let end = log
        .lines()
        .find(|l| l.starts_with("[reflex] reflex: run over: End"))
        .unwrap_or_else(|| panic!("the reflex node saw no end-of-run event:\n{log}"));
    assert_eq!(number_after(end, "late_commands: "), Some(late), "{end}");
    // How many periods the watchdog held is the machine's (a stall longer than `--stale-after` trips it); that
    // the controller drove the plant at all is the code's: a broken chain holds the safe posture throughout.
    eprintln!("{safe} of {periods} periods in the safe posture");
    assert!(
        safe < periods,
        "every period in the safe posture: the watchdog, not the controller, held the joints"
    );

    let (trace, truncated) = spinal_trace::read_trace(&out).unwrap();
    assert!(!truncated);
    // The trunk's ground truth (`spinal_plant::GroundTruth` as JSON): its time, position and whether it is down.
    let truth = &trace.topics[spinal_trace::topics::GROUND_TRUTH.topic];
    let (first, last) = (&truth[0].1, &truth[truth.len() - 1].1);
    assert!(
        first["time"].as_f64().unwrap() < 0.1 && last["time"].as_f64().unwrap() > 4.9,
        "the trace spans {} s to {} s of the 5 s course",
        first["time"],
        last["time"]
    );
    let distance = last["position"][0].as_f64().unwrap() - first["position"][0].as_f64().unwrap();
    let down = truth
        .iter()
        .find(|(_, t)| t["body_touches_ground"] == true)
        .map(|(_, t)| t["time"].clone());
    let late_fraction = late / periods;
    eprintln!(
        "{} periods recorded, {distance:.3} m forward from {} s to {} s; trunk on the ground from {down:?} s; \
         {:.1} % late",
        truth.len(),
        first["time"],
        last["time"],
        100.0 * late_fraction
    );
    if late_fraction <= 0.10 {
        assert!(
            distance > 1.0,
            "{distance:.3} m in 5 s with {:.1} % of the periods late (trunk on the ground from {down:?} s)",
            100.0 * late_fraction
        );
    } else {
        eprintln!(
            "the walk is not asserted: {:.1} % of the periods late (> 10 %), the deadlines were the machine's",
            100.0 * late_fraction
        );
    }
}

#[test]
fn killed_cpg_gives_safe_posture_and_a_restarted_one_resumes_the_commands() {
    let _exclusive = exclusive();
    let dir = scratch("realtime");
    let port = ports(1);
    let robot = "rt";
    let out = dir.join("realtime.mcap");
    let args = node_by_node(
        robot,
        short_scenario(&dir, "realtime", 12.0),
        out.clone(),
        port,
        Mode::Realtime,
    );
    let stand = Scenario::load(args.common.scenario.as_ref().unwrap())
        .unwrap()
        .build()
        .unwrap()
        .plant
        .robot()
        .clone();
    let mut nodes: Vec<(Role, Reaped)> = deployment(false)
        .iter()
        .map(|&r| (r, start(&args, r, &dir, 0)))
        .collect();

    let session = probe_session(port, 5);
    let (_e, events) = stamped(&session, format!("spinal/{robot}/events"), |s| {
        envelope::<RunEvent>(s).map(|e| e.data)
    });
    let (_c, commands) = stamped(&session, format!("spinal/{robot}/commands"), |s| {
        envelope::<serde_json::Value>(s).map(|e| e.seq)
    });
    let (_s, sensors) = stamped(&session, format!("spinal/{robot}/sensors"), |s| {
        envelope::<Sensors>(s).map(|e| (e.seq, e.data))
    });
    let (ltx, liveliness) = channel();
    let _l = session
        .liveliness()
        .declare_subscriber(format!("spinal/{robot}/alive/*"))
        .callback(move |s| {
            let _ = ltx.send((Instant::now(), s.key_expr().to_string(), s.kind()));
        })
        .wait()
        .unwrap();
    let _probe = session
        .liveliness()
        .declare_token(format!("spinal/{robot}/alive/probe"))
        .wait()
        .unwrap();

    let wait = Duration::from_secs(60);
    // Running: commands of period 300 have come back.
    while commands.recv_timeout(wait).unwrap().1 < 300 {}

    // kill -9 the cpg node; the plant's watchdog must put it in the safe posture for that loss. How soon is a
    // timing (the `realtime_latency` example's business); what is asserted is the cause the watchdog names.
    let cpg = nodes.iter().position(|(r, _)| *r == Role::Cpg).unwrap();
    drain(&events);
    nodes[cpg].1.kill().unwrap();
    nodes[cpg].1.wait().unwrap();
    let alive_cpg = format!("spinal/{robot}/alive/cpg");
    let lost = loop {
        let (t, key, kind) = liveliness.recv_timeout(wait).unwrap();
        if key == alive_cpg && kind == SampleKind::Delete {
            break t;
        }
    };
    let (safe_at, safe_period, reason) = loop {
        match events.recv_timeout(wait).unwrap() {
            (t, RunEvent::SafePosture { period, reason, .. }) => break (t, period, reason),
            (_, e) => eprintln!("event {e:?}"),
        }
    };
    eprintln!(
        "safe posture at period {safe_period}, {:?} after the liveliness loss: {reason}",
        safe_at.saturating_duration_since(lost)
    );
    assert_eq!(
        reason, "the liveliness of cpg is lost",
        "the watchdog must answer the lost node, not wait for its commands to go stale"
    );

    // The posture is reached: the joints settle at the standing pose.
    let mut first = None;
    let last = loop {
        let (_, (seq, s)) = sensors.recv_timeout(wait).unwrap();
        if seq < safe_period {
            continue;
        }
        let e = posture_error(&stand, &s);
        first.get_or_insert(e);
        if seq > safe_period + 1000 {
            break e;
        }
    };
    eprintln!(
        "posture error: {:?} at the onset, {last} rad 1 s later",
        first
    );
    assert!(
        last < 0.1,
        "the joints are {last} rad off the standing pose after 1 s"
    );

    // Restart the cpg node alone: the plant resumes the commands.
    let restarted_at = Instant::now();
    nodes[cpg].1 = start(&args, Role::Cpg, &dir, 1);
    let resumed = loop {
        match events.recv_timeout(wait).unwrap() {
            (_, RunEvent::Resumed { period, .. }) => break period,
            (_, e) => eprintln!("event {e:?}"),
        }
    };
    eprintln!(
        "resumed at period {resumed}, {:?} after the restart",
        restarted_at.elapsed()
    );
    let mut fresh = BTreeSet::new();
    while fresh.len() < 100 {
        let (_, seq) = commands.recv_timeout(wait).unwrap();
        if seq >= resumed {
            fresh.insert(seq);
        }
    }
    for (role, child) in nodes.iter_mut() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the {} node is no longer running",
            role.name()
        );
    }

    // The recorder killed with SIGKILL leaves a trace that reads up to its last complete chunk, losing nothing that
    // was on disk. It is killed once its file reads back more than 100 sensor messages: on a loaded machine it trails
    // the run, and killed within its first chunks it would leave too little to tell a cut file from an empty one.
    let sensor_messages = |trace: &spinal_trace::Trace| {
        trace
            .topics
            .iter()
            .find(|(t, _)| t.contains("sensors"))
            .map(|(_, m)| m.len())
            .unwrap_or(0)
    };
    let on_disk = |out: &std::path::Path| {
        spinal_trace::read_trace(out).map_or(0, |(t, _)| sensor_messages(&t))
    };
    let give_up = Instant::now() + Duration::from_secs(30);
    let mut before_kill = on_disk(&out);
    while before_kill <= 100 && Instant::now() < give_up {
        std::thread::sleep(Duration::from_millis(100));
        before_kill = on_disk(&out);
    }
    assert!(
        before_kill > 100,
        "the recorder wrote {before_kill} sensor messages to disk in 30 s"
    );
    let rec = nodes
        .iter()
        .position(|(r, _)| *r == Role::Recorder)
        .unwrap();
    nodes[rec].1.kill().unwrap();
    nodes[rec].1.wait().unwrap();
    let (trace, truncated) = spinal_trace::read_trace(&out).unwrap();
    eprintln!(
        "killed recorder's trace: truncated {truncated}, topics {:?}",
        trace
            .topics
            .iter()
            .map(|(t, m)| (t.clone(), m.len()))
            .collect::<Vec<_>>()
    );
    assert!(truncated, "a killed writer cannot have finished the file");
    let sensors_topic = sensor_messages(&trace);
    assert!(
        sensors_topic >= before_kill,
        "{sensors_topic} sensor messages after the kill, {before_kill} before"
    );

    // The others finish the run; the plant reports its deadline misses.
    let end = loop {
        if let (
            _,
            RunEvent::End {
                realtime, stopped, ..
            },
        ) = events.recv_timeout(wait).unwrap()
        {
            assert!(stopped.is_none(), "{stopped:?}");
            break realtime.expect("a real-time run reports its deadlines");
        }
    };
    eprintln!("{end:?}");
    assert!(end.safe_periods >= 1000);
    for (role, mut child) in nodes {
        if role != Role::Recorder {
            let status = child.wait().unwrap();
            assert!(status.success(), "{}: {status}", role.name());
        }
    }
    let plant_log = std::fs::read_to_string(dir.join("plant-0.log")).unwrap();
    assert!(
        plant_log.contains("real time: deadline misses: "),
        "{plant_log}"
    );
}

/// A node that stops answering but keeps its liveliness (SIGSTOP: the process and its links stay) is caught by
/// the commands' age: the safe posture comes once the newest commands are older than `--stale-after`, and goes
/// when the node continues (SIGCONT).
#[test]
fn stale_commands_give_safe_posture_and_fresh_ones_resume() {
    let _exclusive = exclusive();
    let dir = scratch("stale");
    let port = ports(2);
    let robot = "stale";
    let stale_after = 0.05;
    let mut args = node_by_node(
        robot,
        short_scenario(&dir, "stale", 6.0),
        dir.join("stale.mcap"),
        port,
        Mode::Realtime,
    );
    args.common.combined = true;
    args.common.stale_after = stale_after;
    let mut nodes: Vec<(Role, Reaped)> = deployment(true)
        .iter()
        .map(|&r| (r, start(&args, r, &dir, 0)))
        .collect();
    let session = probe_session(port, 3);
    let (_e, events) = stamped(&session, format!("spinal/{robot}/events"), |s| {
        envelope::<RunEvent>(s).map(|e| e.data)
    });
    let (_c, commands) = stamped(&session, format!("spinal/{robot}/commands"), |s| {
        envelope::<serde_json::Value>(s).map(|e| e.seq)
    });
    let _probe = session
        .liveliness()
        .declare_token(format!("spinal/{robot}/alive/probe"))
        .wait()
        .unwrap();
    let wait = Duration::from_secs(60);
    while commands.recv_timeout(wait).unwrap().1 < 300 {}
    let controller = nodes
        .iter()
        .position(|(r, _)| *r == Role::Controller)
        .unwrap();
    let pid = nodes[controller].1.id().to_string();
    let signal = |s: &str| {
        assert!(
            Command::new("kill")
                .args([s, &pid])
                .status()
                .unwrap()
                .success()
        );
    };
    drain(&events);
    signal("-STOP");
    let stopped = Instant::now();
    // The last commands may still be in flight: the age counts from the sensors the newest that arrived answer.
    let (safe_at, reason) = loop {
        match events.recv_timeout(wait).unwrap() {
            (t, RunEvent::SafePosture { reason, .. }) => break (t, reason),
            (_, e) => eprintln!("event {e:?}"),
        }
    };
    eprintln!(
        "safe posture {:?} after SIGSTOP: {reason}",
        safe_at.saturating_duration_since(stopped)
    );
    assert!(
        safe_at > stopped,
        "a safe posture while the node answered: {reason}"
    );
    // The age the plant measured: from the start of the period the newest commands answer, which began before the
    // SIGSTOP by those commands' latency (tens of ms on a loaded machine), so the wall clock from the SIGSTOP is
    // shorter than the age by an unknown amount and bounds it only from above.
    let age_ms: f64 = reason
        .split_once("commands are ")
        .and_then(|(_, rest)| rest.split_once(" ms old"))
        .and_then(|(ms, _)| ms.parse().ok())
        .unwrap_or_else(|| panic!("no age in the reason: {reason}"));
    // (The plant prints the age to 0.1 ms, and it trips on the first period past the bound: "50.0" may be read.)
    // That it does not trip before the bound is asserted on the plant's own measure; how much later it trips, and
    // how late the event reaches this probe, are timings (the `realtime_latency` example measures them).
    eprintln!("the plant measured the newest commands {age_ms} ms old");
    assert!(age_ms >= stale_after * 1e3 - 0.05, "{reason}");
    // The outage under test lasts 300 ms more (a duration, not a wait for an event); the posture must hold.
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        events.try_recv().is_err(),
        "the plant left the safe posture while the node was stopped"
    );
    signal("-CONT");
    match events.recv_timeout(wait).unwrap() {
        (_, RunEvent::Resumed { period, .. }) => eprintln!("resumed at period {period}"),
        (_, e) => panic!("expected the plant to resume, got {e:?}"),
    }
    let end = loop {
        if let (_, RunEvent::End { realtime, .. }) = events.recv_timeout(wait).unwrap() {
            break realtime.unwrap();
        }
    };
    // The plant held the safe posture through the stop (no event came while the node was stopped, above).
    assert!(end.safe_periods > 0, "{end:?}");
    for (role, child) in nodes.iter_mut() {
        let status = child.wait().unwrap();
        assert!(status.success(), "{}: {status}", role.name());
    }
}
