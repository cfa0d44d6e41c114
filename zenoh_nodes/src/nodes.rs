//! The nodes: plant, vestibular, cpg, reflex (or the combined controller), recorder. Thin adapters: they move
//! messages between Zenoh and the sans-IO cores.
//!
//! **Start-up.** A node subscribes, then declares `alive/<node>`; once it sees the `alive` tokens of every node
//! that consumes its outputs (whose subscriptions, declared before their tokens, have then reached it) it declares
//! `ready/<node>`. The plant starts step 0 when every node is ready, so no message of the run can be missed.

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, TryRecvError, channel};
use std::time::{Duration, Instant};

use serde::Serialize;
use zenoh::bytes::Encoding;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::query::{Query, Queryable};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use spinal_controller::{Controller, CpgOutput, ReflexFeedback};
use spinal_msgs::{Commands, Leg, Reflex, Sensors};
use spinal_plant::{Plant, PlantSnapshot};
use spinal_runner::{Period, RunRecorder, Scenario, Schedule};

use crate::envelope::{Decoder, Dropped, Envelope, RealtimeReport, RunEvent, schema};
use crate::gather::{
    CpgFeedback, CpgInputs, Gather, RecordInputs, ReflexInputs, Refused, Snapshots,
};
use crate::keys::{self, Keys};
use crate::watchdog::{Watchdog, WatchdogConfig, hold_newest, safe_posture};

/// What every node is started with.
#[derive(Clone, Debug)]
pub struct NodeSetup {
    pub keys: Keys,
    pub scenario: Scenario,
    pub zenoh: zenoh::Config,
    /// How long to wait for the peers before step 0, and for any message of a running loop.
    pub timeout: Duration,
    /// More nodes the plant waits for before step 0 (say, an observer that must not miss the first messages).
    pub wait_for: Vec<String>,
    /// The controller runs as one node (`controller`) instead of the vestibular, cpg and reflex stages.
    pub combined: bool,
    pub mode: Mode,
    /// Real time: the niceness of the recorder's working thread (`--recorder-nice`).
    pub recorder_nice: i32,
    pub watchdog: WatchdogConfig,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// Deterministic, in the one schedule: the trace equals `spinal run`'s exactly.
    Lockstep,
    /// The plant steps on the wall clock every control period; the other nodes run on arrival.
    Realtime,
}

impl NodeSetup {
    /// The controller-side nodes of this deployment.
    pub fn controller_nodes(&self) -> &'static [&'static str] {
        if self.combined {
            &[keys::CONTROLLER]
        } else {
            &[keys::VESTIBULAR, keys::CPG, keys::REFLEX]
        }
    }
}

/// The nodes that consume a node's outputs: it must see them before it is ready.
fn consumers(node: &str) -> &'static [&'static str] {
    match node {
        keys::VESTIBULAR => &[keys::CPG, keys::REFLEX, keys::RECORDER],
        keys::CPG => &[keys::REFLEX, keys::RECORDER],
        keys::REFLEX => &[keys::PLANT, keys::CPG, keys::RECORDER],
        keys::CONTROLLER => &[keys::PLANT, keys::RECORDER],
        _ => &[],
    }
}

/// What a node's one input queue carries: samples (key and payload) and parameter queries.
enum Input {
    Sample(String, Vec<u8>),
    /// A query with the key of the queryable that got it: the query's own key expression is the querier's
    /// selector, which may be a wildcard matching several of them (`parameters/**`).
    Query(Query, String),
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

fn log(node: &str, text: &str) {
    eprintln!("{node}: {text}");
}

/// Opens the session (the connect endpoints are retried until the peers listen).
fn open(setup: &NodeSetup, node: &str) -> Result<Session, String> {
    let session = zenoh::open(setup.zenoh.clone())
        .wait()
        .map_err(|e| format!("{node}: cannot open the zenoh session: {e}"))?;
    log(node, &format!("session {} open", session.zid()));
    Ok(session)
}

/// What a publisher carries, which sets how its messages travel. Every publisher is reliable. In lock-step every
/// one blocks rather than drops when the link is congested (lock-step must lose nothing); in real time the
/// per-period messages are dropped instead ([`congestion`]). None of this changes what arrives or in what order
/// per key, so lock-step is unaffected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Carries {
    /// A message on the control loop's critical path, every period (sensors, attitude, cpg output, the reflex's
    /// feedback, commands): express, so zenoh sends it at once instead of holding it for a batch (with batching
    /// the transmit task may back off on a timer of 1 ms resolution, the whole control period), and at the
    /// real-time priority, so on a shared link it goes ahead of the recorder's traffic.
    Loop,
    /// Every period but off the critical path, for the recorder (the plant's state; the combined node's attitude
    /// and cpg output): express too, at the default data priority, behind the loop's messages.
    Record,
    /// Now and then (events, parameter changes): zenoh's defaults.
    Occasional,
}

/// How a publisher of what `carries` meets a full transmit queue in `mode`. Real time drops the per-period
/// messages: a peer that stops reading (stopped, hung, swapped out) would otherwise block the plant's wall-clock
/// loop inside a put for up to zenoh's `wait_before_close` (5 s), without its watchdog, and the stages copes with a
/// lost sample already (the newest period is taken, older ones are counted). Lock-step, and the events in either
/// mode, must lose nothing: they block.
pub fn congestion(carries: Carries, mode: Mode) -> CongestionControl {
    match (mode, carries) {
        (Mode::Realtime, Carries::Loop | Carries::Record) => CongestionControl::Drop,
        _ => CongestionControl::Block,
    }
}

/// A publisher of `key` for what it carries, as lock-step has it (the benchmarks' lock-step cycle).
pub fn publisher(
    session: &Session,
    key: String,
    carries: Carries,
) -> Result<Publisher<'static>, String> {
    publisher_in(session, key, carries, Mode::Lockstep)
}

/// A publisher of `key` for what it carries, in `mode`.
pub fn publisher_in(
    session: &Session,
    key: String,
    carries: Carries,
    mode: Mode,
) -> Result<Publisher<'static>, String> {
    let p = session
        .declare_publisher(key)
        .congestion_control(congestion(carries, mode))
        .encoding(Encoding::APPLICATION_JSON);
    let p = match carries {
        Carries::Loop => p.express(true).priority(Priority::RealTime),
        Carries::Record => p.express(true),
        Carries::Occasional => p,
    };
    p.wait().map_err(err)
}

/// The subscriptions feeding a node's queue, the queue's sender (for queries) and its receiver.
type Queue = (Vec<Subscriber<()>>, Sender<Input>, Receiver<Input>);

/// Subscribes the keys into one queue, so a node reads its inputs in arrival order from a single place (the
/// sender is for the queries of the same node).
fn subscribe(session: &Session, keys: &[String]) -> Result<Queue, String> {
    let (tx, rx) = channel();
    let mut subs = Vec::new();
    for key in keys {
        let tx = tx.clone();
        subs.push(
            session
                .declare_subscriber(key.clone())
                .callback(move |sample| {
                    let _ = tx.send(Input::Sample(
                        sample.key_expr().as_str().to_string(),
                        sample.payload().to_bytes().into_owned(),
                    ));
                })
                .wait()
                .map_err(err)?,
        );
    }
    Ok((subs, tx, rx))
}

/// Which of a node's two liveliness tokens.
#[derive(Clone, Copy, PartialEq)]
enum Token {
    Alive,
    Ready,
}

/// The nodes whose `alive` (or `ready`) tokens are visible from this session now.
fn tokens(session: &Session, keys: &Keys, which: Token) -> Result<BTreeSet<String>, String> {
    let (all, prefix) = match which {
        Token::Alive => (keys.alive_all(), keys.alive("")),
        Token::Ready => (keys.ready_all(), keys.ready("")),
    };
    let replies = session
        .liveliness()
        .get(all)
        .timeout(Duration::from_millis(500))
        .wait()
        .map_err(err)?;
    let mut names = BTreeSet::new();
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result()
            && let Some(name) = sample.key_expr().as_str().strip_prefix(&prefix)
        {
            names.insert(name.to_string());
        }
    }
    Ok(names)
}

