//! The real-time deployment's latency under zenoh's levers, measured on the machine as it is: each variant is
//! `spinal launch --mode realtime` of the default scenario cut to `--duration` s (the real-time walking test's
//! run), `--repeat` times in turns, and prints per run the plant's report (periods whose own commands missed their
//! deadline, the sensors-to-commands latency p50/p99/max), the distance walked (the recorder's ground truth), the
//! CPU the deployment's processes used and the load average before the run.
//!
//! A variant is a topology (the split vestibular/cpg/reflex nodes or `--combined`), zenoh config settings on top of
//! `zenoh_config/peer.json5` (written to a file per variant and passed as `--config`) and environment variables of
//! the nodes (`ZENOH_RUNTIME`, the threads of zenoh's runtimes). The publisher QoS levers are config overwrites
//! (`qos/publication`), which take precedence over what the nodes' code sets, so each variant states both ways
//! explicitly and keeps its meaning whatever the code's defaults are.
//!
//! `cargo build --release -p spinal-zenoh --bins --examples` then
//! `target/release/examples/realtime_latency [--variant NAME]… [--repeat N] [--duration S] [--port P]`
//! (`--list` names the variants). Timings only: nothing here is a pass/fail test.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use clap::Parser;
use serde_json::{Value, json};

#[derive(Parser)]
struct Args {
    /// Variants to run (repeatable); all of them without one.
    #[arg(long)]
    variant: Vec<String>,
    /// Runs of each variant, in turns.
    #[arg(long, default_value_t = 2)]
    repeat: usize,
    /// Simulated (= wall clock) seconds of each run.
    #[arg(long, default_value_t = 5.0)]
    duration: f64,
    /// The first loopback port of the deployments.
    #[arg(long, default_value_t = 7600)]
    port: u16,
    /// The node binary (`spinal-zenoh-node` beside this example's directory without one), e.g. an older build
    /// to compare with: it must know the variants' arguments (the `*-default` variants pass none).
    #[arg(long)]
    exe: Option<PathBuf>,
    /// An older build of the node binary: adds the variants `split-before` and `combined-before`, that binary with
    /// its own configs and defaults, measured in turns with the others.
    #[arg(long)]
    before: Option<PathBuf>,
    /// Print the variants and exit.
    #[arg(long)]
    list: bool,
}

/// The per-period topics: every message of the control loop and the recorder's plant state.
const PERIODIC: [&str; 6] = [
    "spinal/*/sensors",
    "spinal/*/attitude",
    "spinal/*/cpg",
    "spinal/*/reflex/feedback",
    "spinal/*/commands",
    "spinal/*/plant/state",
];

struct Variant {
    name: &'static str,
    what: &'static str,
    combined: bool,
    /// Zenoh config keys (`a/b/c`) and values set over the peer config.
    config: Vec<(&'static str, Value)>,
    env: Vec<(&'static str, &'static str)>,
    /// More arguments of `spinal launch`.
    args: Vec<&'static str>,
    /// Another node binary than the default one.
    exe: Option<PathBuf>,
}

/// `qos/publication` overwrites of the per-period topics.
fn publication(express: bool, priority: &str) -> (&'static str, Value) {
    (
        "qos/publication",
        json!([{ "key_exprs": PERIODIC, "config": {
            "express": express, "priority": priority, "congestion_control": "block" } }]),
    )
}

fn lowlatency() -> Vec<(&'static str, Value)> {
    vec![
        ("transport/unicast/lowlatency", json!(true)),
        ("transport/unicast/qos/enabled", json!(false)),
    ]
}

/// One worker thread per zenoh runtime, the receive runtime included (its default is two).
const ONE_THREAD: &str = "(rx: (worker_threads: 1), tx: (worker_threads: 1), app: (worker_threads: 1), \
                          acc: (worker_threads: 1), net: (worker_threads: 1))";

fn variants() -> Vec<Variant> {
    let plain = || publication(false, "data");
    let v = |name, what, combined, config, env, args| Variant {
        name,
        what,
        combined,
        config,
        env,
        args,
        exe: None,
    };
    let no_nice = || vec!["--recorder-nice", "0"];
    vec![
        v(
            "split-plain",
            "split nodes as before: batched, priority data, recorder at the loop's priority",
            false,
            vec![plain()],
            vec![],
            no_nice(),
        ),
        v(
            "split-express",
            "split, express on the per-period topics (priority data, recorder not niced)",
            false,
            vec![publication(true, "data")],
            vec![],
            no_nice(),
        ),
        v(
            "split-express-rt",
            "split, express and priority real_time on the per-period topics (recorder not niced)",
            false,
            vec![publication(true, "real_time")],
            vec![],
            no_nice(),
        ),
        v(
            "split-recorder-nice",
            "split, publishers as before, the recorder's working thread at niceness 10",
            false,
            vec![plain()],
            vec![],
            vec![],
        ),
        v(
            "split-default",
            "split, the nodes as they are (express, real_time on the loop's topics, recorder niced)",
            false,
            vec![],
            vec![],
            vec![],
        ),
        v(
            "split-nobatch",
            "split as they are, batching off in the transmission queue",
            false,
            vec![("transport/link/tx/queue/batching/enabled", json!(false))],
            vec![],
            vec![],
        ),
        v(
            "split-lowlatency",
            "split as they are, the low-latency transport (qos off: no priorities)",
            false,
            lowlatency(),
            vec![],
            vec![],
        ),
        v(
            "split-1thread",
            "split as they are, one worker thread per zenoh runtime (ZENOH_RUNTIME)",
            false,
            vec![],
            vec![("ZENOH_RUNTIME", ONE_THREAD)],
            vec![],
        ),
        v(
            "combined-plain",
            "one controller node as before (batched, priority data, recorder not niced)",
            true,
            vec![plain()],
            vec![],
            no_nice(),
        ),
        v(
            "combined-default",
            "one controller node, as they are",
            true,
            vec![],
            vec![],
            vec![],
        ),
    ]
}

/// What one run gave.
#[derive(Default, Clone)]
struct Run {
    late: f64,
    p50: f64,
    p99: f64,
    max: f64,
    distance: f64,
    /// When the trunk first touched the ground, s (NaN: never).
    down: f64,
    /// Periods in the safe posture (the watchdog's).
    safe: f64,
    cpu: f64,
    load: f64,
    ok: bool,
}

/// The number after `label` in `text`, up to the next space.
fn after(text: &str, label: &str) -> Option<f64> {
    let rest = &text[text.find(label)? + label.len()..];
    rest.split([' ', ',', ';', ')'])
        .next()?
        .trim_start_matches('(')
        .parse()
        .ok()
}

fn loadavg() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(f64::NAN)
}

