//! `spinal node …` and `spinal launch …`: the arguments and what they do, shared by the `spinal` binary and this
//! crate's own `spinal-zenoh-node` (the integration tests' binary).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use spinal_runner::Scenario;

use crate::keys::Keys;
use crate::nodes::{self, NodeSetup};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Role {
    Plant,
    Vestibular,
    Cpg,
    Reflex,
    /// Vestibular, cpg and reflex in one node (`Controller::step`).
    Controller,
    Recorder,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::Plant => crate::keys::PLANT,
            Role::Vestibular => crate::keys::VESTIBULAR,
            Role::Cpg => crate::keys::CPG,
            Role::Reflex => crate::keys::REFLEX,
            Role::Controller => crate::keys::CONTROLLER,
            Role::Recorder => crate::keys::RECORDER,
        }
    }
}

/// The nodes `spinal launch` starts, in the order they listen on PORT, PORT+1, …; each connects to those before it.
pub fn deployment(combined: bool) -> &'static [Role] {
    if combined {
        &[Role::Plant, Role::Controller, Role::Recorder]
    } else {
        &[
            Role::Plant,
            Role::Vestibular,
            Role::Cpg,
            Role::Reflex,
            Role::Recorder,
        ]
    }
}

pub use crate::nodes::Mode;

/// Options every node and the launcher share.
#[derive(Clone, Debug, clap::Args)]
pub struct Common {
    /// The robot id: the key expressions are `spinal/<ROBOT>/…`.
    #[arg(long, default_value = "r1")]
    pub robot: String,
    /// A zenoh config (JSON5); without one, the built-in copy of zenoh_config/peer.json5.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The scenario TOML; without one, the embedded default.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "lockstep")]
    pub mode: Mode,
    /// Seconds to wait for the peers before step 0, and for any message once running.
    #[arg(long, default_value_t = 30.0)]
    pub timeout: f64,
    /// More liveliness tokens (`spinal/<ROBOT>/alive/NAME`) the plant waits for before step 0 (repeatable).
    #[arg(long = "wait-for")]
    pub wait_for: Vec<String>,
    /// The controller as one node (`controller`) instead of the vestibular, cpg and reflex nodes.
    #[arg(long)]
    pub combined: bool,
    /// Real time: the plant's watchdog takes over when the newest commands answer sensors older than this, s.
    #[arg(long, default_value_t = 0.1)]
    pub stale_after: f64,
    /// Real time: the safe posture's stiffness toward the standing pose, N m/rad. As stiff as tekken2-trot's stance
    /// knees (21–33): at 10 the joints sag 0.2 rad under the trunk's weight.
    #[arg(long, default_value_t = 30.0)]
    pub safe_kp: f64,
    /// Real time: the safe posture's damping, N m s/rad (tekken2-trot's D gain).
    #[arg(long, default_value_t = 0.25)]
    pub safe_kd: f64,
    /// Real time: the niceness the recorder's working thread yields to (0 to 19; 0 keeps the others' priority).
    /// The recorder is off the control loop, and its work (restoring the plant's state, writing the trace) would
    /// otherwise take the CPU from the loop's nodes; it catches up when they wait.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(i32).range(0..=19))]
    pub recorder_nice: i32,
    /// A file of `user:password` lines: the node authenticates as the user named like itself (the secured set,
    /// zenoh_config/secure/).
    #[arg(long)]
    pub credentials: Option<PathBuf>,
    /// A directory with `ca.pem` and the node's `<node>.pem` / `<node>.key`: the node connects over TLS with its
    /// own certificate (mTLS; the secured set).
    #[arg(long)]
    pub tls: Option<PathBuf>,
}

impl Common {
    /// The checked numbers: `--timeout` and `--stale-after` as durations, the safe gains finite and >= 0.
    pub fn durations(&self) -> Result<(Duration, Duration), String> {
        for (flag, value) in [("--safe-kp", self.safe_kp), ("--safe-kd", self.safe_kd)] {
            if !value.is_finite() || value < 0.0 {
                return Err(format!("{flag} {value}: must be a finite number >= 0"));
            }
        }
        Ok((
            seconds("--timeout", self.timeout)?,
            seconds("--stale-after", self.stale_after)?,
        ))
    }
}