/// Waits until every node of `peers` has its token up (or, with `gone`, until none has).
fn wait_peers(
    session: &Session,
    setup: &NodeSetup,
    node: &str,
    which: Token,
    peers: &[&str],
    gone: bool,
) -> Result<(), String> {
    let start = Instant::now();
    loop {
        let up = tokens(session, &setup.keys, which)?;
        let done = if gone {
            peers.iter().all(|p| !up.contains(*p))
        } else {
            peers.iter().all(|p| up.contains(*p))
        };
        if done {
            return Ok(());
        }
        if start.elapsed() > setup.timeout {
            return Err(format!(
                "{node}: timed out after {:?} waiting for {} {} (up: {:?})",
                setup.timeout,
                peers.join(", "),
                match (gone, which) {
                    (true, _) => "to leave",
                    (false, Token::Alive) => "to come up",
                    (false, Token::Ready) => "to be ready",
                },
                up
            ));
        }
        // Polled: a liveliness query answers for the whole set at once, whatever joined before or after.
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A node's presence: `alive` while it runs, `ready` once it sees every consumer of its outputs.
struct Presence {
    _alive: LivelinessToken,
    _ready: LivelinessToken,
}

/// Declares the node alive (its subscriptions are in place), waits for its consumers, declares it ready.
fn announce(session: &Session, setup: &NodeSetup, node: &str) -> Result<Presence, String> {
    let alive = session
        .liveliness()
        .declare_token(setup.keys.alive(node))
        .wait()
        .map_err(err)?;
    wait_peers(session, setup, node, Token::Alive, consumers(node), false)?;
    let ready = session
        .liveliness()
        .declare_token(setup.keys.ready(node))
        .wait()
        .map_err(err)?;
    Ok(Presence {
        _alive: alive,
        _ready: ready,
    })
}

/// A controller-side node (vestibular, cpg, reflex or the combined controller) set up in the order start-up needs:
/// its session, the subscriptions to its inputs, the end-of-run event and (but for the authority) the parameter
/// changes, its parameter queryables; the node then declares its publishers, and [`Stage::serve`] announces it.
struct Stage<'a> {
    setup: &'a NodeSetup,
    node: &'static str,
    /// The node's own copy of the controller; it updates only its stage's part of the state.
    controller: ScheduledController,
    session: Session,
    _subscriptions: Vec<Subscriber<()>>,
    rx: Receiver<Input>,
    params: Parameters,
}

impl<'a> Stage<'a> {
    fn open(setup: &'a NodeSetup, node: &'static str, inputs: &[String]) -> Result<Self, String> {
        let controller = ScheduledController::new(&setup.scenario)?;
        let session = open(setup, node)?;
        let robot_keys = &setup.keys;
        let mut subscribed = inputs.to_vec();
        subscribed.push(robot_keys.events());
        if !Parameters::is_authority(node) {
            subscribed.push(robot_keys.parameters_changed());
        }
        let (subscriptions, tx, rx) = subscribe(&session, &subscribed)?;
        let params = Parameters::declare(&session, setup, node, &tx)?;
        Ok(Stage {
            setup,
            node,
            controller,
            session,
            _subscriptions: subscriptions,
            rx,
            params,
        })
    }

    fn publisher(&self, key: String, carries: Carries) -> Result<Publisher<'static>, String> {
        publisher_in(&self.session, key, carries, self.setup.mode)
    }

    /// Announces the node, then reads its inputs until the plant's end-of-run event: parameter queries and
    /// changes go to the parameters, every other sample to `on`; at the end, the drop counts and the session's
    /// close.
    fn serve(
        mut self,
        mut on: impl FnMut(&mut Decoder, &mut ScheduledController, &str, &[u8]) -> Result<(), String>,
    ) -> Result<(), String> {
        let (setup, node) = (self.setup, self.node);
        let presence = announce(&self.session, setup, node)?;
        let mut decoder = Decoder::new(node, &setup.keys.robot);
        let events = setup.keys.events();
        let mut queued = std::collections::VecDeque::new();
        loop {
            if queued.is_empty() {
                queued.push_back(
                    recv(&self.rx, setup, node, "inputs").map_err(|e| with_drops(e, &decoder))?,
                );
                if setup.mode == Mode::Realtime {
                    queued.extend(self.rx.try_iter());
                    newest_inputs_only(&mut queued, &[&events, &self.params.changed]);
                }
            }
            let input = queued.pop_front().expect("one input at least");
            let (key, bytes) = match input {
                Input::Query(query, served) => {
                    self.params
                        .answer(&query, &served, &mut self.controller.controller);
                    continue;
                }
                Input::Sample(key, bytes) => (key, bytes),
            };
            if key == events {
                if let Some(e) = decoder.decode::<RunEvent>(&key, schema::EVENT, &bytes)
                    && let RunEvent::End { .. } = e.data
                {
                    log(node, &format!("run over: {:?}", e.data));
                    break;
                }
            } else if key == self.params.changed {
                self.params
                    .apply(&mut decoder, &mut self.controller.controller, &key, &bytes);
            } else {
                on(&mut decoder, &mut self.controller, &key, &bytes)?;
            }
        }
        report_dropped(node, &decoder);
        drop(presence);
        self.session.close().wait().map_err(err)
    }
}

/// Real time: of the samples a node has not read yet, only the newest of each input key (a key's samples arrive
/// in order: one publisher, reliable), so a node that fell behind (descheduled on a busy machine) decodes one
/// sample per key and answers the newest period at once, instead of working through periods the plant is done
/// with and lagging by ever more. Queries and the samples of `every_one` (events, parameter changes) all stay.
fn newest_inputs_only(queued: &mut std::collections::VecDeque<Input>, every_one: &[&String]) {
    let mut seen = BTreeSet::new();
    let mut kept: Vec<Input> = Vec::with_capacity(queued.len());
    while let Some(input) = queued.pop_back() {
        let keep = match &input {
            Input::Sample(key, _) => every_one.contains(&key) || seen.insert(key.clone()),
            Input::Query(..) => true,
        };
        if keep {
            kept.push(input);
        }
    }
    queued.extend(kept.into_iter().rev());
}

/// A controller-side node's controller with the controller's half of the scenario's events: every node applies
/// them at the same periods as `spinal run`, so each copy holds the same upper-level inputs and parameters.
struct ScheduledController {
    controller: Controller,
    schedule: Schedule,
}

impl ScheduledController {
    /// The scenario's controller and events alone: a controller-side node has no use for its plant (robot,
    /// terrain, pebble field), which `Scenario::build` would make too.
    fn new(scenario: &Scenario) -> Result<Self, String> {
        let params = scenario.controller_params().map_err(err)?;
        let controller =
            Controller::new(params).map_err(|e| format!("{}: controller: {e}", scenario.source))?;
        Ok(ScheduledController {
            controller,
            schedule: Schedule::new(&scenario.events, scenario.control_period),
        })
    }

    /// The controller as it is at period `k`, with the events due by then applied.
    fn at(&mut self, k: u64) -> Result<&mut Controller, String> {
        self.schedule.apply_to_controller(k, &mut self.controller)?;
        Ok(&mut self.controller)
    }
}

/// A parameter change accepted by the authority, for the other controller-side nodes' copies.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
struct ParameterChange {
    key: String,
    value: String,
}

