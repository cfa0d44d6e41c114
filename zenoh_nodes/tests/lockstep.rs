//! Lock-step over Zenoh on loopback against the in-process run of the same scenario: the traces must be equal at
//! zero tolerance (`spinal compare` semantics), with the controller split into its vestibular, cpg and reflex
//! nodes and with it combined in one node.

mod common;

use std::path::Path;
use std::process::Command;

use common::{
    EPHEMERAL_START, SensorProbe, launch, launch_for_probe, ports, probe_session, scratch,
    short_scenario,
};
use spinal_runner::{RunRecorder, Scenario, run};
use spinal_trace::compare::{Tolerance, compare};
use spinal_trace::read_trace;
use spinal_zenoh::cli::zenohd_args;

fn in_process(scenario: &Path, out: &Path) {
    let scenario = Scenario::load(scenario).unwrap();
    let lp = scenario.build().unwrap();
    let parameters = lp.controller.params().to_toml();
    let mut recorder = RunRecorder::create(out, &scenario, &lp.plant, &parameters).unwrap();
    let summary = run(&scenario, |p, plant| recorder.record(p, plant).unwrap()).unwrap();
    assert!(summary.stopped.is_none(), "{:?}", summary.stopped);
    recorder.finish().unwrap();
}

const PEER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../zenoh_config/peer.json5");
const CLIENT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../zenoh_config/client.json5");

/// Every node port of every slot (8 per slot) stays clear of the kernel's ephemeral ports.
#[test]
fn test_ports_lie_below_the_ephemeral_range() {
    let highest = ports(15) + 7;
    assert!(highest < EPHEMERAL_START, "port {highest}");
    assert!(ports(0) >= 20000 && ports(1) == ports(0) + 8);
}

#[test]
fn lockstep_trace_equals_in_process_exactly() {
    lockstep_equals_in_process("lockstep", 0, PEER, &[]);
}

#[test]
fn combined_controller_lockstep_trace_equals_in_process_exactly() {
    lockstep_equals_in_process("combined", 1, PEER, &["--combined"]);
}

const ROUTER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../zenoh_config/router.json5");

/// Every node a client of one router, none listening: all traffic goes through `zenohd`, which `spinal launch`
/// starts with zenoh_config/router.json5 and stops at the end.
#[test]
fn lockstep_through_zenohd_with_clients_equals_in_process_exactly() {
    let router_at = format!("tcp/127.0.0.1:{}", ports(4));
    lockstep_equals_in_process(
        "routed",
        5,
        CLIENT,
        &["--router", &router_at, "--router-config", ROUTER],
    );
}

/// The two traces have the same signals and equal values at zero tolerance (`spinal compare` semantics), and
/// neither is cut short.
fn assert_traces_equal(reference: &Path, lockstep: &Path) {
    let (a, cut_a) = read_trace(reference).unwrap();
    let (b, cut_b) = read_trace(lockstep).unwrap();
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
}

fn lockstep_equals_in_process(name: &str, slot: u16, config: &str, extra: &[&str]) {
    let dir = scratch(name);
    let scenario = short_scenario(&dir, "short", 0.5);
    let reference = dir.join("run.mcap");
    let lockstep = dir.join("lockstep.mcap");
    in_process(&scenario, &reference);

    let status = launch(name, ports(slot), &scenario, &lockstep)
        .args(extra)
        .args(["--config", config])
        .status()
        .unwrap();
    assert!(status.success(), "spinal launch failed: {status}");

    assert_traces_equal(&reference, &lockstep);
}

#[test]
fn garbage_on_every_subscribed_key_is_dropped_and_the_trace_stays_exact() {
    use zenoh::Wait;

    let dir = scratch("garbage");
    let scenario = short_scenario(&dir, "short", 0.5);
    let reference = dir.join("run.mcap");
    let lockstep = dir.join("lockstep.mcap");
    in_process(&scenario, &reference);
    let port = ports(2);
    let robot = "garbage";
    let launch = launch_for_probe(launch(robot, port, &scenario, &lockstep));

    let session = probe_session(port, 5);
    let probe = SensorProbe::join(&session, robot);
    // Mid-run: a real sensors envelope of period 10.
    let real = probe.period(10);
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
        "parameters/changed",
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
        ("vestibular", &["sensors", "events", "parameters/changed"]),
        (
            "cpg",
            &[
                "sensors",
                "attitude",
                "reflex/feedback",
                "events",
                "parameters/changed",
            ],
        ),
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

    assert_traces_equal(&reference, &lockstep);
}