/// A flag's seconds as a duration: > 0 and within what a `Duration` holds (`Duration::from_secs_f64` panics on
/// infinity and past 2^64 s; NaN fails the comparison).
fn seconds(flag: &str, value: f64) -> Result<Duration, String> {
    let fail =
        || format!("{flag} {value}: must be a finite number of seconds > 0 (at most 1.8e19)");
    // Negated so that NaN is refused too.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(value > 0.0) {
        return Err(fail());
    }
    Duration::try_from_secs_f64(value).map_err(|_| fail())
}

#[derive(Clone, Debug, clap::Args)]
pub struct NodeArgs {
    pub role: Role,
    #[command(flatten)]
    pub common: Common,
    /// Endpoints to listen on (replace the config's), e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    pub listen: Vec<String>,
    /// Endpoints to connect to (replace the config's).
    #[arg(long)]
    pub connect: Vec<String>,
    /// Without --config: the built-in client config (zenoh_config/client.json5) instead of the peer one, for a
    /// node of a routed deployment (the peer config listens on tcp/127.0.0.1:7447, which the router or another
    /// node holds).
    #[arg(long)]
    pub client: bool,
    /// The recorder's MCAP trace. An existing file is refused (a recorder restarted on the trace of the one that
    /// was killed would wipe it) unless --force.
    #[arg(long, default_value = "lockstep.mcap")]
    pub out: PathBuf,
    /// The recorder overwrites an existing --out.
    #[arg(long)]
    pub force: bool,
}

#[derive(Clone, Debug, clap::Args)]
pub struct LaunchArgs {
    #[command(flatten)]
    pub common: Common,
    /// The recorder's MCAP trace.
    #[arg(long, default_value = "launch.mcap")]
    pub out: PathBuf,
    /// The first loopback port: the nodes listen on PORT, PORT+1, … in the order plant, vestibular, cpg, reflex,
    /// recorder (with --combined: plant, controller, recorder).
    #[arg(long, default_value_t = 7447)]
    pub port: u16,
    /// Route through this router instead of a peer mesh: every node connects to it alone and listens nowhere, as a
    /// client (without --config, the built-in zenoh_config/client.json5; a peer --config is refused).
    #[arg(long)]
    pub router: Option<String>,
    /// Start the router too: `zenohd` with this config (e.g. zenoh_config/router.json5), listening on --router,
    /// with the deployment's --credentials and --tls; stopped when the run ends.
    #[arg(long, requires = "router")]
    pub router_config: Option<PathBuf>,
}

/// The arguments of `zenohd`, the deployment's router (zenoh's own, `cargo install zenohd` of the workspace's
/// zenoh version, which .ci/run installs): `config` (a zenohd config: the same JSON5 schema as a session's),
/// listening on `listen` alone, checking the clients against the `user:password` lines of `credentials`, and with
/// `tls` (a directory with `ca.pem`, `router.pem`, `router.key`) serving TLS and accepting only clients whose
/// certificate that CA signed (mTLS).
pub fn zenohd_args(
    config: &Path,
    listen: &str,
    credentials: Option<&Path>,
    tls: Option<&Path>,
) -> Result<Vec<String>, String> {
    let mut settings = Vec::new();
    if let Some(file) = credentials {
        // Read once here so that a bad file is named now, not at the first client's connection.
        read_credentials(file)?;
        settings.push((
            "transport/auth/usrpwd/dictionary_file".to_string(),
            json(&file.display().to_string()),
        ));
    }
    if let Some(dir) = tls {
        settings.extend(tls_settings(dir, "router", "listen")?);
    }
    let mut args = vec![
        "--config".to_string(),
        config.display().to_string(),
        "--listen".to_string(),
        listen.to_string(),
    ];
    for (key, value) in settings {
        args.push(format!("--cfg={key}:{value}"));
    }
    Ok(args)
}

/// A string as a JSON5 value.
fn json(v: &str) -> String {
    serde_json::to_string(v).expect("strings serialize")
}