/// The run-time parameters of a controller-side node. The node that emits the commands (reflex, or the
/// combined controller) is the authority: it answers `spinal/<robot>/parameters` (a get: the parameters as JSON;
/// a get with `KEY=VALUE`, as payload or selector parameters: one set, validated) and publishes every accepted
/// change on `parameters/changed`, which the others apply to their own copies. Every node answers a get on
/// `parameters/<node>` with its own copy.
struct Parameters {
    node: &'static str,
    robot: String,
    /// `spinal/<robot>/parameters`, the one key a set is taken on (by the authority alone).
    authority_key: String,
    changed: String,
    changed_pub: Option<Publisher<'static>>,
    _queryables: Vec<Queryable<()>>,
}

impl Parameters {
    /// The node that emits the commands answers `parameters` and publishes the changes.
    fn is_authority(node: &str) -> bool {
        node == keys::REFLEX || node == keys::CONTROLLER
    }

    fn declare(
        session: &Session,
        setup: &NodeSetup,
        node: &'static str,
        tx: &Sender<Input>,
    ) -> Result<Parameters, String> {
        let robot_keys = &setup.keys;
        let authority = Parameters::is_authority(node);
        let mut served = vec![robot_keys.parameters_of(node)];
        if authority {
            served.push(robot_keys.parameters());
        }
        let mut queryables = Vec::new();
        for key in served {
            let tx = tx.clone();
            queryables.push(
                session
                    .declare_queryable(key.clone())
                    .callback(move |q| {
                        let _ = tx.send(Input::Query(q, key.clone()));
                    })
                    .wait()
                    .map_err(err)?,
            );
        }
        let changed_pub = if authority {
            Some(publisher_in(
                session,
                robot_keys.parameters_changed(),
                Carries::Occasional,
                setup.mode,
            )?)
        } else {
            None
        };
        Ok(Parameters {
            node,
            robot: robot_keys.robot.clone(),
            authority_key: robot_keys.parameters(),
            changed: robot_keys.parameters_changed(),
            changed_pub,
            _queryables: queryables,
        })
    }

    /// Answers one query that the queryable of `served` got, on `served`: a set only through `parameters`,
    /// this node's own copy read-only, whatever the selector matched. A failed reply (the querier gone) is only
    /// logged: the loop must go on.
    fn answer(&self, query: &Query, served: &str, controller: &mut Controller) {
        let request = match query.payload() {
            Some(p) if !p.is_empty() => String::from_utf8_lossy(&p.to_bytes()).into_owned(),
            _ => query.parameters().as_str().to_string(),
        };
        let request = request.trim();
        let result = if request.is_empty() {
            Ok(serde_json::to_vec(controller.params()).expect("parameters serialize"))
        } else if served != self.authority_key {
            Err(serde_json::json!({
                "key": "",
                "reason": "this node's copy is read-only: set parameters through the parameters key",
                "error": "read-only: set through spinal/<robot>/parameters",
            }))
        } else {
            self.set(request, controller)
        };
        let sent = match result {
            Ok(body) => query
                .reply(served, body)
                .encoding(Encoding::APPLICATION_JSON)
                .wait(),
            Err(body) => {
                log(
                    self.node,
                    &format!("parameters: refused '{request}': {body}"),
                );
                query
                    .reply_err(serde_json::to_vec(&body).expect("errors serialize"))
                    .encoding(Encoding::APPLICATION_JSON)
                    .wait()
            }
        };
        if let Err(e) = sent {
            log(self.node, &format!("parameters: cannot reply: {e}"));
        }
    }

    /// `KEY=VALUE`: set, validated, published to the other nodes; the reply is `{"key", "value"}` or an error
    /// `{"key", "reason", "error"}`.
    fn set(
        &self,
        request: &str,
        controller: &mut Controller,
    ) -> Result<Vec<u8>, serde_json::Value> {
        let Some((key, value)) = request.split_once('=') else {
            return Err(serde_json::json!({
                "key": request,
                "reason": "expected KEY=VALUE, e.g. reflex.spring_damper.fore.knee_c_gain=20",
                "error": format!("{request}: expected KEY=VALUE"),
            }));
        };
        let (key, value) = (key.trim(), value.trim());
        if let Err(e) = controller.set_param(key, value) {
            return Err(serde_json::json!({
                "key": e.key, "reason": e.reason, "error": e.to_string(),
            }));
        }
        log(self.node, &format!("parameters: set {key} = {value}"));
        let change = ParameterChange {
            key: key.to_string(),
            value: value.to_string(),
        };
        if let Some(p) = &self.changed_pub
            && let Err(e) = put(
                p,
                &Envelope::new(schema::PARAMETER_CHANGE, &self.robot, 0, &change),
            )
        {
            log(
                self.node,
                &format!("parameters: cannot publish the change: {e}"),
            );
        }
        // Read back through the key the set just accepted: the value as it now stands.
        let at = controller.params().get(key).map_err(
            |e| serde_json::json!({"key": e.key, "reason": e.reason, "error": e.to_string()}),
        )?;
        Ok(
            serde_json::to_vec(&serde_json::json!({"key": key, "value": at}))
                .expect("JSON serializes"),
        )
    }

    /// A change the authority accepted, applied to this node's copy.
    fn apply(&self, decoder: &mut Decoder, controller: &mut Controller, key: &str, bytes: &[u8]) {
        let Some(e) = decoder.decode::<ParameterChange>(key, schema::PARAMETER_CHANGE, bytes)
        else {
            return;
        };
        let ParameterChange { key, value } = e.data;
        match controller.set_param(&key, &value) {
            Ok(()) => log(self.node, &format!("parameters: set {key} = {value}")),
            Err(e) => log(
                self.node,
                &format!("parameters: cannot apply a change: {e}"),
            ),
        }
    }
}

/// The drop counts at the end of a node's run, if it dropped anything.
fn report_dropped(node: &str, decoder: &Decoder) {
    if !decoder.dropped.is_empty() {
        log(node, &format!("dropped: {:?}", decoder.dropped));
    }
}

fn put<T: Serialize>(p: &Publisher<'_>, env: &Envelope<T>) -> Result<(), String> {
    p.put(env.encode()).wait().map_err(err)
}

/// A receive error with what the decoder dropped so far, if it dropped anything.
fn with_drops(e: String, decoder: &Decoder) -> String {
    if decoder.dropped.is_empty() {
        e
    } else {
        format!("{e} (dropped meanwhile: {:?})", decoder.dropped)
    }
}

fn recv(rx: &Receiver<Input>, setup: &NodeSetup, node: &str, what: &str) -> Result<Input, String> {
    rx.recv_timeout(setup.timeout).map_err(|e| match e {
        RecvTimeoutError::Timeout => {
            format!("{node}: no {what} for {:?}: a peer is gone", setup.timeout)
        }
        RecvTimeoutError::Disconnected => format!("{node}: the session closed"),
    })
}

