//! What the integration tests share: the node binary, a scratch directory and ports per test, the default scenario
//! cut short, `spinal launch` of a deployment, the processes a test starts (reaped however it ends), and a probe
//! session on its peer mesh.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;

use spinal_zenoh::cli::{Common, LaunchArgs, Mode, Role, node_args};

pub const EXE: &str = env!("CARGO_BIN_EXE_spinal-zenoh-node");

pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("spinal-zenoh-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A scratch directory under the target's temporary directory, removed when the test ends, passed or failed.
#[allow(dead_code)] // each test binary compiles this module; not every one uses every helper
pub struct Scratch(PathBuf);

#[allow(dead_code)]
pub fn scratch(name: &str) -> Scratch {
    Scratch(temp_dir(name))
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A process the test started, killed and reaped when the test ends, passed or failed: a node left running would
/// hold its ports until its own timeout, and one the test stopped (SIGSTOP) would never time out, so it is sent
/// SIGCONT before the kill.
#[allow(dead_code)]
pub struct Reaped(Option<Child>);

#[allow(dead_code)]
impl Reaped {
    pub fn new(child: Child) -> Reaped {
        Reaped(Some(child))
    }

    /// Waits for the process to end by itself and takes what it wrote to its piped outputs.
    pub fn wait_with_output(mut self) -> std::io::Result<Output> {
        self.0.take().unwrap().wait_with_output()
    }
}

impl std::ops::Deref for Reaped {
    type Target = Child;
    fn deref(&self) -> &Child {
        self.0.as_ref().unwrap()
    }
}

impl std::ops::DerefMut for Reaped {
    fn deref_mut(&mut self) -> &mut Child {
        self.0.as_mut().unwrap()
    }
}

impl Drop for Reaped {
    fn drop(&mut self) {
        if let Some(mut child) = self.0.take()
            && let Ok(None) = child.try_wait()
        {
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGCONT) };
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// A loopback port range of this test's own, `slot` apart per test: 16 slots per test process, room for 8 nodes
/// each. All of it lies below Linux's ephemeral range (32768 and up), where the kernel hands out the local ports of
/// outgoing connections: a node that listened up there once found its port taken by another test's connection
/// ("Address already in use"). Tests of other runs may be listening too: the range starts at the block the
/// process id picks, or the next whose every port can be bound now.
pub fn ports(slot: u16) -> u16 {
    assert!(slot < 16, "port slot {slot} is past this process's range");
    const FIRST: u16 = 20000;
    const PER_PROCESS: u16 = 128;
    const PROCESSES: u16 = (EPHEMERAL_START - FIRST) / PER_PROCESS;
    static BASE: OnceLock<u16> = OnceLock::new();
    let base = *BASE.get_or_init(|| {
        let free = |base: u16| {
            (base..base + PER_PROCESS)
                .all(|p| std::net::TcpListener::bind(("127.0.0.1", p)).is_ok())
        };
        let picked = (std::process::id() % PROCESSES as u32) as u16;
        (0..PROCESSES)
            .map(|i| FIRST + (picked + i) % PROCESSES * PER_PROCESS)
            .find(|&b| free(b))
            .expect("no free block of test ports below the ephemeral range")
    });
    base + slot * 8
}

/// Linux's default `net.ipv4.ip_local_port_range` begins here.
pub const EPHEMERAL_START: u16 = 32768;

/// A deployment the test starts node by node with [`start`], as `spinal launch` would, on the peer mesh from
/// `port`: the plant waits for the test's `probe`; the split controller, a 60 s timeout and the watchdog after
/// 0.1 s into the launcher's default safe posture, unless the caller changes them.
#[allow(dead_code)]
pub fn node_by_node(
    robot: &str,
    scenario: PathBuf,
    out: PathBuf,
    port: u16,
    mode: Mode,
) -> LaunchArgs {
    LaunchArgs {
        common: Common {
            robot: robot.into(),
            config: None,
            scenario: Some(scenario),
            mode,
            timeout: 60.0,
            wait_for: vec!["probe".into()],
            combined: false,
            stale_after: 0.1,
            safe_kp: 30.0,
            safe_kd: 0.25,
            recorder_nice: 10,
            credentials: None,
            tls: None,
        },
        out,
        port,
        router: None,
        router_config: None,
    }
}

/// One node of `args` as `spinal launch` would start it (its `run`-th start), its log in `dir/<node>-<run>.log`.
#[allow(dead_code)]
pub fn start(args: &LaunchArgs, role: Role, dir: &Path, run: usize) -> Reaped {
    let log = std::fs::File::create(dir.join(format!("{}-{run}.log", role.name()))).unwrap();
    Reaped::new(
        Command::new(EXE)
            .args(node_args(args, role))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap(),
    )
}

/// The default scenario cut to `duration` seconds, written to `dir/<name>.toml`; everything else as embedded.
pub fn short_scenario(dir: &Path, name: &str, duration: f64) -> PathBuf {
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
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// `spinal launch` of the deployment of `robot` on the ports from `port`, recording to `out`; the caller adds the
/// rest (mode, topology, `--wait-for`) and how the output is taken.
pub fn launch(robot: &str, port: u16, scenario: &Path, out: &Path) -> Command {
    let mut c = Command::new(EXE);
    c.args(["launch", "--robot", robot, "--timeout", "60", "--port"])
        .arg(port.to_string())
        .arg("--scenario")
        .arg(scenario)
        .arg("--out")
        .arg(out);
    c
}

/// `launch` started for a test that joins it as the `probe` the plant waits for, its log piped to the test.
#[allow(dead_code)]
pub fn launch_for_probe(mut launch: Command) -> Reaped {
    Reaped::new(
        launch
            .args(["--wait-for", "probe"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    )
}

/// A peer session of the test's own on the deployment at `port`: it connects to every one of its `nodes` (peers do
/// not route for each other) and listens nowhere.
pub fn probe_session(port: u16, nodes: u16) -> zenoh::Session {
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

/// The `probe` peer the lock-step nodes wait for (`--wait-for probe`): its liveliness token releases step 0, and
/// it hears every sensors envelope of the run.
#[allow(dead_code)] // each test binary compiles this module; not every one uses every helper
pub struct SensorProbe {
    sensors: std::sync::mpsc::Receiver<Vec<u8>>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
    _token: zenoh::liveliness::LivelinessToken,
}

#[allow(dead_code)]
impl SensorProbe {
    pub fn join(session: &zenoh::Session, robot: &str) -> SensorProbe {
        use zenoh::Wait;
        let (tx, sensors) = std::sync::mpsc::channel();
        let _subscriber = session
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
        SensorProbe {
            sensors,
            _subscriber,
            _token,
        }
    }

    /// The sensors envelope of period `seq`, once the run gets there.
    pub fn period(&self, seq: u64) -> serde_json::Value {
        loop {
            let bytes = self
                .sensors
                .recv_timeout(std::time::Duration::from_secs(60))
                .unwrap();
            let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
            if v["seq"] == seq {
                return v;
            }
        }
    }
}