fn zenoh_config(
    path: Option<&Path>,
    client: bool,
    listen: &[String],
    connect: &[String],
) -> Result<zenoh::Config, String> {
    let mut config = match path {
        Some(p) => zenoh::Config::from_file(p).map_err(|e| format!("{}: {e}", p.display()))?,
        None if client => zenoh::Config::from_json5(crate::DEFAULT_CLIENT_CONFIG)
            .map_err(|e| format!("zenoh_config/client.json5: {e}"))?,
        None => zenoh::Config::from_json5(crate::DEFAULT_PEER_CONFIG)
            .map_err(|e| format!("zenoh_config/peer.json5: {e}"))?,
    };
    let list = |v: &[String]| serde_json::to_string(v).expect("string lists serialize");
    if !listen.is_empty() {
        config
            .insert_json5("listen/endpoints", &list(listen))
            .map_err(|e| format!("--listen: {e}"))?;
    }
    if !connect.is_empty() {
        config
            .insert_json5("connect/endpoints", &list(connect))
            .map_err(|e| format!("--connect: {e}"))?;
    }
    Ok(config)
}

/// The `user:password` lines of a credentials file.
fn read_credentials(file: &Path) -> Result<Vec<(String, String)>, String> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| format!("--credentials {}: cannot read: {e}", file.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            l.split_once(':')
                .map(|(u, p)| (u.to_string(), p.to_string()))
                .ok_or_else(|| {
                    format!(
                        "--credentials {} line {}: expected user:password",
                        file.display(),
                        i + 1
                    )
                })
        })
        .collect()
}

/// Sets the node's user (its name) and password from the credentials file.
fn authenticate(config: &mut zenoh::Config, file: &Path, user: &str) -> Result<(), String> {
    let password = read_credentials(file)?
        .into_iter()
        .find(|(u, _)| u == user)
        .map(|(_, p)| p)
        .ok_or_else(|| {
            format!(
                "--credentials {}: no line for user '{user}'",
                file.display()
            )
        })?;
    config
        .insert_json5("transport/auth/usrpwd/user", &json(user))
        .map_err(|e| format!("--credentials: {e}"))?;
    config
        .insert_json5("transport/auth/usrpwd/password", &json(&password))
        .map_err(|e| format!("--credentials: {e}"))
}

/// TLS with mutual authentication, as config keys and JSON5 values: `name`'s certificate and key from `dir` on
/// the `side` (`listen` for the router, `connect` for a node), and `ca.pem` to verify the other end by.
fn tls_settings(dir: &Path, name: &str, side: &str) -> Result<Vec<(String, String)>, String> {
    let file = |f: String| -> Result<String, String> {
        let path = dir.join(&f);
        if !path.is_file() {
            return Err(format!("--tls {}: no {f}", dir.display()));
        }
        Ok(json(&path.display().to_string()))
    };
    Ok([
        ("root_ca_certificate".to_string(), file("ca.pem".into())?),
        (format!("{side}_certificate"), file(format!("{name}.pem"))?),
        (format!("{side}_private_key"), file(format!("{name}.key"))?),
        ("enable_mtls".to_string(), "true".to_string()),
    ]
    .into_iter()
    .map(|(key, value)| (format!("transport/link/tls/{key}"), value))
    .collect())
}

fn scenario(path: Option<&Path>) -> Result<Scenario, String> {
    let s = match path {
        Some(p) => Scenario::load(p).map_err(|e| e.to_string())?,
        None => Scenario::default_scenario(),
    };
    // Simulated deadline misses are the in-process loop's model of this deployment's real ones: lock-step holds
    // every period's own commands, real time misses what it misses.
    if s.late_commands.is_some() {
        return Err(format!(
            "{}: late_commands: the in-process loop's model of real-time deadline misses; remove it to deploy",
            s.source
        ));
    }
    // The operator reads the plant's true pose and writes the controller's upper level: in the in-process loop
    // both are at hand, here they are two hosts' business.
    if s.operator.is_some() {
        return Err(format!(
            "{}: operator: the in-process loop's steering of the turn command along the course by the trunk's \
             pose; remove it to deploy (the upper level gives the turn)",
            s.source
        ));
    }
    Ok(s)
}