/// The plant node. Lock-step: apply the plant's half of the events due at t_k (loads, pushes; the controller-side
/// nodes apply the other half), publish `Sensors_k`, wait for `Commands_k`, hold them over [t_k, t_k + h], publish
/// the state at t_k + h. Real time: the same on the wall clock, holding the newest commands at each period's
/// deadline, under the watchdog ([`Watchdog`]). It starts step 0 once every node is ready, and ends the run when
/// they have left.
pub fn run_plant(setup: &NodeSetup) -> Result<(), String> {
    const NODE: &str = keys::PLANT;
    let lp = setup.scenario.build().map_err(err)?;
    let mut plant = ScheduledPlant {
        plant: lp.plant,
        schedule: lp.schedule,
    };
    let h = setup.scenario.control_period;
    let robot_keys = &setup.keys;
    let session = open(setup, NODE)?;
    let out = PlantOutputs {
        sensors: publisher_in(&session, robot_keys.sensors(), Carries::Loop, setup.mode)?,
        state: publisher_in(
            &session,
            robot_keys.plant_state(),
            Carries::Record,
            setup.mode,
        )?,
        events: publisher_in(
            &session,
            robot_keys.events(),
            Carries::Occasional,
            setup.mode,
        )?,
        robot: robot_keys.robot.clone(),
    };
    let (_subs, tx, rx) = subscribe(&session, &[robot_keys.commands()])?;
    // No queries come here: only the subscriptions keep the queue open, so a closed session reads as one.
    drop(tx);
    // Declared before step 0, so every later change of the controller-side nodes' liveliness is an event here.
    let (alive_tx, alive_rx) = channel();
    let alive_prefix = robot_keys.alive("");
    let _liveliness = session
        .liveliness()
        .declare_subscriber(robot_keys.alive_all())
        .callback(move |s| {
            if let Some(name) = s.key_expr().as_str().strip_prefix(&alive_prefix) {
                let _ = alive_tx.send((name.to_string(), s.kind() == SampleKind::Put));
            }
        })
        .wait()
        .map_err(err)?;
    let _presence = announce(&session, setup, NODE)?;
    let mut ready: Vec<&str> = setup.controller_nodes().to_vec();
    ready.push(keys::RECORDER);
    let mut alive = ready.clone();
    alive.extend(setup.wait_for.iter().map(String::as_str));
    wait_peers(&session, setup, NODE, Token::Alive, &alive, false)?;
    wait_peers(&session, setup, NODE, Token::Ready, &ready, false)?;
    let steps = setup.scenario.periods() as u64;
    log(
        NODE,
        &format!(
            "peers up; {} for {steps} periods of {h} s",
            match setup.mode {
                Mode::Lockstep => "lock-step",
                Mode::Realtime => "real time",
            }
        ),
    );
    let mut decoder = Decoder::new(NODE, &setup.keys.robot);
    let started = Instant::now();
    let (done, stopped, realtime) = match setup.mode {
        Mode::Lockstep => {
            let (done, stopped) = plant_lockstep(setup, &mut plant, &out, &rx, &mut decoder, steps);
            (done, stopped, None)
        }
        Mode::Realtime => {
            let mut watch = Liveliness {
                rx: alive_rx,
                watched: setup.controller_nodes(),
                lost: BTreeSet::new(),
            };
            let (done, stopped, report) = plant_realtime(
                setup,
                &mut plant,
                &out,
                &rx,
                &mut watch,
                &mut decoder,
                steps,
            );
            (done, stopped, Some(report))
        }
    };
    let wall = started.elapsed().as_secs_f64();
    log(
        NODE,
        &format!(
            "{done} periods in {wall:.3} s wall ({:.0} cycles/s){}",
            done as f64 / wall.max(1e-9),
            stopped
                .as_ref()
                .map_or(String::new(), |s| format!("; stopped: {s}"))
        ),
    );
    if let Some(r) = &realtime {
        log(
            NODE,
            &format!(
                "real time: deadline misses: {} periods with late commands ({:.1} %), {} plant overruns, \
                 max lag {:.2} ms; {} periods in the safe posture; sensors to commands: p50 {}, p99 {}, max {}",
                r.late_commands,
                100.0 * r.late_commands as f64 / done.max(1) as f64,
                r.overruns,
                r.max_lag * 1e3,
                r.safe_periods,
                ms(r.latency_p50),
                ms(r.latency_p99),
                ms(r.latency_max),
            ),
        );
    }
    report_dropped(NODE, &decoder);
    let end = RunEvent::End {
        periods: done,
        stopped: stopped.clone(),
        realtime,
    };
    let ended = put(
        &out.events,
        &Envelope::new(schema::EVENT, &out.robot, done, end),
    )
    .map_err(|e| format!("{NODE}: cannot publish the end of the run: {e}"));
    // The peers leave once they have all they need; closing before would drop what is still queued for them.
    let left = ended.and_then(|()| wait_peers(&session, setup, NODE, Token::Alive, &ready, true));
    let closed = session.close().wait().map_err(err);
    match stopped {
        // Why the run stopped is the error to report; a peer that does not leave (the one that failed, perhaps)
        // is only logged.
        Some(s) => {
            if let Err(e) = left.and(closed) {
                log(NODE, &e);
            }
            Err(format!("{NODE}: the run stopped early: {s}"))
        }
        None => left.and(closed),
    }
}

/// A latency for the log, ms.
fn ms(latency: Option<f64>) -> String {
    latency.map_or("none".into(), |l| format!("{:.3} ms", l * 1e3))
}

/// The plant node's plant with the plant's half of the scenario's events (loads, pushes).
struct ScheduledPlant {
    plant: Plant,
    schedule: Schedule,
}

impl ScheduledPlant {
    /// The plant at t_k, with the events due by then applied.
    fn at(&mut self, k: u64, h: f64) -> Result<&mut Plant, String> {
        self.schedule.apply_to_plant(k, h, &mut self.plant)?;
        Ok(&mut self.plant)
    }
}

struct PlantOutputs {
    sensors: Publisher<'static>,
    state: Publisher<'static>,
    events: Publisher<'static>,
    robot: String,
}

/// Lock-step periods; returns how many were done and why the run stopped early, if it did. Every failure after
/// step 0 is such a stop, so that the plant still ends the run for the other nodes (the recorder finishes its
/// trace on it) instead of leaving them to time out.
fn plant_lockstep(
    setup: &NodeSetup,
    plant: &mut ScheduledPlant,
    out: &PlantOutputs,
    rx: &Receiver<Input>,
    decoder: &mut Decoder,
    steps: u64,
) -> (u64, Option<String>) {
    const NODE: &str = keys::PLANT;
    let h = setup.scenario.control_period;
    let robot = &out.robot;
    for k in 0..steps {
        let plant = match plant.at(k, h) {
            Ok(p) => p,
            Err(e) => return (k, Some(e)),
        };
        let sensors = plant.sensors();
        if let Err(e) = put(
            &out.sensors,
            &Envelope::new(schema::SENSORS, robot, k, &sensors),
        ) {
            return (k, Some(format!("cannot publish the sensors: {e}")));
        }
        let commands = loop {
            // A peer that is gone and one whose messages were all dropped look alike from here: the counts say.
            let input = match recv(rx, setup, NODE, "commands") {
                Ok(input) => input,
                Err(e) => return (k, Some(with_drops(e, decoder))),
            };
            let Input::Sample(key, bytes) = input else {
                continue;
            };
            match decoder.try_decode::<Commands>(&key, schema::COMMANDS, &bytes) {
                Ok(e) if e.seq == k => break e.data,
                Ok(e) => log(
                    NODE,
                    &format!("ignored commands of period {} at {k}", e.seq),
                ),
                // This period's own commands that do not decode will not come again: waiting for them would
                // only end in the timeout, blamed on a lost peer. Messages that are not this period's (garbage,
                // another version, schema or robot, another period) are dropped and the wait goes on.
                Err(Dropped {
                    kind,
                    seq: Some(seq),
                    reason,
                }) if seq == k => {
                    return (
                        k,
                        Some(format!(
                            "the commands of period {k} on {key} were dropped as {kind}: {reason}"
                        )),
                    );
                }
                Err(_) => {}
            }
        };
        if let Err(e) = plant.hold_commands(&commands) {
            return (k, Some(e.to_string()));
        }
        if let Err(e) = plant.advance(h) {
            return (k, Some(e.to_string()));
        }
        if let Err(e) = put(
            &out.state,
            &Envelope::new(schema::PLANT_STATE, robot, k, plant.snapshot()),
        ) {
            return (k, Some(format!("cannot publish the state: {e}")));
        }
    }
    (steps, None)
}

/// The controller-side nodes' liveliness as the plant's watchdog sees it.
struct Liveliness {
    rx: Receiver<(String, bool)>,
    watched: &'static [&'static str],
    lost: BTreeSet<String>,
}

impl Liveliness {
    fn update(&mut self) {
        while let Ok((name, up)) = self.rx.try_recv() {
            if !self.watched.contains(&name.as_str()) {
                continue;
            }
            if up {
                self.lost.remove(&name);
            } else {
                self.lost.insert(name);
            }
        }
    }
}