/// `Commands_0` with the period's own header but data that does not decode, queued at the plant before step 0 (so
/// it comes before the reflex's): the plant ends the run at once, naming the key and the JSON error. Such a
/// message comes from a broken producer (the ACL of the secured set lets only the reflex put commands; a NaN
/// torque is written as `null`, which no f64 decodes from), whose commands would not come again: the plant used to
/// drop it and wait, until the timeout ("no commands for 60s: a peer is gone"). Here, where the reflex's own
/// Commands_0 follows, the old plant took that one and the run went on. Garbage that is no period's message
/// goes on being dropped (the test above), and so does another robot's.
#[test]
fn malformed_commands_of_the_awaited_period_end_the_run_at_once() {
    use std::time::Duration;
    use zenoh::Wait;

    let dir = scratch("bad-commands");
    let scenario = short_scenario(&dir, "short", 0.5);
    let port = ports(9);
    let robot = "badcommands";
    let launch = launch_for_probe(launch(robot, port, &scenario, &dir.join("lockstep.mcap")));
    let session = probe_session(port, 5);
    // The plant subscribes before it declares its token: once the token is seen, the plant gets what is put.
    let plant = session
        .liveliness()
        .declare_subscriber(format!("spinal/{robot}/alive/plant"))
        .history(true)
        .wait()
        .unwrap();
    plant
        .recv_timeout(Duration::from_secs(60))
        .unwrap()
        .expect("the plant is up");
    let key = format!("spinal/{robot}/commands");
    let bad = serde_json::json!({
        "schema": "spinal.Commands", "version": spinal_msgs::SCHEMA_VERSION, "robot": robot, "seq": 0,
        "data": {"time": "not a number"}
    });
    // Another robot's commands of period 0 are not this run's: dropped, and the run would go on.
    let mut strangers = bad.clone();
    strangers["robot"] = "r2".into();
    session
        .put(&key, serde_json::to_vec(&strangers).unwrap())
        .wait()
        .unwrap();
    session
        .put(&key, serde_json::to_vec(&bad).unwrap())
        .wait()
        .unwrap();
    let _probe = SensorProbe::join(&session, robot);
    let out = launch.wait_with_output().unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the run went on:\n{log}");
    assert!(
        log.contains(&format!(
            "the run stopped early: the commands of period 0 on {key} were dropped as malformed data: "
        )),
        "{log}"
    );
    assert!(
        log.contains(&format!(
            "dropped a wrong robot message on {key} (robot 'r2', not '{robot}')"
        )),
        "{log}"
    );
    // Ended by the malformed commands, not by the nodes' timeout after a peer went quiet.
    assert!(!log.contains("a peer is gone"), "{log}");
}

/// Waits (on the liveliness events, not a clock) until `nodes` have their `ready` tokens up.
fn wait_ready(session: &zenoh::Session, robot: &str, nodes: &[&str]) {
    use std::collections::BTreeSet;
    use std::time::Duration;
    use zenoh::Wait;
    let sub = session
        .liveliness()
        .declare_subscriber(format!("spinal/{robot}/ready/*"))
        .history(true)
        .wait()
        .unwrap();
    let mut up = BTreeSet::new();
    while !nodes.iter().all(|n| up.contains(*n)) {
        let sample = sub
            .recv_timeout(Duration::from_secs(60))
            .unwrap()
            .unwrap_or_else(|| panic!("{nodes:?} not ready in 60 s (up: {up:?})"));
        if sample.kind() == zenoh::sample::SampleKind::Put
            && let Some(name) = sample.key_expr().as_str().rsplit('/').next()
        {
            up.insert(name.to_string());
        }
    }
}