/// With `--router` every node is a client of the router: a peer config (also one that names no mode, zenoh's
/// default being peer) would have each node listen on its config's endpoints, all the same port.
fn refuse_peer_config_with_router(config: &Path) -> Result<(), String> {
    let c = zenoh::Config::from_file(config)
        .map_err(|e| format!("--config {}: {e}", config.display()))?;
    let mode = c.get_json("mode").unwrap_or_default();
    let mode = serde_json::from_str::<Option<String>>(&mode).ok().flatten();
    match mode.as_deref() {
        Some("client") => Ok(()),
        other => Err(format!(
            "--config {} is a {} config, but --router makes every node a client of the router: give a client \
             config (e.g. zenoh_config/client.json5) or leave --config out",
            config.display(),
            other.unwrap_or("peer (no mode given)")
        )),
    }
}

/// The recorder's `--out` unless it exists: it may be the readable trace of a recorder that was killed.
fn refuse_existing_trace(out: &Path, force: bool) -> Result<(), String> {
    if !force && out.exists() {
        return Err(format!(
            "--out {}: the file exists (perhaps the trace of a recorder that stopped); pass --force to \
             overwrite it, or give another --out",
            out.display()
        ));
    }
    Ok(())
}

/// `spinal node ROLE …`.
pub fn node(args: NodeArgs) -> Result<(), String> {
    let (timeout, stale_after) = args.common.durations()?;
    if args.role == Role::Recorder {
        refuse_existing_trace(&args.out, args.force)?;
    }
    let mut zenoh = zenoh_config(
        args.common.config.as_deref(),
        args.client,
        &args.listen,
        &args.connect,
    )?;
    if let Some(file) = &args.common.credentials {
        authenticate(&mut zenoh, file, args.role.name())?;
    }
    if let Some(dir) = &args.common.tls {
        for (key, value) in tls_settings(dir, args.role.name(), "connect")? {
            zenoh
                .insert_json5(&key, &value)
                .map_err(|e| format!("--tls: {key}: {e}"))?;
        }
    }
    let setup = NodeSetup {
        keys: Keys::new(&args.common.robot)?,
        scenario: scenario(args.common.scenario.as_deref())?,
        zenoh,
        timeout,
        wait_for: args.common.wait_for.clone(),
        combined: args.common.combined,
        mode: args.common.mode,
        recorder_nice: args.common.recorder_nice,
        watchdog: crate::watchdog::WatchdogConfig {
            stale_after,
            kp: args.common.safe_kp,
            kd: args.common.safe_kd,
        },
    };
    match args.role {
        Role::Plant => nodes::run_plant(&setup),
        Role::Vestibular => nodes::run_vestibular(&setup),
        Role::Cpg => nodes::run_cpg(&setup),
        Role::Reflex => nodes::run_reflex(&setup),
        Role::Controller => nodes::run_controller(&setup),
        Role::Recorder => nodes::run_recorder(&setup, &args.out),
    }
}

/// The topology `spinal launch` starts on loopback: every node listens on its own port and connects to the nodes
/// before it in [`deployment`] (peers do not route for each other: the links are a full mesh).
pub fn node_args(launch: &LaunchArgs, role: Role) -> Vec<String> {
    let ep = |i: usize| format!("tcp/127.0.0.1:{}", launch.port as usize + i);
    let c = &launch.common;
    let nodes = deployment(c.combined);
    let at = nodes.iter().position(|r| *r == role).unwrap_or(nodes.len());
    let mut a: Vec<String> = vec![
        "node".into(),
        role.name().into(),
        "--robot".into(),
        c.robot.clone(),
        "--mode".into(),
        match c.mode {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        }
        .into(),
        "--timeout".into(),
        c.timeout.to_string(),
    ];
    if let Some(p) = &c.config {
        a.extend(["--config".into(), p.display().to_string()]);
    }
    if let Some(p) = &c.scenario {
        a.extend(["--scenario".into(), p.display().to_string()]);
    }
    if c.combined {
        a.push("--combined".into());
    }
    if let Some(p) = &c.credentials {
        a.extend(["--credentials".into(), p.display().to_string()]);
    }
    if let Some(p) = &c.tls {
        a.extend(["--tls".into(), p.display().to_string()]);
    }
    if role == Role::Plant {
        for w in &c.wait_for {
            a.extend(["--wait-for".into(), w.clone()]);
        }
        for (flag, value) in [
            ("--stale-after", c.stale_after),
            ("--safe-kp", c.safe_kp),
            ("--safe-kd", c.safe_kd),
        ] {
            a.extend([flag.into(), value.to_string()]);
        }
    }
    match &launch.router {
        Some(router) => {
            a.extend(["--connect".into(), router.clone()]);
            if c.config.is_none() {
                a.push("--client".into());
            }
        }
        None => {
            a.extend(["--listen".into(), ep(at)]);
            for i in 0..at {
                a.extend(["--connect".into(), ep(i)]);
            }
        }
    }
    if role == Role::Recorder {
        // How long it takes late messages after the end, as the plant's patience with late commands.
        a.extend(["--stale-after".into(), c.stale_after.to_string()]);
        a.extend(["--out".into(), launch.out.display().to_string()]);
        a.extend(["--recorder-nice".into(), c.recorder_nice.to_string()]);
    }
    a
}