/// The sensor-to-command latencies of a real-time run, counted in the plant: from publishing `Sensors_k` to the
/// first arrival of `Commands_k`, late arrivals included. A histogram, so a run of any length keeps the same
/// memory.
struct Latencies {
    /// When the sensors of the recent periods were published, oldest first.
    sent: std::collections::VecDeque<(u64, Instant)>,
    /// The newest period whose commands have been counted (each period once).
    answered: Option<u64>,
    /// Counts per bin of `BIN` seconds; the last bin takes everything longer.
    bins: Vec<u64>,
    max: f64,
}

impl Latencies {
    /// Commands later than this many periods are no longer matched with their sensors (the watchdog took over
    /// long before).
    const KEPT: usize = 256;
    const BIN: f64 = 5e-6;
    /// 50 ms in 5 µs bins: resolution well under the loopback round trip, a range past the watchdog's default.
    const BINS: usize = 10_000;

    fn new() -> Latencies {
        Latencies {
            sent: std::collections::VecDeque::with_capacity(Self::KEPT),
            answered: None,
            bins: vec![0; Self::BINS + 1],
            max: 0.0,
        }
    }

    fn sent(&mut self, k: u64, at: Instant) {
        if self.sent.len() == Self::KEPT {
            self.sent.pop_front();
        }
        self.sent.push_back((k, at));
    }

    fn received(&mut self, k: u64, at: Instant) {
        if self.answered.is_some_and(|a| k <= a) {
            return;
        }
        let Some(&(_, sent)) = self.sent.iter().find(|(seq, _)| *seq == k) else {
            return;
        };
        self.answered = Some(k);
        let latency = at.saturating_duration_since(sent).as_secs_f64();
        self.max = self.max.max(latency);
        self.bins[((latency / Self::BIN) as usize).min(Self::BINS)] += 1;
    }

    /// The `q` quantile, s: the upper edge of its bin (the largest latency if that is in the overflow bin, or
    /// below the edge); `None` before any commands came back.
    fn quantile(&self, q: f64) -> Option<f64> {
        let counted: u64 = self.bins.iter().sum();
        let rank = ((q * counted as f64).ceil() as u64).max(1);
        let mut seen = 0;
        let bin = self.bins.iter().position(|count| {
            seen += count;
            seen >= rank
        })?;
        Some(if bin == Self::BINS {
            self.max
        } else {
            ((bin + 1) as f64 * Self::BIN).min(self.max)
        })
    }

    fn report(&self, report: &mut RealtimeReport) {
        report.latency_p50 = self.quantile(0.5);
        report.latency_p99 = self.quantile(0.99);
        report.latency_max = report.latency_p50.map(|_| self.max);
    }
}

/// Real-time periods: period k starts at `start + k h` on the wall clock; the plant publishes `Sensors_k`, takes
/// commands as they arrive until the period's deadline, then holds the newest over the period ([`hold_newest`]) or
/// the safe posture. Returns the periods done, why the run stopped early (every failure after step 0, as in
/// lock-step), and the deadline statistics.
fn plant_realtime(
    setup: &NodeSetup,
    plant: &mut ScheduledPlant,
    out: &PlantOutputs,
    rx: &Receiver<Input>,
    watch: &mut Liveliness,
    decoder: &mut Decoder,
    steps: u64,
) -> (u64, Option<String>, RealtimeReport) {
    const NODE: &str = keys::PLANT;
    let h = setup.scenario.control_period;
    let period = Duration::from_secs_f64(h);
    let robot = &out.robot;
    let mut watchdog = Watchdog::new(setup.watchdog, period);
    let mut report = RealtimeReport::default();
    let mut latencies = Latencies::new();
    let start = Instant::now();
    // When period k begins on the wall clock: its sensors go out then, and commands answering it are that old.
    let period_start = |k: u64| start + period * k as u32;
    let (done, stopped) = 'run: {
        for k in 0..steps {
            let begin = period_start(k);
            let deadline = begin + period;
            let now = Instant::now();
            let lag = now.saturating_duration_since(begin).as_secs_f64();
            report.max_lag = report.max_lag.max(lag);
            if now > deadline {
                report.overruns += 1;
            }
            let plant = match plant.at(k, h) {
                Ok(p) => p,
                Err(e) => break 'run (k, Some(e)),
            };
            let sensors = plant.sensors();
            latencies.sent(k, Instant::now());
            if let Err(e) = put(
                &out.sensors,
                &Envelope::new(schema::SENSORS, robot, k, &sensors),
            ) {
                break 'run (k, Some(format!("cannot publish the sensors: {e}")));
            }
            // Until the deadline, and past it (a plant that overran) whatever has arrived: a plant catching up
            // after a stall still holds the newest commands there are, not those of before the stall.
            loop {
                let now = Instant::now();
                let input = if now >= deadline {
                    rx.try_recv().map_err(|e| match e {
                        TryRecvError::Empty => RecvTimeoutError::Timeout,
                        TryRecvError::Disconnected => RecvTimeoutError::Disconnected,
                    })
                } else {
                    rx.recv_timeout(deadline - now)
                };
                match input {
                    Ok(Input::Sample(key, bytes)) => {
                        if let Some(e) = decoder.decode::<Commands>(&key, schema::COMMANDS, &bytes)
                            && decoder.accept(&key, "servo law", e.data.check())
                        {
                            if watchdog.received(k, e.seq, e.data) {
                                latencies.received(e.seq, Instant::now());
                            } else {
                                // No sensors of that period went out from this run: another run's commands
                                // (a plant restarted from period 0, or another deployment under this robot id).
                                decoder.count_dropped(
                                    &key,
                                    "future period",
                                    &format!(" (period {} at {k})", e.seq),
                                );
                            }
                        }
                    }
                    Ok(Input::Query(..)) => {}
                    Err(RecvTimeoutError::Timeout) => break,
                    Err(RecvTimeoutError::Disconnected) => {
                        break 'run (k, Some(format!("{NODE}: the session closed")));
                    }
                }
            }
            watch.update();
            let decision = watchdog.decide(
                k,
                sensors.time,
                Instant::now().saturating_duration_since(start),
                &watch.lost,
            );
            if decision.late {
                report.late_commands += 1;
            }
            if let Some(event) = decision.event {
                log(NODE, &format!("watchdog: {event:?}"));
                if let Err(e) = put(&out.events, &Envelope::new(schema::EVENT, robot, k, event)) {
                    break 'run (k, Some(format!("cannot publish a watchdog event: {e}")));
                }
            }
            let commands = match &decision.hold {
                Some((seq, c)) => hold_newest(*seq, c, k, &sensors),
                None => {
                    report.safe_periods += 1;
                    safe_posture(plant.robot(), &sensors, &setup.watchdog)
                }
            };
            if let Err(e) = plant.hold_commands(&commands) {
                break 'run (k, Some(e.to_string()));
            }
            if let Err(e) = plant.advance(h) {
                break 'run (k, Some(e.to_string()));
            }
            if let Err(e) = put(
                &out.state,
                &Envelope::new(schema::PLANT_STATE, robot, k, plant.snapshot()),
            ) {
                break 'run (k, Some(format!("cannot publish the state: {e}")));
            }
        }
        (steps, None)
    };
    latencies.report(&mut report);
    (done, stopped, report)
}