/// CPU seconds (user + system) of this process's waited-for descendants: the launcher and every node it reaped.
fn children_cpu() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command (which may hold spaces): state is field 3, cutime and cstime are 16 and 17.
    let fields: Vec<&str> = stat
        .rsplit_once(')')
        .map_or("", |(_, r)| r)
        .split_whitespace()
        .collect();
    let ticks = |i: usize| fields.get(i - 3).and_then(|f| f.parse::<f64>().ok());
    // The kernel's USER_HZ is 100 on every Linux this runs on.
    ticks(16)
        .zip(ticks(17))
        .map_or(f64::NAN, |(u, s)| (u + s) / 100.0)
}

/// The peer config with the variant's settings merged in, as a file.
fn write_config(dir: &Path, v: &Variant) -> PathBuf {
    let mut config: Value =
        json5::from_str(spinal_zenoh::DEFAULT_PEER_CONFIG).expect("peer.json5 parses");
    for (key, value) in &v.config {
        let mut at = &mut config;
        for part in key.split('/') {
            at = at
                .as_object_mut()
                .expect("config sections are objects")
                .entry(part)
                .or_insert(json!({}));
        }
        *at = value.clone();
    }
    let text = config.to_string();
    zenoh::Config::from_json5(&text).unwrap_or_else(|e| panic!("{}: {e}\n{text}", v.name));
    let path = dir.join(format!("{}.json5", v.name));
    std::fs::write(&path, text).unwrap();
    path
}