/// One get: the single reply's JSON, `Ok` for a reply, `Err` for an error reply.
fn get_json(
    session: &zenoh::Session,
    selector: &str,
    payload: Option<&str>,
) -> Result<serde_json::Value, serde_json::Value> {
    use std::time::Duration;
    use zenoh::Wait;
    let mut get = session.get(selector).timeout(Duration::from_secs(10));
    if let Some(p) = payload {
        get = get.payload(p.as_bytes().to_vec());
    }
    let replies: Vec<_> = get.wait().unwrap().iter().collect();
    assert_eq!(replies.len(), 1, "{selector}: {} replies", replies.len());
    match replies[0].result() {
        Ok(s) => Ok(serde_json::from_slice(&s.payload().to_bytes()).unwrap()),
        Err(e) => Err(serde_json::from_slice(&e.payload().to_bytes()).unwrap()),
    }
}

#[test]
fn parameters_are_read_and_set_at_run_time_by_dotted_key() {
    use zenoh::Wait;

    let dir = scratch("parameters");
    let scenario = short_scenario(&dir, "short", 0.2);
    let port = ports(3);
    let robot = "params";
    let launch = launch_for_probe(launch(robot, port, &scenario, &dir.join("launch.mcap")));
    let session = probe_session(port, 5);
    // The plant waits for the probe: the controller nodes are up and serving before step 0.
    wait_ready(&session, robot, &["vestibular", "cpg", "reflex"]);
    let params = format!("spinal/{robot}/parameters");
    let gain = "reflex.spring_damper.fore.knee_c_gain";

    let all = get_json(&session, &params, None).unwrap();
    let before = all["reflex"]["spring_damper"]["fore"]["knee_c_gain"]
        .as_f64()
        .unwrap();
    assert_ne!(before, 20.0);
    assert!(
        all["vestibular"]["filter"]["crossover"].is_number(),
        "{all}"
    );

    // Set by payload.
    let set = get_json(&session, &params, Some(&format!("{gain}=20"))).unwrap();
    assert_eq!(set, serde_json::json!({"key": gain, "value": 20.0}));
    let all = get_json(&session, &params, None).unwrap();
    assert_eq!(all["reflex"]["spring_damper"]["fore"]["knee_c_gain"], 20.0);

    // Set by selector parameters; the change reaches the vestibular node's own copy.
    let crossover = "vestibular.filter.crossover";
    let set = get_json(&session, &format!("{params}?{crossover}=0.75"), None).unwrap();
    assert_eq!(set["value"], 0.75);
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    loop {
        let copy = get_json(&session, &format!("{params}/vestibular"), None).unwrap();
        if copy["vestibular"]["filter"]["crossover"] == 0.75 {
            break;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "not propagated: {copy}"
        );
    }

    // Refused, by key and reason; nothing changed.
    let cases = [
        (format!("{gain}=-1"), gain, "must be"),
        (format!("{gain}=\"stiff\""), gain, "expected f64"),
        (
            "reflex.no_such.gain=1".to_string(),
            "reflex.no_such.gain",
            "no such parameter",
        ),
        (
            "knee_c_gain".to_string(),
            "knee_c_gain",
            "expected KEY=VALUE",
        ),
    ];
    for (request, key, reason) in &cases {
        let e = get_json(&session, &params, Some(request)).unwrap_err();
        assert_eq!(e["key"], *key, "{request}: {e}");
        assert!(
            e["reason"].as_str().unwrap().contains(reason),
            "{request}: {e}"
        );
        assert!(e["error"].as_str().unwrap().contains(key), "{request}: {e}");
    }
    let all = get_json(&session, &params, None).unwrap();
    assert_eq!(all["reflex"]["spring_damper"]["fore"]["knee_c_gain"], 20.0);

    // The run then goes ahead and ends normally.
    let _token = session
        .liveliness()
        .declare_token(format!("spinal/{robot}/alive/probe"))
        .wait()
        .unwrap();
    let out = launch.wait_with_output().unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "spinal launch failed:\n{log}");
    assert!(
        log.contains(&format!("[cpg] cpg: parameters: set {crossover} = 0.75")),
        "{log}"
    );
}

const SECURE_ROUTER: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../zenoh_config/secure/router.json5"
);
const SECURE_CLIENT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../zenoh_config/secure/client.json5"
);