/// The vestibular node: `Sensors_k` in, `Attitude_k` out (`Controller::vestibular_stage`).
pub fn run_vestibular(setup: &NodeSetup) -> Result<(), String> {
    let h = setup.scenario.control_period;
    let robot_keys = &setup.keys;
    let stage = Stage::open(setup, keys::VESTIBULAR, &[robot_keys.sensors()])?;
    let attitude_pub = stage.publisher(robot_keys.attitude(), Carries::Loop)?;
    let mut periods: Gather<Option<Sensors>> = Gather::new(setup.mode);
    stage.serve(|d, controller, key, bytes| {
        periods.fill(d, key, schema::SENSORS, bytes, |p| p);
        while let Some((k, Some(sensors))) = periods.take(|_, p| p.is_some()) {
            let attitude = controller.at(k)?.vestibular_stage(&sensors, h);
            put(
                &attitude_pub,
                &Envelope::new(schema::ATTITUDE, &robot_keys.robot, k, attitude),
            )?;
        }
        Ok(())
    })
}

/// The cpg node: `Sensors_k`, `Attitude_k` and the reflex's feedback of period k − 1 in, the cpg output of period
/// k out (`Controller::cpg_stage`).
pub fn run_cpg(setup: &NodeSetup) -> Result<(), String> {
    let h = setup.scenario.control_period;
    let robot_keys = &setup.keys;
    let inputs = [
        robot_keys.sensors(),
        robot_keys.attitude(),
        robot_keys.feedback(),
    ];
    let stage = Stage::open(setup, keys::CPG, &inputs)?;
    let cpg_pub = stage.publisher(robot_keys.cpg(), Carries::Loop)?;
    let mut periods: Gather<CpgInputs> = Gather::new(setup.mode);
    let mut feedback = CpgFeedback::new(stage.controller.controller.reflex_feedback(), setup.mode);
    stage.serve(|d, controller, key, bytes| {
        match inputs.iter().position(|t| t == key) {
            Some(0) => periods.fill(d, key, schema::SENSORS, bytes, |p| &mut p.sensors),
            Some(1) => periods.fill(d, key, schema::ATTITUDE, bytes, |p| &mut p.attitude),
            Some(2) => {
                if let Some(e) = d.decode::<ReflexFeedback>(key, schema::FEEDBACK, bytes) {
                    feedback.received(&mut periods, d, key, e.seq, e.data);
                }
            }
            _ => {}
        }
        while let Some((k, p)) = periods.take(|k, p| feedback.complete(k, p)) {
            let (Some(sensors), Some(attitude)) = (p.sensors, p.attitude) else {
                unreachable!("taken complete")
            };
            let feedback = feedback.for_period(&p);
            let out = controller
                .at(k)?
                .cpg_stage(&sensors, &attitude, &feedback, h);
            put(
                &cpg_pub,
                &Envelope::new(schema::CPG, &robot_keys.robot, k, out),
            )?;
        }
        Ok(())
    })
}

/// The reflex node: `Sensors_k`, `Attitude_k` and the cpg output of period k in; the feedback for the cpg of
/// period k + 1 and `Commands_k` out (`Controller::reflex_stage`).
pub fn run_reflex(setup: &NodeSetup) -> Result<(), String> {
    let h = setup.scenario.control_period;
    let robot_keys = &setup.keys;
    let inputs = [
        robot_keys.sensors(),
        robot_keys.attitude(),
        robot_keys.cpg(),
    ];
    let stage = Stage::open(setup, keys::REFLEX, &inputs)?;
    let feedback_pub = stage.publisher(robot_keys.feedback(), Carries::Loop)?;
    let commands_pub = stage.publisher(robot_keys.commands(), Carries::Loop)?;
    let mut periods: Gather<ReflexInputs> = Gather::new(setup.mode);
    let robot = &robot_keys.robot;
    stage.serve(|d, controller, key, bytes| {
        match inputs.iter().position(|t| t == key) {
            Some(0) => periods.fill(d, key, schema::SENSORS, bytes, |p| &mut p.sensors),
            Some(1) => periods.fill(d, key, schema::ATTITUDE, bytes, |p| &mut p.attitude),
            Some(2) => periods.fill(d, key, schema::CPG, bytes, |p| &mut p.cpg),
            _ => {}
        }
        while let Some((k, p)) = periods.take(|_, p| p.complete()) {
            let (Some(sensors), Some(attitude), Some(cpg)) = (p.sensors, p.attitude, p.cpg) else {
                unreachable!("taken complete")
            };
            let controller = controller.at(k)?;
            let commands = controller.reflex_stage(&sensors, &attitude, &cpg, h);
            // The feedback first: the plant answers the commands with the next sensors, which the cpg can only
            // use with this feedback.
            put(
                &feedback_pub,
                &Envelope::new(schema::FEEDBACK, robot, k, controller.reflex_feedback()),
            )?;
            put(
                &commands_pub,
                &Envelope::new(schema::COMMANDS, robot, k, &commands),
            )?;
        }
        Ok(())
    })
}

/// The combined controller node: `Sensors_k` in; `Attitude_k`, the cpg output and `Commands_k` out
/// (`Controller::step`, the stages composed in one process).
pub fn run_controller(setup: &NodeSetup) -> Result<(), String> {
    let h = setup.scenario.control_period;
    let robot_keys = &setup.keys;
    let stage = Stage::open(setup, keys::CONTROLLER, &[robot_keys.sensors()])?;
    let commands_pub = stage.publisher(robot_keys.commands(), Carries::Loop)?;
    let attitude_pub = stage.publisher(robot_keys.attitude(), Carries::Record)?;
    let cpg_pub = stage.publisher(robot_keys.cpg(), Carries::Record)?;
    let mut periods: Gather<Option<Sensors>> = Gather::new(setup.mode);
    let robot = &robot_keys.robot;
    stage.serve(|d, controller, key, bytes| {
        periods.fill(d, key, schema::SENSORS, bytes, |p| p);
        while let Some((k, Some(sensors))) = periods.take(|_, p| p.is_some()) {
            let controller = controller.at(k)?;
            let commands = controller.step(&sensors, h);
            // The commands first: the plant waits for them; attitude and cpg output are for the recorder.
            put(
                &commands_pub,
                &Envelope::new(schema::COMMANDS, robot, k, &commands),
            )?;
            // The stage output as the cpg node would send it: the reflex stage marks exactly the raised legs.
            let out = CpgOutput {
                cpg: *controller.cpg_state(),
                corrective_stepping_response: Leg::ALL.map(|l| {
                    commands.events.legs[l.index()].contains(Reflex::CorrectiveSteppingResponse)
                }),
            };
            put(
                &attitude_pub,
                &Envelope::new(schema::ATTITUDE, robot, k, controller.attitude()),
            )?;
            put(&cpg_pub, &Envelope::new(schema::CPG, robot, k, out))?;
        }
        Ok(())
    })
}