/// `spinal launch`: the nodes of [`deployment`] as child processes of `exe` (a binary with the `node` command),
/// after `zenohd` if the deployment starts its router, their output forwarded line by line behind their names;
/// when one fails the others are stopped, and the router goes when the nodes are done.
pub fn launch(args: LaunchArgs, exe: &Path) -> Result<(), String> {
    // The nodes would refuse them one by one; refused here before anything starts.
    args.common.durations()?;
    if args.router.is_some()
        && let Some(config) = &args.common.config
    {
        refuse_peer_config_with_router(config)?;
    }
    let nodes = deployment(args.common.combined);
    if args.port as usize + nodes.len() > u16::MAX as usize + 1 {
        return Err(format!(
            "--port {} leaves no room for {} ports",
            args.port,
            nodes.len()
        ));
    }
    // The launcher's --out is its own run's trace: a repeated launch replaces it (its recorder, like a restarted
    // one, refuses an existing file).
    match std::fs::remove_file(&args.out) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => {
            return Err(format!(
                "--out {}: cannot remove the earlier trace: {e}",
                args.out.display()
            ));
        }
    }
    let mut forwarders = Vec::new();
    let mut router = match (&args.router_config, &args.router) {
        (Some(config), Some(listen)) => {
            let c = &args.common;
            let mut zenohd = Command::new("zenohd");
            zenohd.args(zenohd_args(
                config,
                listen,
                c.credentials.as_deref(),
                c.tls.as_deref(),
            )?);
            Some(spawn("zenohd", zenohd, &mut forwarders).map_err(|e| {
                format!(
                    "cannot start zenohd: {e} (it is `cargo install zenohd --locked --version V`, V the zenoh \
                     version of Cargo.lock; .ci/run installs it)"
                )
            })?)
        }
        _ => None,
    };
    let mut children: Vec<(Role, Child)> = Vec::new();
    for &role in nodes {
        let mut node = Command::new(exe);
        node.args(node_args(&args, role));
        match spawn(role.name(), node, &mut forwarders) {
            Ok(child) => children.push((role, child)),
            Err(e) => {
                stop(children.iter_mut().map(|(_, c)| c).chain(router.as_mut()));
                return Err(format!("cannot start the {} node: {e}", role.name()));
            }
        }
    }
    // Wait for all the nodes; the first failure (or the router's exit) stops the rest.
    let mut failure = None;
    let mut running: Vec<bool> = vec![true; children.len()];
    while running.iter().any(|r| *r) {
        for (i, (role, child)) in children.iter_mut().enumerate() {
            if !running[i] {
                continue;
            }
            match child.try_wait() {
                Ok(Some(status)) => {
                    running[i] = false;
                    if !status.success() && failure.is_none() {
                        failure = Some(format!("the {} node failed ({status})", role.name()));
                    }
                }
                Ok(None) => {}
                Err(e) => {
                    running[i] = false;
                    failure.get_or_insert(format!("the {} node: {e}", role.name()));
                }
            }
        }
        if let Some(r) = router.as_mut()
            && let Ok(Some(status)) = r.try_wait()
        {
            failure.get_or_insert(format!("the router (zenohd) exited ({status})"));
        }
        if failure.is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    if failure.is_some()
        && let Some((_, recorder)) = children.iter_mut().find(|(r, _)| *r == Role::Recorder)
    {
        finish_recorder(recorder);
    }
    stop(children.iter_mut().map(|(_, c)| c).chain(router.as_mut()));
    for f in forwarders {
        let _ = f.join();
    }
    match failure {
        Some(f) => Err(f),
        None => {
            println!("trace      {}", args.out.display());
            Ok(())
        }
    }
}