fn run(exe: &Path, dir: &Path, scenario: &Path, v: &Variant, port: u16) -> Run {
    let config = write_config(dir, v);
    let out = dir.join(format!("{}.mcap", v.name));
    let _ = std::fs::remove_file(&out);
    let mut c = Command::new(exe);
    c.args([
        "launch",
        "--robot",
        "bench",
        "--mode",
        "realtime",
        "--timeout",
        "60",
    ])
    .arg("--port")
    .arg(port.to_string())
    .arg("--scenario")
    .arg(scenario)
    .arg("--out")
    .arg(&out)
    .envs(v.env.iter().copied())
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    if v.combined {
        c.arg("--combined");
    }
    // An older binary runs with the peer config built into it.
    if v.exe.is_none() {
        c.arg("--config").arg(&config);
    }
    c.args(&v.args);
    let load = loadavg();
    let cpu0 = children_cpu();
    let t0 = Instant::now();
    let output = c.output().expect("the node binary runs");
    let wall = t0.elapsed().as_secs_f64();
    let cpu = children_cpu() - cpu0;
    let log = String::from_utf8_lossy(&output.stderr);
    let report = log
        .lines()
        .find(|l| l.contains("plant: real time: deadline misses: "));
    let mut r = Run {
        load,
        cpu,
        ok: output.status.success() && report.is_some(),
        ..Default::default()
    };
    if let Some(report) = report {
        r.late = after(report, "late commands (").unwrap_or(f64::NAN);
        r.p50 = after(report, "p50 ").unwrap_or(f64::NAN);
        r.p99 = after(report, "p99 ").unwrap_or(f64::NAN);
        r.max = after(report, "ms, max ").unwrap_or(f64::NAN);
        r.safe = report
            .split_once(" periods in the safe posture")
            .and_then(|(head, _)| head.rsplit(' ').next()?.parse().ok())
            .unwrap_or(f64::NAN);
    }
    if let Ok((trace, _)) = spinal_trace::read_trace(&out) {
        let truth = &trace.topics[spinal_trace::topics::GROUND_TRUTH.topic];
        let x = |t: &serde_json::Value| t["position"][0].as_f64().unwrap_or(f64::NAN);
        if let (Some(a), Some(b)) = (truth.first(), truth.last()) {
            r.distance = x(&b.1) - x(&a.1);
        }
        r.down = truth
            .iter()
            .find(|(_, t)| t["body_touches_ground"] == true)
            .and_then(|(_, t)| t["time"].as_f64())
            .unwrap_or(f64::NAN);
    } else {
        r.distance = f64::NAN;
        r.down = f64::NAN;
    }
    if !r.ok {
        let tail: Vec<&str> = log.lines().rev().take(6).collect();
        eprintln!("  {} failed ({}): {:?}", v.name, output.status, tail);
    }
    eprintln!("  ({wall:.1} s wall)");
    r
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

fn main() {
    let args = Args::parse();
    let mut all = variants();
    if let Some(before) = &args.before {
        for (name, what, combined) in [
            ("split-before", "split, the older binary as it was", false),
            (
                "combined-before",
                "combined, the older binary as it was",
                true,
            ),
        ] {
            all.push(Variant {
                name,
                what,
                combined,
                config: vec![],
                env: vec![],
                args: vec![],
                exe: Some(before.clone()),
            });
        }
    }
    if args.list {
        for v in &all {
            println!("{:26} {}", v.name, v.what);
        }
        return;
    }
    let chosen: Vec<&Variant> = if args.variant.is_empty() {
        all.iter().collect()
    } else {
        args.variant
            .iter()
            .map(|n| {
                all.iter()
                    .find(|v| v.name == n)
                    .unwrap_or_else(|| panic!("no variant {n} (--list names them)"))
            })
            .collect()
    };
    let exe = args.exe.clone().unwrap_or_else(|| {
        std::env::current_exe()
            .unwrap()
            .parent()
            .and_then(Path::parent)
            .unwrap()
            .join("spinal-zenoh-node")
    });
    assert!(
        exe.is_file(),
        "{} not found: cargo build --release -p spinal-zenoh --bins",
        exe.display()
    );
    let dir = std::env::temp_dir().join(format!("spinal-realtime-latency-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = spinal_runner::DEFAULT_SCENARIO.replacen(
        "duration = 10.0",
        &format!("duration = {}", args.duration),
        1,
    );
    assert_ne!(
        text,
        spinal_runner::DEFAULT_SCENARIO,
        "the default scenario's duration line moved"
    );
    let scenario = dir.join("scenario.toml");
    std::fs::write(&scenario, text).unwrap();
    let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
    println!(
        "real-time deployment, default scenario {} s on the wall clock, {cpus} logical CPUs; per run: late = periods \
         whose own commands missed the 1 ms deadline; sensors-to-commands latency ms; distance m; CPU s of all the \
         deployment's processes; load = 1-min load average before the run",
        args.duration
    );
    let mut results: Vec<Vec<Run>> = vec![Vec::new(); chosen.len()];
    for round in 0..args.repeat {
        for (i, v) in chosen.iter().enumerate() {
            // A port range per variant and round: a slow-closing socket of the last run is never in the way.
            let port = args.port + ((round * chosen.len() + i) * 8) as u16;
            let r = run(v.exe.as_ref().unwrap_or(&exe), &dir, &scenario, v, port);
            println!(
                "{:26} run {}: late {:5.1} %  p50 {:6.3}  p99 {:7.3}  max {:7.3}  distance {:6.3}  down {:4.2}  safe \
                 {:4}  CPU {:5.2} s  load {:4.2}{}",
                v.name,
                round + 1,
                r.late,
                r.p50,
                r.p99,
                r.max,
                r.distance,
                r.down,
                r.safe,
                r.cpu,
                r.load,
                if r.ok { "" } else { "  FAILED" }
            );
            results[i].push(r);
        }
    }
    println!("\nmedians over {} runs:", args.repeat);
    println!(
        "{:26} {:>7} {:>7} {:>8} {:>9} {:>6} {:>5}  what",
        "variant", "late %", "p50 ms", "p99 ms", "distance", "CPU s", "load"
    );
    for (v, runs) in chosen.iter().zip(&results) {
        let m = |f: fn(&Run) -> f64| median(runs.iter().map(f).collect());
        println!(
            "{:26} {:7.1} {:7.3} {:8.3} {:9.3} {:6.2} {:5.2}  {}",
            v.name,
            m(|r| r.late),
            m(|r| r.p50),
            m(|r| r.p99),
            m(|r| r.distance),
            m(|r| r.cpu),
            m(|r| r.load),
            v.what
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