/// The recorder node: the same MCAP channels as `spinal run` (`spinal_runner::RunRecorder`). It keeps a plant of
/// its own built from the scenario and restores the plant's published state into it, so the ground truth, the
/// frames and the scene come from the very code `spinal run` uses.
pub fn run_recorder(setup: &NodeSetup, out: &Path) -> Result<(), String> {
    const NODE: &str = keys::RECORDER;
    let lp = setup.scenario.build().map_err(err)?;
    let (mut plant, mut schedule) = (lp.plant, lp.schedule);
    let h = setup.scenario.control_period;
    let parameters = lp.controller.params().to_toml();
    let mut recorder =
        RunRecorder::create(out, &setup.scenario, &plant, &parameters).map_err(err)?;
    finish_on_sigterm();
    let robot_keys = &setup.keys;
    let session = open(setup, NODE)?;
    let topics = [
        robot_keys.sensors(),
        robot_keys.attitude(),
        robot_keys.cpg(),
        robot_keys.commands(),
        robot_keys.plant_state(),
        robot_keys.events(),
    ];
    let (_subs, tx, rx) = subscribe(&session, &topics)?;
    // No queries come here: only the subscriptions keep the queue open, so a closed session reads as one.
    drop(tx);
    let presence = announce(&session, setup, NODE)?;
    if setup.mode == Mode::Realtime {
        yield_to_the_loop(NODE, setup.recorder_nice);
    }
    let mut decoder = Decoder::new(NODE, &setup.keys.robot);
    let mut periods: Gather<RecordInputs> = Gather::new(setup.mode);
    // Every way out of the loop, errors too, goes through the trace's finish: a failed run is the one whose
    // trace must be whole, summary included.
    // Real time: period k's truth is the state after k − 1, filed whether or not k − 1 was recorded.
    let mut snapshots = Snapshots::default();
    // The period whose state the recorder's plant holds (`None`: the initial state).
    let mut restored: Option<u64> = None;
    let initial = plant.snapshot();
    let mut written = 0u64;
    let recorded = (|| -> Result<(), String> {
        let mut end = None;
        // Real time: after the end, the messages still on their way (commands past their deadline) for a while.
        let mut drain_until: Option<Instant> = None;
        while end.is_none_or(|n| periods.next() < n) {
            let input = match drain_until {
                None => recv_unless_terminated(&rx, setup, NODE)?,
                Some(until) => {
                    match rx.recv_timeout(until.saturating_duration_since(Instant::now())) {
                        Ok(input) => input,
                        Err(_) => break,
                    }
                }
            };
            let Input::Sample(key, bytes) = input else {
                continue;
            };
            if key == topics[5] {
                if let Some(e) = decoder.decode::<RunEvent>(&key, schema::EVENT, &bytes)
                    && let RunEvent::End { periods, .. } = e.data
                {
                    if setup.mode == Mode::Realtime {
                        // Periods with a lost input never complete; the drain is bounded like the plant's
                        // patience with late commands.
                        drain_until = Some(Instant::now() + setup.watchdog.stale_after);
                    }
                    end = Some(periods);
                }
                continue;
            }
            match topics.iter().position(|t| *t == key) {
                Some(0) => periods.fill(&mut decoder, &key, schema::SENSORS, &bytes, |p| {
                    &mut p.sensors
                }),
                Some(1) => periods.fill(&mut decoder, &key, schema::ATTITUDE, &bytes, |p| {
                    &mut p.attitude
                }),
                Some(2) => periods.fill(&mut decoder, &key, schema::CPG, &bytes, |p| &mut p.cpg),
                Some(3) => periods.fill(&mut decoder, &key, schema::COMMANDS, &bytes, |p| {
                    &mut p.commands
                }),
                Some(4) => {
                    if let Some(e) =
                        decoder.decode::<PlantSnapshot>(&key, schema::PLANT_STATE, &bytes)
                    {
                        match periods.slot(&key, e.seq) {
                            Ok(slot) => {
                                slot.state = Some(e.data.clone());
                                snapshots.file(e.seq, e.data);
                            }
                            // Too late for its own period, but still the truth of the next one.
                            Err(Refused::Late) => snapshots.file(e.seq, e.data),
                            Err(refused @ Refused::Ahead) => decoder.count_dropped(
                                &key,
                                refused.kind(),
                                &format!(" (period {})", e.seq),
                            ),
                        }
                    }
                }
                _ => {}
            }
            // Record every complete period, in order.
            while let Some((k, p)) = periods.take(|k, p| p.complete() && snapshots.ready(k)) {
                let (Some(sensors), Some(attitude), Some(cpg), Some(commands), Some(state)) =
                    (p.sensors, p.attitude, p.cpg, p.commands, p.state)
                else {
                    unreachable!("taken complete")
                };
                // The plant at t_k: in lock-step it holds the state of k − 1 already (the period recorded last);
                // in real time after a gap it is restored to it, or to the initial state for a new run's period 0.
                if restored.is_some() && k.checked_sub(1) != restored {
                    let before = snapshots.before(k).unwrap_or(&initial);
                    plant.restore(before.clone()).map_err(err)?;
                    if k == 0 {
                        schedule = Schedule::new(&setup.scenario.events, h);
                    }
                }
                // The ground truth at t_k is the plant's before the period, with the loads fixed at t_k (the restore
                // after it brings the same); the frames are taken after it.
                schedule.apply_to_plant(k, h, &mut plant)?;
                let truth = plant.ground_truth();
                plant.restore(state).map_err(err)?;
                restored = Some(k);
                let period = Period {
                    sensors,
                    attitude,
                    cpg: cpg.cpg,
                    commands,
                    truth,
                };
                recorder.record(period, &plant).map_err(err)?;
                written += 1;
            }
        }
        Ok(())
    })();
    let finished = recorder
        .finish()
        .map_err(|e| format!("{NODE}: {}: cannot finish the trace: {e}", out.display()));
    log(
        NODE,
        &format!("{written} periods written to {}", out.display()),
    );
    report_dropped(NODE, &decoder);
    drop(presence);
    let closed = session.close().wait().map_err(err);
    recorded.map_err(|e| with_drops(e, &decoder))?;
    finished?;
    closed
}

/// Set by SIGTERM in the recorder: `spinal launch`, stopping a failed deployment, asks it to finish its trace
/// before it is killed.
static TERMINATED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[cfg(unix)]
extern "C" fn on_sigterm(_: libc::c_int) {
    // Only an atomic store: all a signal handler may safely do here.
    TERMINATED.store(true, std::sync::atomic::Ordering::Relaxed);
}

/// From now on SIGTERM finishes the recorder's trace instead of killing the process mid-write.
fn finish_on_sigterm() {
    #[cfg(unix)]
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGTERM, on_sigterm as *const () as libc::sighandler_t);
    }
}

/// The recorder's next message, as [`recv`], or an error once SIGTERM asked it to stop: waited for in slices so
/// that the request is seen while the loop idles.
fn recv_unless_terminated(
    rx: &Receiver<Input>,
    setup: &NodeSetup,
    node: &str,
) -> Result<Input, String> {
    let slice = Duration::from_millis(100);
    let start = Instant::now();
    loop {
        if TERMINATED.load(std::sync::atomic::Ordering::Relaxed) {
            return Err(format!("{node}: stopped by SIGTERM"));
        }
        match rx.recv_timeout(slice) {
            Ok(input) => return Ok(input),
            Err(RecvTimeoutError::Disconnected) => {
                return Err(format!("{node}: the session closed"));
            }
            Err(RecvTimeoutError::Timeout) if start.elapsed() >= setup.timeout => {
                return Err(format!(
                    "{node}: no messages for {:?}: a peer is gone",
                    setup.timeout
                ));
            }
            Err(RecvTimeoutError::Timeout) => {}
        }
    }
}

/// Lowers the calling thread's priority to niceness `nice`: in real time the recorder's own work waits for the
/// control loop's nodes. Only this thread: zenoh's receiving threads, started with the session, keep theirs, so the
/// recorder still drains its links at once (a reader that lags would fill the plant's transmit queue, and the
/// trace would lose the periods zenoh then drops); its queue holds what it has not recorded yet.
#[cfg(unix)]
fn yield_to_the_loop(node: &str, nice: i32) {
    if nice == 0 {
        return;
    }
    // On Linux, PRIO_PROCESS with id 0 is the calling thread. Raising one's own niceness needs no privilege.
    // SAFETY: setpriority reads no memory of ours.
    let failed = unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, nice) } != 0;
    if failed {
        log(
            node,
            &format!(
                "cannot lower the priority to niceness {nice}: {}",
                std::io::Error::last_os_error()
            ),
        );
    } else {
        log(
            node,
            &format!("working at niceness {nice}, below the control loop"),
        );
    }
}