/// A CA and, signed by it, a certificate and key per name in `dir` (`ca.pem`, `<name>.pem`, `<name>.key`), the
/// common name the name, valid for 127.0.0.1 and localhost. Made per run: no private key is committed.
fn make_certificates(dir: &Path, names: &[&str]) {
    use rcgen::{BasicConstraints, CertificateParams, DnType, IsCa, Issuer, KeyPair};
    std::fs::create_dir_all(dir).unwrap();
    let mut ca = CertificateParams::new(Vec::<String>::new()).unwrap();
    ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca.distinguished_name
        .push(DnType::CommonName, "spinal test CA");
    let ca_key = KeyPair::generate().unwrap();
    let ca_cert = ca.self_signed(&ca_key).unwrap();
    std::fs::write(dir.join("ca.pem"), ca_cert.pem()).unwrap();
    let issuer = Issuer::new(ca, ca_key);
    for name in names {
        let mut p =
            CertificateParams::new(vec!["127.0.0.1".to_string(), "localhost".to_string()]).unwrap();
        p.distinguished_name.push(DnType::CommonName, *name);
        let key = KeyPair::generate().unwrap();
        let cert = p.signed_by(&key, &issuer).unwrap();
        std::fs::write(dir.join(format!("{name}.pem")), cert.pem()).unwrap();
        std::fs::write(dir.join(format!("{name}.key")), key.serialize_pem()).unwrap();
    }
}

/// A client session of the secured router as `user`, with the certificate `tls.1` of the directory `tls.0` (or
/// none), failing fast instead of retrying.
fn secure_client(
    router_at: &str,
    user: &str,
    password: &str,
    tls: (&Path, Option<&str>),
) -> zenoh::Result<zenoh::Session> {
    use zenoh::Wait;
    let mut config = zenoh::Config::from_file(SECURE_CLIENT).unwrap();
    let json = |v: &str| serde_json::to_string(v).unwrap();
    let path = |f: String| json(&tls.0.join(f).display().to_string());
    config
        .insert_json5("connect/endpoints", &format!("[{}]", json(router_at)))
        .unwrap();
    config.insert_json5("connect/timeout_ms", "5000").unwrap();
    config
        .insert_json5("connect/exit_on_failure", "true")
        .unwrap();
    config
        .insert_json5("transport/auth/usrpwd/user", &json(user))
        .unwrap();
    config
        .insert_json5("transport/auth/usrpwd/password", &json(password))
        .unwrap();
    config
        .insert_json5(
            "transport/link/tls/root_ca_certificate",
            &path("ca.pem".into()),
        )
        .unwrap();
    if let Some(name) = tls.1 {
        config
            .insert_json5(
                "transport/link/tls/connect_certificate",
                &path(format!("{name}.pem")),
            )
            .unwrap();
        config
            .insert_json5(
                "transport/link/tls/connect_private_key",
                &path(format!("{name}.key")),
            )
            .unwrap();
    }
    zenoh::open(config).wait()
}

/// A TLS client that offers no certificate at all.
fn secure_client_without_mtls(
    router_at: &str,
    user: &str,
    password: &str,
    tls: &Path,
) -> zenoh::Result<zenoh::Session> {
    use zenoh::Wait;
    let mut config = zenoh::Config::from_file(SECURE_CLIENT).unwrap();
    let json = |v: &str| serde_json::to_string(v).unwrap();
    config
        .insert_json5("connect/endpoints", &format!("[{}]", json(router_at)))
        .unwrap();
    config.insert_json5("connect/timeout_ms", "5000").unwrap();
    config
        .insert_json5("connect/exit_on_failure", "true")
        .unwrap();
    config
        .insert_json5("transport/link/tls/enable_mtls", "false")
        .unwrap();
    config
        .insert_json5("transport/auth/usrpwd/user", &json(user))
        .unwrap();
    config
        .insert_json5("transport/auth/usrpwd/password", &json(password))
        .unwrap();
    config
        .insert_json5(
            "transport/link/tls/root_ca_certificate",
            &json(&tls.join("ca.pem").display().to_string()),
        )
        .unwrap();
    zenoh::open(config).wait()
}