/// Starts one process of the deployment, its stdout and stderr forwarded line by line behind `name`.
fn spawn(
    name: &'static str,
    mut command: Command,
    forwarders: &mut Vec<std::thread::JoinHandle<()>>,
) -> std::io::Result<Child> {
    let mut child = command
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()?;
    let streams: [(Option<Box<dyn std::io::Read + Send>>, bool); 2] = [
        (child.stdout.take().map(|s| Box::new(s) as _), false),
        (child.stderr.take().map(|s| Box::new(s) as _), true),
    ];
    for (stream, is_stderr) in streams {
        if let Some(s) = stream {
            forwarders.push(std::thread::spawn(move || {
                for line in BufReader::new(s).lines().map_while(Result::ok) {
                    if is_stderr {
                        eprintln!("[{name}] {line}");
                    } else {
                        println!("[{name}] {line}");
                    }
                }
            }));
        }
    }
    Ok(child)
}

/// How long a failed deployment's recorder gets to finish its trace before it is killed.
const RECORDER_GRACE: Duration = Duration::from_secs(5);

/// Asks a recorder that still runs to finish its trace (SIGTERM; the run that failed is the one whose trace is
/// wanted whole) and waits for it up to [`RECORDER_GRACE`]; [`stop`] kills it after that.
fn finish_recorder(recorder: &mut Child) {
    if !matches!(recorder.try_wait(), Ok(None)) {
        return;
    }
    #[cfg(unix)]
    // SAFETY: kill(2) on our own child's pid reads no memory of ours.
    unsafe {
        libc::kill(recorder.id() as libc::pid_t, libc::SIGTERM);
    }
    let start = std::time::Instant::now();
    while start.elapsed() < RECORDER_GRACE {
        if !matches!(recorder.try_wait(), Ok(None)) {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    eprintln!(
        "the recorder did not finish its trace within {RECORDER_GRACE:?}: killed, the trace may lack its tail"
    );
}

/// Kills what still runs (the nodes that finished are only reaped).
fn stop<'c>(children: impl Iterator<Item = &'c mut Child>) {
    for c in children {
        let _ = c.kill();
        let _ = c.wait();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        common: Common,
    }

    fn durations(args: &[&str]) -> Result<(Duration, Duration), String> {
        let cli = Cli::try_parse_from(std::iter::once("node").chain(args.iter().copied()))
            .map_err(|e| e.to_string())?;
        cli.common.durations()
    }

    #[test]
    fn the_defaults_are_durations() {
        assert_eq!(
            durations(&[]),
            Ok((Duration::from_secs(30), Duration::from_secs_f64(0.1)))
        );
        assert_eq!(
            durations(&["--timeout", "0.5", "--stale-after", "2"]),
            Ok((Duration::from_millis(500), Duration::from_secs(2)))
        );
    }

    /// `inf` passed `> 0` and 1e20 passed `is_finite`, and both then panicked in `Duration::from_secs_f64`.
    #[test]
    fn seconds_a_duration_cannot_hold_are_refused_by_name() {
        for (flag, value) in [
            ("--timeout", "inf"),
            ("--timeout", "1e20"),
            ("--timeout", "NaN"),
            ("--timeout", "0"),
            ("--timeout", "-1"),
            ("--stale-after", "1e20"),
            ("--stale-after", "inf"),
            ("--stale-after", "0"),
            ("--stale-after", "nan"),
        ] {
            let e = durations(&[&format!("{flag}={value}")]).expect_err(&format!("{flag} {value}"));
            assert!(
                e.starts_with(&format!("{flag} ")) && e.contains("seconds > 0"),
                "{flag} {value}: {e}"
            );
        }
    }

    /// The in-process loop's models of what a deployment does for real are refused by name before any node starts:
    /// simulated deadline misses, and the operator who steers by the plant's true pose.
    #[test]
    fn a_scenario_with_the_in_process_loops_models_is_refused_by_key() {
        let dir =
            std::env::temp_dir().join(format!("spinal-zenoh-scenario-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let base =
            "name = \"x\"\nrobot = \"tekken2\"\npreset = \"tekken2-low-trot\"\nduration = 1.0\n";
        for (key, line) in [
            ("late_commands", "late_commands = { fraction = 0.1 }\n"),
            ("operator", "operator = { heading_gain = 0.05 }\n"),
        ] {
            let file = dir.join(format!("{key}.toml"));
            std::fs::write(&file, format!("{base}{line}")).unwrap();
            let e = scenario(Some(&file)).unwrap_err();
            assert!(e.contains(&format!("{}: {key}: ", file.display())), "{e}");
            assert!(e.contains("remove it to deploy"), "{e}");
        }
        let plain = dir.join("plain.toml");
        std::fs::write(&plain, base).unwrap();
        assert!(scenario(Some(&plain)).is_ok());
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A restarted recorder would truncate the trace its killed predecessor left: refused by name, unless
    /// --force.
    #[test]
    fn the_recorder_refuses_an_existing_trace_unless_forced() {
        let dir = std::env::temp_dir().join(format!("spinal-zenoh-refuse-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("kept.mcap");
        assert!(refuse_existing_trace(&out, false).is_ok());
        std::fs::write(&out, b"a trace").unwrap();
        let e = refuse_existing_trace(&out, false).unwrap_err();
        assert!(e.starts_with("--out ") && e.contains("--force"), "{e}");
        assert!(refuse_existing_trace(&out, true).is_ok());
        assert_eq!(std::fs::read(&out).unwrap(), b"a trace");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// `--router` without `--config` gives the nodes the built-in client config, which listens nowhere; a peer
    /// config with `--router` is refused naming the flag.
    #[test]
    fn a_routed_launch_makes_clients_and_refuses_a_peer_config() {
        #[derive(Parser)]
        struct Launch {
            #[command(flatten)]
            launch: LaunchArgs,
        }
        let parse = |extra: &[&str]| {
            Launch::try_parse_from(
                ["launch", "--router", "tcp/127.0.0.1:7999"]
                    .iter()
                    .chain(extra),
            )
            .unwrap()
            .launch
        };
        let args = node_args(&parse(&[]), Role::Cpg);
        assert!(args.contains(&"--client".to_string()), "{args:?}");
        assert!(!args.contains(&"--listen".to_string()), "{args:?}");
        let config = zenoh_config(None, true, &[], &["tcp/127.0.0.1:7999".into()]).unwrap();
        assert_eq!(config.get_json("mode").unwrap(), "\"client\"");
        // The listen endpoints are per mode: a client's, none.
        let listen: serde_json::Value =
            serde_json::from_str(&config.get_json("listen/endpoints").unwrap()).unwrap();
        assert!(
            listen
                .get("client")
                .is_none_or(|e| e == &serde_json::json!([])),
            "{listen}"
        );

        let dir = std::env::temp_dir().join(format!("spinal-zenoh-router-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let peer = dir.join("peer.json5");
        std::fs::write(&peer, crate::DEFAULT_PEER_CONFIG).unwrap();
        let e = refuse_peer_config_with_router(&peer).unwrap_err();
        assert!(e.contains("--router") && e.contains("a peer config"), "{e}");
        let unnamed = dir.join("unnamed.json5");
        std::fs::write(&unnamed, "{}").unwrap();
        assert!(
            refuse_peer_config_with_router(&unnamed)
                .unwrap_err()
                .contains("no mode given")
        );
        let client = dir.join("client.json5");
        std::fs::write(&client, crate::DEFAULT_CLIENT_CONFIG).unwrap();
        assert!(refuse_peer_config_with_router(&client).is_ok());
        let with_config = parse(&["--config", client.to_str().unwrap()]);
        assert!(!node_args(&with_config, Role::Cpg).contains(&"--client".to_string()));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn safe_gains_must_be_finite_and_not_negative() {
        assert!(durations(&["--safe-kp", "0", "--safe-kd", "0"]).is_ok());
        for (flag, value) in [
            ("--safe-kp", "-1"),
            ("--safe-kd", "inf"),
            ("--safe-kp", "nan"),
        ] {
            let e = durations(&[&format!("{flag}={value}")]).expect_err(flag);
            assert!(e.starts_with(flag), "{e}");
        }
    }
}