#[cfg(not(unix))]
fn yield_to_the_loop(node: &str, nice: i32) {
    if nice != 0 {
        log(
            node,
            "no niceness on this platform: the recorder works at the loop's priority",
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A controller-side node builds the controller and the schedule only: a robot the plant could not load is
    /// the plant node's error, not the cpg's (`Scenario::build` would fail on it, building the plant too).
    #[test]
    fn a_controller_node_builds_no_plant() {
        let mut scenario = Scenario::default_scenario();
        scenario.robot = "no-such-robot".into();
        assert!(scenario.build().is_err());
        let c = ScheduledController::new(&scenario).unwrap();
        let params = scenario.controller_params().unwrap();
        assert_eq!(
            c.controller.params().to_toml(),
            Controller::new(params).unwrap().params().to_toml()
        );
    }

    /// A session that reaches only itself: its queries meet its own queryables.
    fn local_setup(robot: &str) -> NodeSetup {
        NodeSetup {
            keys: Keys::new(robot).unwrap(),
            scenario: Scenario::default_scenario(),
            zenoh: zenoh::Config::from_json5(
                r#"{mode: "peer", listen: {endpoints: []}, connect: {endpoints: []},
                    scouting: {multicast: {enabled: false}, gossip: {enabled: false}}}"#,
            )
            .unwrap(),
            timeout: Duration::from_secs(5),
            wait_for: Vec::new(),
            combined: false,
            mode: Mode::Lockstep,
            recorder_nice: 0,
            watchdog: WatchdogConfig {
                stale_after: Duration::from_millis(100),
                kp: 30.0,
                kd: 0.25,
            },
        }
    }

    /// A set on a wildcard selector reaches every parameter queryable, but only the authority's `parameters`
    /// sets: the read-only copies (vestibular's, and the reflex's own `parameters/reflex`) refuse it, the
    /// authority sets it once, and every reply names the key that answered.
    #[test]
    fn a_wildcard_set_sets_only_through_the_parameters_key() {
        let setup = local_setup("wild");
        let session = zenoh::open(setup.zenoh.clone()).wait().unwrap();
        let (tx, rx) = channel();
        let nodes = [keys::VESTIBULAR, keys::REFLEX];
        let params: Vec<Parameters> = nodes
            .iter()
            .map(|n| Parameters::declare(&session, &setup, n, &tx).unwrap())
            .collect();
        let mut controllers: Vec<Controller> = nodes
            .iter()
            .map(|_| {
                ScheduledController::new(&setup.scenario)
                    .unwrap()
                    .controller
            })
            .collect();
        let key = "reflex.spring_damper.fore.knee_c_gain";
        let before = controllers[0].params().get(key).unwrap();
        assert_ne!(before, serde_json::json!(20.0));
        let replies = session
            .get("spinal/wild/parameters/**")
            .payload(format!("{key}=20"))
            .timeout(Duration::from_secs(5))
            .wait()
            .unwrap();
        // vestibular's parameters/vestibular; the reflex's parameters and parameters/reflex.
        for _ in 0..3 {
            let Input::Query(query, served) = rx.recv_timeout(Duration::from_secs(5)).unwrap()
            else {
                panic!("a sample on no subscription");
            };
            let i = nodes.iter().position(|n| served.ends_with(n)).unwrap_or(1);
            params[i].answer(&query, &served, &mut controllers[i]);
        }
        drop(params);
        let (mut ok, mut refused) = (Vec::new(), 0);
        while let Ok(reply) = replies.recv() {
            match reply.result() {
                Ok(sample) => ok.push(sample.key_expr().as_str().to_string()),
                Err(e) => {
                    let text = String::from_utf8_lossy(&e.payload().to_bytes()).into_owned();
                    assert!(text.contains("read-only"), "{text}");
                    refused += 1;
                }
            }
        }
        assert_eq!(ok, ["spinal/wild/parameters"]);
        assert_eq!(refused, 2);
        assert_eq!(controllers[0].params().get(key).unwrap(), before);
        assert_eq!(
            controllers[1].params().get(key).unwrap(),
            serde_json::json!(20.0)
        );
    }

    /// With the queue's own sender dropped (the plant's and the recorder's, which serve no queries), a closed
    /// session is `Disconnected` on the queue, not a timeout blamed on a peer.
    #[test]
    fn a_queue_without_queries_reports_its_closed_session() {
        let setup = local_setup("closed");
        let session = zenoh::open(setup.zenoh.clone()).wait().unwrap();
        let (_subs, tx, rx) = subscribe(&session, &[setup.keys.commands()]).unwrap();
        drop(tx);
        session.close().wait().unwrap();
        assert_eq!(
            rx.recv_timeout(Duration::from_secs(5)).err(),
            Some(RecvTimeoutError::Disconnected)
        );
    }

    /// Real time drops the per-period messages on a congested link rather than stall the plant's clock; lock-step
    /// and the events never drop.
    #[test]
    fn only_real_time_per_period_messages_are_dropped_on_congestion() {
        for carries in [Carries::Loop, Carries::Record, Carries::Occasional] {
            assert_eq!(
                congestion(carries, Mode::Lockstep),
                CongestionControl::Block
            );
        }
        assert_eq!(
            congestion(Carries::Loop, Mode::Realtime),
            CongestionControl::Drop
        );
        assert_eq!(
            congestion(Carries::Record, Mode::Realtime),
            CongestionControl::Drop
        );
        assert_eq!(
            congestion(Carries::Occasional, Mode::Realtime),
            CongestionControl::Block
        );
    }

    /// A backlog of two periods' sensors and attitudes with an event and a parameter change between them: the
    /// newest sample of each input key is kept, every event and change too, in arrival order.
    #[test]
    fn a_backlog_keeps_the_newest_sample_of_each_input_and_every_event() {
        let sample =
            |key: &str, payload: &str| Input::Sample(key.into(), payload.as_bytes().to_vec());
        let (events, changed) = ("events".to_string(), "changed".to_string());
        let mut queued: std::collections::VecDeque<Input> = [
            sample("sensors", "s1"),
            sample("events", "e1"),
            sample("attitude", "a1"),
            sample("changed", "c1"),
            sample("sensors", "s2"),
            sample("events", "e2"),
            sample("attitude", "a2"),
            sample("changed", "c2"),
        ]
        .into();
        newest_inputs_only(&mut queued, &[&events, &changed]);
        let left: Vec<String> = queued
            .iter()
            .map(|i| match i {
                Input::Sample(_, b) => String::from_utf8_lossy(b).into_owned(),
                Input::Query(..) => "query".into(),
            })
            .collect();
        assert_eq!(left, ["e1", "c1", "s2", "e2", "a2", "c2"]);
    }

    /// Latencies of 1, 2, …, 100 × 100 µs (made from instants, no clock read): the median is the 50th, the 99th
    /// percentile the 99th, each to its 5 µs bin; a repeated or unmatched period's commands count nothing, and a
    /// latency past the bins is still the largest.
    #[test]
    fn latencies_are_counted_once_per_period_and_read_as_quantiles() {
        let t0 = Instant::now();
        let at = |us: u64| t0 + Duration::from_micros(us);
        let mut l = Latencies::new();
        assert_eq!(l.quantile(0.5), None);
        for k in 0..100u64 {
            l.sent(k, at(k * 10_000));
            l.received(k, at(k * 10_000 + (k + 1) * 100));
            // The same period again, later: not counted.
            l.received(k, at(k * 10_000 + 9_000));
        }
        // Commands of a period whose sensors were never sent here.
        l.received(500, at(2_000_000));
        let close = |a: Option<f64>, b: f64| (a.unwrap() - b).abs() < Latencies::BIN * 1.01;
        assert!(close(l.quantile(0.5), 5e-3), "{:?}", l.quantile(0.5));
        assert!(close(l.quantile(0.99), 9.9e-3), "{:?}", l.quantile(0.99));
        assert!(close(l.quantile(1.0), 10e-3));
        l.sent(100, at(3_000_000));
        l.received(100, at(3_080_000));
        let mut report = RealtimeReport::default();
        l.report(&mut report);
        assert_eq!(report.latency_max, Some(0.08));
        assert!(close(report.latency_p50, 5.1e-3), "{report:?}");
    }
}