/// The secured set: TLS with mTLS, user/password on every node and the ACL under which only the reflex node may
/// put on the commands and the parameter changes, and only the operator may query the parameters. The lock-step
/// run through it still equals the in-process one; a wrong password, an unknown user, no client certificate and a
/// certificate of another CA are refused; the probe's puts on `events` reach the nodes while its puts on
/// `commands` and `parameters/changed` and its set of a parameter are stopped at the router, and the operator
/// reads the parameters.
#[test]
fn secured_router_authenticates_nodes_and_only_reflex_may_put_commands() {
    use zenoh::Wait;

    let dir = scratch("secure");
    let scenario = short_scenario(&dir, "short", 0.5);
    let reference = dir.join("run.mcap");
    let lockstep = dir.join("lockstep.mcap");
    in_process(&scenario, &reference);
    // Passwords of this run only, never committed.
    let seed = std::process::id();
    let users = [
        "plant",
        "vestibular",
        "cpg",
        "reflex",
        "recorder",
        "probe",
        "operator",
    ];
    let lines: Vec<String> = users
        .iter()
        .enumerate()
        .map(|(i, u)| format!("{u}:pw-{seed}-{i}-{u}"))
        .collect();
    let credentials = dir.join("credentials.txt");
    std::fs::write(&credentials, lines.join("\n") + "\n").unwrap();
    let password = |u: &str| {
        format!(
            "pw-{seed}-{}-{u}",
            users.iter().position(|x| *x == u).unwrap()
        )
    };

    let tls = dir.join("tls");
    // A certificate for the router and for every user.
    make_certificates(&tls, &[&["router"][..], &users].concat());
    let rogue = dir.join("rogue");
    make_certificates(&rogue, &["probe"]);
    std::fs::copy(tls.join("ca.pem"), rogue.join("trusted-ca.pem")).unwrap();

    let router_at = format!("tls/127.0.0.1:{}", ports(6));
    // zenohd started here rather than by `spinal launch`: the refusals are shown before the deployment runs.
    let mut router = Command::new("zenohd")
        .args(
            zenohd_args(
                Path::new(SECURE_ROUTER),
                &router_at,
                Some(&credentials),
                Some(&tls),
            )
            .unwrap(),
        )
        .spawn()
        .expect("zenohd on the PATH (.ci/run installs it)");
    let result = std::panic::catch_unwind(|| {
        // Every credential right: a session (the router is up). Then each one wrong in turn: none.
        let pw = password("probe");
        secure_client(&router_at, "probe", &pw, (&tls, Some("probe")))
            .expect("the probe with its password and certificate")
            .close()
            .wait()
            .unwrap();
        assert!(secure_client(&router_at, "probe", "wrong", (&tls, Some("probe"))).is_err());
        assert!(secure_client(&router_at, "intruder", "x", (&tls, Some("probe"))).is_err());
        // The client's own TLS set-up is whole (enable_mtls off on its side): the router refuses it.
        let no_cert = secure_client_without_mtls(&router_at, "probe", &pw, &tls);
        assert!(no_cert.is_err(), "no client certificate");
        // A certificate of another CA (the client itself trusts the router's CA).
        std::fs::copy(rogue.join("trusted-ca.pem"), rogue.join("ca.pem")).unwrap();
        assert!(
            secure_client(&router_at, "probe", &pw, (&rogue, Some("probe"))).is_err(),
            "a certificate of another CA"
        );

        let robot = "secure";
        let launch = {
            let mut c = launch(robot, ports(7), &scenario, &lockstep);
            c.args(["--config", SECURE_CLIENT, "--router", &router_at])
                .arg("--credentials")
                .arg(&credentials)
                .arg("--tls")
                .arg(&tls);
            launch_for_probe(c)
        };
        let session = secure_client(&router_at, "probe", &pw, (&tls, Some("probe"))).unwrap();
        // Before step 0 (the run waits for the probe's token), with the controller nodes serving their
        // parameters: the probe may not set one, neither by a query (stopped at the router: no reply at all) ...
        wait_ready(&session, robot, &["vestibular", "cpg", "reflex"]);
        let params = format!("spinal/{robot}/parameters");
        let replies: Vec<_> = session
            .get(&params)
            .payload(b"reflex.spring_damper.fore.knee_c_gain=20".to_vec())
            .timeout(std::time::Duration::from_secs(2))
            .wait()
            .unwrap()
            .iter()
            .collect();
        assert!(replies.is_empty(), "the probe's set was answered");
        // ... nor by a change put straight to the copies of the cpg and vestibular nodes (a τ the run would show).
        let change = serde_json::json!({
            "schema": "spinal.ParameterChange", "version": spinal_msgs::SCHEMA_VERSION, "robot": robot,
            "seq": 0, "data": {"key": "cpg.oscillator.tau", "value": "0.05"}
        });
        session
            .put(
                format!("{params}/changed"),
                serde_json::to_vec(&change).unwrap(),
            )
            .wait()
            .unwrap();
        // The operator, by user name and certificate, may read them.
        let operator = secure_client(
            &router_at,
            "operator",
            &password("operator"),
            (&tls, Some("operator")),
        )
        .expect("the operator with its password and certificate");
        let all = get_json(&operator, &params, None).expect("the parameters");
        assert!(
            all["reflex"]["spring_damper"]["fore"]["knee_c_gain"].is_number(),
            "{all}"
        );
        let probe = SensorProbe::join(&session, robot);
        probe.period(10);
        for suffix in ["commands", "events"] {
            for _ in 0..3 {
                session
                    .put(format!("spinal/{robot}/{suffix}"), b"\x00garbage{".to_vec())
                    .wait()
                    .unwrap();
            }
        }
        let out = launch.wait_with_output().unwrap();
        let log = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "spinal launch failed:\n{log}");
        // The allowed puts arrived (the probe did reach the nodes) ...
        assert!(
            log.contains(&format!(
                "[recorder] recorder: dropped a malformed message on spinal/{robot}/events"
            )),
            "{log}"
        );
        // ... the commands did not, at the plant or the recorder, nor the parameter change (and the trace, below,
        // equals the in-process run's: nothing was set).
        assert!(
            !log.contains(&format!("malformed message on spinal/{robot}/commands")),
            "a non-reflex put on commands got through:\n{log}"
        );
        assert!(
            !log.contains("parameters: set"),
            "a non-reflex parameter change got through:\n{log}"
        );
        assert_traces_equal(&reference, &lockstep);
    });
    assert!(router.try_wait().unwrap().is_none(), "the router exited");
    router.kill().unwrap();
    router.wait().unwrap();
    if let Err(panic) = result {
        std::panic::resume_unwind(panic);
    }
}

/// The scenario's `[[event]]`s act across the processes exactly as in process: an upper-level input and a switched
/// parameter (controller-side nodes), a push and a load (the plant; the recorder's ground truth carries the load).
#[test]
fn lockstep_with_scheduled_events_equals_in_process_exactly() {
    let dir = scratch("events");
    let short = short_scenario(&dir, "short", 0.5);
    let mut text = std::fs::read_to_string(&short).unwrap();
    text.push_str(
        r#"
[[event]]
at = 0.1
speed = 2.5  # G5, tekken2-trot's speed command
[[event]]
at = 0.15
switch = { key = "reflex.stretch_reflex.enabled", value = false }
[[event]]
at = 0.2
push = { force = [0.0, 15.0, 0.0], duration = 0.05 }
[[event]]
at = 0.3
load = { mass = 0.4, position = [0.05, 0.0, 0.03] }
"#,
    );
    let scenario = dir.join("events.toml");
    std::fs::write(&scenario, text).unwrap();
    let reference = dir.join("run.mcap");
    let lockstep = dir.join("lockstep.mcap");
    in_process(&scenario, &reference);
    let status = launch("events", ports(8), &scenario, &lockstep)
        .args(["--config", PEER])
        .status()
        .unwrap();
    assert!(status.success(), "spinal launch failed: {status}");
    assert_traces_equal(&reference, &lockstep);

    // The events did act: the same run without them differs.
    let without = dir.join("without.mcap");
    in_process(&short, &without);
    let (a, _) = read_trace(&reference).unwrap();
    let (b, _) = read_trace(&without).unwrap();
    assert!(!compare(&a, &b, Tolerance { abs: 0.0, rel: 0.0 }, None).pass);
}
