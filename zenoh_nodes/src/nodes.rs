//! The nodes: plant, vestibular, cpg, reflex (or the combined controller), recorder. Thin adapters: they move
//! messages between Zenoh and the sans-IO cores.
//!
//! **Start-up.** A node subscribes, then declares `alive/<node>`; once it sees the `alive` tokens of every node
//! that consumes its outputs (whose subscriptions, declared before their tokens, have then reached it) it declares
//! `ready/<node>`. The plant starts step 0 when every node is ready, so no message of the run can be missed.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::{Duration, Instant};

use serde::Serialize;
use zenoh::bytes::Encoding;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::query::{Query, Queryable};
use zenoh::{Session, Wait};

use spinal_controller::{Controller, CpgOutput, ReflexFeedback};
use spinal_msgs::{Attitude, Commands, Leg, Reflex, Sensors};
use spinal_plant::PlantSnapshot;
use spinal_runner::{Period, RunRecorder, Scenario};

use crate::envelope::{Decoder, Envelope, RunEvent, schema};
use crate::keys::{self, Keys};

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
    Query(Query),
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

/// A reliable publisher that blocks rather than drops when the link is congested (lock-step must lose nothing).
fn publisher(session: &Session, key: String) -> Result<Publisher<'static>, String> {
    session
        .declare_publisher(key)
        .congestion_control(CongestionControl::Block)
        .encoding(Encoding::APPLICATION_JSON)
        .wait()
        .map_err(err)
}

/// The subscriptions feeding a node's queue, the queue's sender (for queries) and its receiver.
type Queue = (Vec<Subscriber<()>>, Sender<Input>, Receiver<Input>);

/// Subscribes the keys into one queue, so a node reads its inputs in arrival order from a single place (the
/// sender is for the queries of the same node).
fn subscribe(
    session: &Session,
    keys: &[String],
) -> Result<Queue, String> {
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

/// The inputs of the periods still being gathered from several keys, in any arrival order.
struct Gather<P> {
    pending: BTreeMap<u64, P>,
    next: u64,
}

impl<P: Default> Gather<P> {
    fn new() -> Self {
        Gather {
            pending: BTreeMap::new(),
            next: 0,
        }
    }

    /// The slot of period `seq`, unless that period is done.
    fn slot(&mut self, seq: u64) -> Option<&mut P> {
        (seq >= self.next).then(|| self.pending.entry(seq).or_default())
    }

    /// The next period in order, once `complete`.
    fn take(&mut self, complete: impl Fn(u64, &P) -> bool) -> Option<(u64, P)> {
        let k = self.next;
        if !self.pending.get(&k).is_some_and(|p| complete(k, p)) {
            return None;
        }
        let p = self.pending.remove(&k)?;
        self.next = k + 1;
        Some((k, p))
    }
}

/// Reads a controller-side node's inputs until the plant's end-of-run event: parameter queries and changes go to
/// `params`, every other sample to `on`.
fn serve(
    rx: &Receiver<Input>,
    setup: &NodeSetup,
    node: &str,
    decoder: &mut Decoder,
    controller: &mut Controller,
    params: &Parameters,
    mut on: impl FnMut(&mut Decoder, &mut Controller, &str, &[u8]) -> Result<(), String>,
) -> Result<RunEvent, String> {
    let events = setup.keys.events();
    loop {
        let (key, bytes) = match recv(rx, setup, node, "inputs")? {
            Input::Query(query) => {
                params.answer(&query, controller);
                continue;
            }
            Input::Sample(key, bytes) => (key, bytes),
        };
        if key == events {
            if let Some(e) = decoder.decode::<RunEvent>(&key, schema::EVENT, &bytes) {
                log(node, &format!("run over: {:?}", e.data));
                return Ok(e.data);
            }
        } else if key == params.changed {
            params.apply(decoder, controller, &key, &bytes);
        } else {
            on(decoder, controller, &key, &bytes)?;
        }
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
    changed: String,
    changed_pub: Option<Publisher<'static>>,
    _queryables: Vec<Queryable<()>>,
}

impl Parameters {
    fn declare(
        session: &Session,
        setup: &NodeSetup,
        node: &'static str,
        tx: &Sender<Input>,
    ) -> Result<Parameters, String> {
        let k_ = &setup.keys;
        let authority = node == keys::REFLEX || node == keys::CONTROLLER;
        let mut served = vec![k_.parameters_of(node)];
        if authority {
            served.push(k_.parameters());
        }
        let mut queryables = Vec::new();
        for key in served {
            let tx = tx.clone();
            queryables.push(
                session
                    .declare_queryable(key)
                    .callback(move |q| {
                        let _ = tx.send(Input::Query(q));
                    })
                    .wait()
                    .map_err(err)?,
            );
        }
        let changed_pub = if authority {
            Some(publisher(session, k_.parameters_changed())?)
        } else {
            None
        };
        Ok(Parameters {
            node,
            robot: k_.robot.clone(),
            changed: k_.parameters_changed(),
            changed_pub,
            _queryables: queryables,
        })
    }

    /// Answers one query; a failed reply (the querier gone) is only logged: the loop must go on.
    fn answer(&self, query: &Query, controller: &mut Controller) {
        let request = match query.payload() {
            Some(p) if !p.is_empty() => String::from_utf8_lossy(&p.to_bytes()).into_owned(),
            _ => query.parameters().as_str().to_string(),
        };
        let request = request.trim();
        let result = if request.is_empty() {
            Ok(serde_json::to_vec(controller.params()).expect("parameters serialize"))
        } else if query
            .key_expr()
            .as_str()
            .ends_with(&format!("/{}", self.node))
        {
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
                .reply(query.key_expr().clone(), body)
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
                "key": e.key, "reason": e.message, "error": e.to_string(),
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
        let now = serde_json::to_value(controller.params()).expect("parameters serialize");
        // The key was just set, so every part and index exists.
        let mut at = &now;
        for part in key.split('.') {
            let mut pieces = part.split('[');
            at = &at[pieces.next().unwrap_or(part)];
            for index in pieces {
                at = &at[index.trim_end_matches(']').parse::<usize>().unwrap_or(0)];
            }
        }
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

fn recv(rx: &Receiver<Input>, setup: &NodeSetup, node: &str, what: &str) -> Result<Input, String> {
    rx.recv_timeout(setup.timeout).map_err(|e| match e {
        RecvTimeoutError::Timeout => {
            format!("{node}: no {what} for {:?}: a peer is gone", setup.timeout)
        }
        RecvTimeoutError::Disconnected => format!("{node}: the session closed"),
    })
}

fn periods(s: &Scenario) -> u64 {
    (s.duration / s.control_period).round() as u64
}

/// The plant node, lock-step: publish `Sensors_k`, wait for `Commands_k`, hold them over [t_k, t_k + h], publish the
/// state at t_k + h. It starts step 0 once every node is ready, and ends the run when they have left.
pub fn run_plant(setup: &NodeSetup) -> Result<(), String> {
    const NODE: &str = keys::PLANT;
    let mut plant = setup.scenario.build().map_err(err)?.plant;
    let h = setup.scenario.control_period;
    let k_ = &setup.keys;
    let session = open(setup, NODE)?;
    let sensors_pub = publisher(&session, k_.sensors())?;
    let state_pub = publisher(&session, k_.plant_state())?;
    let events_pub = publisher(&session, k_.events())?;
    let (_subs, _tx, rx) = subscribe(&session, &[k_.commands()])?;
    let _presence = announce(&session, setup, NODE)?;
    let mut ready: Vec<&str> = setup.controller_nodes().to_vec();
    ready.push(keys::RECORDER);
    let mut alive = ready.clone();
    alive.extend(setup.wait_for.iter().map(String::as_str));
    wait_peers(&session, setup, NODE, Token::Alive, &alive, false)?;
    wait_peers(&session, setup, NODE, Token::Ready, &ready, false)?;
    let steps = periods(&setup.scenario);
    log(
        NODE,
        &format!("peers up; lock-step for {steps} periods of {h} s"),
    );
    let mut decoder = Decoder::new(NODE);
    let robot = &k_.robot;
    let started = Instant::now();
    let mut stopped = None;
    let mut done = 0;
    'run: for k in 0..steps {
        let sensors = plant.sensors();
        put(
            &sensors_pub,
            &Envelope::new(schema::SENSORS, robot, k, &sensors),
        )?;
        let commands = loop {
            let Input::Sample(key, bytes) = recv(&rx, setup, NODE, "commands")? else {
                continue;
            };
            match decoder.decode::<Commands>(&key, schema::COMMANDS, &bytes) {
                Some(e) if e.seq == k => break e.data,
                Some(e) => log(
                    NODE,
                    &format!("ignored commands of period {} at {k}", e.seq),
                ),
                None => {}
            }
        };
        if let Err(e) = plant.hold_commands(&commands) {
            stopped = Some(e.to_string());
            break 'run;
        }
        if let Err(e) = plant.advance(h) {
            stopped = Some(e.to_string());
            break 'run;
        }
        put(
            &state_pub,
            &Envelope::new(schema::PLANT_STATE, robot, k, plant.snapshot()),
        )?;
        done = k + 1;
    }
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
    report_dropped(NODE, &decoder);
    let end = RunEvent::End {
        periods: done,
        stopped: stopped.clone(),
    };
    put(&events_pub, &Envelope::new(schema::EVENT, robot, done, end))?;
    // The peers leave once they have all they need; closing before would drop what is still queued for them.
    wait_peers(&session, setup, NODE, Token::Alive, &ready, true)?;
    session.close().wait().map_err(err)?;
    match stopped {
        Some(s) => Err(format!("{NODE}: the run stopped early: {s}")),
        None => Ok(()),
    }
}

/// The vestibular node: `Sensors_k` in, `Attitude_k` out (`Controller::vestibular_stage`).
pub fn run_vestibular(setup: &NodeSetup) -> Result<(), String> {
    const NODE: &str = keys::VESTIBULAR;
    let mut controller = setup.scenario.build().map_err(err)?.controller;
    let h = setup.scenario.control_period;
    let k_ = &setup.keys;
    let session = open(setup, NODE)?;
    let attitude_pub = publisher(&session, k_.attitude())?;
    let (_subs, tx, rx) = subscribe(
        &session,
        &[k_.sensors(), k_.events(), k_.parameters_changed()],
    )?;
    let params = Parameters::declare(&session, setup, NODE, &tx)?;
    let presence = announce(&session, setup, NODE)?;
    let mut decoder = Decoder::new(NODE);
    let mut periods: Gather<Option<Sensors>> = Gather::new();
    let robot = &k_.robot;
    serve(
        &rx,
        setup,
        NODE,
        &mut decoder,
        &mut controller,
        &params,
        |d, controller, key, bytes| {
            if let Some(e) = d.decode::<Sensors>(key, schema::SENSORS, bytes)
                && let Some(slot) = periods.slot(e.seq)
            {
                *slot = Some(e.data);
            }
            while let Some((k, Some(sensors))) = periods.take(|_, p| p.is_some()) {
                let attitude = controller.vestibular_stage(&sensors, h);
                put(
                    &attitude_pub,
                    &Envelope::new(schema::ATTITUDE, robot, k, attitude),
                )?;
            }
            Ok(())
        },
    )?;
    report_dropped(NODE, &decoder);
    drop(presence);
    session.close().wait().map_err(err)
}

#[derive(Default)]
struct CpgInputs {
    sensors: Option<Sensors>,
    attitude: Option<Attitude>,
    /// The reflex's feedback of period k − 1.
    feedback: Option<ReflexFeedback>,
}

/// The cpg node: `Sensors_k`, `Attitude_k` and the reflex's feedback of period k − 1 in, the cpg output of period
/// k out (`Controller::cpg_stage`).
pub fn run_cpg(setup: &NodeSetup) -> Result<(), String> {
    const NODE: &str = keys::CPG;
    let mut controller = setup.scenario.build().map_err(err)?.controller;
    let h = setup.scenario.control_period;
    let k_ = &setup.keys;
    let session = open(setup, NODE)?;
    let cpg_pub = publisher(&session, k_.cpg())?;
    let inputs = [k_.sensors(), k_.attitude(), k_.feedback()];
    let mut subscribed = inputs.to_vec();
    subscribed.extend([k_.events(), k_.parameters_changed()]);
    let (_subs, tx, rx) = subscribe(&session, &subscribed)?;
    let params = Parameters::declare(&session, setup, NODE, &tx)?;
    let presence = announce(&session, setup, NODE)?;
    let mut decoder = Decoder::new(NODE);
    let mut periods: Gather<CpgInputs> = Gather::new();
    // Period 0 has no period before it: the reflex layer's initial state, as in process.
    let initial = controller.reflex_feedback();
    let robot = &k_.robot;
    serve(
        &rx,
        setup,
        NODE,
        &mut decoder,
        &mut controller,
        &params,
        |d, controller, key, bytes| {
            match inputs.iter().position(|t| t == key) {
                Some(0) => {
                    if let Some(e) = d.decode::<Sensors>(key, schema::SENSORS, bytes)
                        && let Some(slot) = periods.slot(e.seq)
                    {
                        slot.sensors = Some(e.data);
                    }
                }
                Some(1) => {
                    if let Some(e) = d.decode::<Attitude>(key, schema::ATTITUDE, bytes)
                        && let Some(slot) = periods.slot(e.seq)
                    {
                        slot.attitude = Some(e.data);
                    }
                }
                Some(2) => {
                    if let Some(e) = d.decode::<ReflexFeedback>(key, schema::FEEDBACK, bytes)
                        && let Some(slot) = periods.slot(e.seq + 1)
                    {
                        slot.feedback = Some(e.data);
                    }
                }
                _ => {}
            }
            while let Some((k, p)) = periods.take(|k, p| {
                p.sensors.is_some() && p.attitude.is_some() && (k == 0 || p.feedback.is_some())
            }) {
                let (Some(sensors), Some(attitude)) = (p.sensors, p.attitude) else {
                    unreachable!("taken complete")
                };
                let feedback = p.feedback.unwrap_or(initial);
                let out = controller.cpg_stage(&sensors, &attitude, &feedback, h);
                put(&cpg_pub, &Envelope::new(schema::CPG, robot, k, out))?;
            }
            Ok(())
        },
    )?;
    report_dropped(NODE, &decoder);
    drop(presence);
    session.close().wait().map_err(err)
}

#[derive(Default)]
struct ReflexInputs {
    sensors: Option<Sensors>,
    attitude: Option<Attitude>,
    cpg: Option<CpgOutput>,
}

/// The reflex node: `Sensors_k`, `Attitude_k` and the cpg output of period k in; the feedback for the cpg of
/// period k + 1 and `Commands_k` out (`Controller::reflex_stage`).
pub fn run_reflex(setup: &NodeSetup) -> Result<(), String> {
    const NODE: &str = keys::REFLEX;
    let mut controller = setup.scenario.build().map_err(err)?.controller;
    let h = setup.scenario.control_period;
    let k_ = &setup.keys;
    let session = open(setup, NODE)?;
    let feedback_pub = publisher(&session, k_.feedback())?;
    let commands_pub = publisher(&session, k_.commands())?;
    let inputs = [k_.sensors(), k_.attitude(), k_.cpg()];
    let mut subscribed = inputs.to_vec();
    subscribed.push(k_.events());
    let (_subs, tx, rx) = subscribe(&session, &subscribed)?;
    let params = Parameters::declare(&session, setup, NODE, &tx)?;
    let presence = announce(&session, setup, NODE)?;
    let mut decoder = Decoder::new(NODE);
    let mut periods: Gather<ReflexInputs> = Gather::new();
    let robot = &k_.robot;
    serve(
        &rx,
        setup,
        NODE,
        &mut decoder,
        &mut controller,
        &params,
        |d, controller, key, bytes| {
            match inputs.iter().position(|t| t == key) {
                Some(0) => {
                    if let Some(e) = d.decode::<Sensors>(key, schema::SENSORS, bytes)
                        && let Some(slot) = periods.slot(e.seq)
                    {
                        slot.sensors = Some(e.data);
                    }
                }
                Some(1) => {
                    if let Some(e) = d.decode::<Attitude>(key, schema::ATTITUDE, bytes)
                        && let Some(slot) = periods.slot(e.seq)
                    {
                        slot.attitude = Some(e.data);
                    }
                }
                Some(2) => {
                    if let Some(e) = d.decode::<CpgOutput>(key, schema::CPG, bytes)
                        && let Some(slot) = periods.slot(e.seq)
                    {
                        slot.cpg = Some(e.data);
                    }
                }
                _ => {}
            }
            while let Some((k, p)) =
                periods.take(|_, p| p.sensors.is_some() && p.attitude.is_some() && p.cpg.is_some())
            {
                let (Some(sensors), Some(attitude), Some(cpg)) = (p.sensors, p.attitude, p.cpg)
                else {
                    unreachable!("taken complete")
                };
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
        },
    )?;
    report_dropped(NODE, &decoder);
    drop(presence);
    session.close().wait().map_err(err)
}

/// The combined controller node: `Sensors_k` in; `Attitude_k`, the cpg output and `Commands_k` out
/// (`Controller::step`, the stages composed in one process).
pub fn run_controller(setup: &NodeSetup) -> Result<(), String> {
    const NODE: &str = keys::CONTROLLER;
    let mut controller = setup.scenario.build().map_err(err)?.controller;
    let h = setup.scenario.control_period;
    let k_ = &setup.keys;
    let session = open(setup, NODE)?;
    let attitude_pub = publisher(&session, k_.attitude())?;
    let cpg_pub = publisher(&session, k_.cpg())?;
    let commands_pub = publisher(&session, k_.commands())?;
    let (_subs, tx, rx) = subscribe(&session, &[k_.sensors(), k_.events()])?;
    let params = Parameters::declare(&session, setup, NODE, &tx)?;
    let presence = announce(&session, setup, NODE)?;
    let mut decoder = Decoder::new(NODE);
    let mut periods: Gather<Option<Sensors>> = Gather::new();
    let robot = &k_.robot;
    serve(
        &rx,
        setup,
        NODE,
        &mut decoder,
        &mut controller,
        &params,
        |d, controller, key, bytes| {
            if let Some(e) = d.decode::<Sensors>(key, schema::SENSORS, bytes)
                && let Some(slot) = periods.slot(e.seq)
            {
                *slot = Some(e.data);
            }
            while let Some((k, Some(sensors))) = periods.take(|_, p| p.is_some()) {
                let commands = controller.step(&sensors, h);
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
                put(
                    &commands_pub,
                    &Envelope::new(schema::COMMANDS, robot, k, &commands),
                )?;
            }
            Ok(())
        },
    )?;
    report_dropped(NODE, &decoder);
    drop(presence);
    session.close().wait().map_err(err)
}

#[derive(Default)]
struct Partial {
    sensors: Option<Sensors>,
    attitude: Option<Attitude>,
    cpg: Option<CpgOutput>,
    commands: Option<Commands>,
    state: Option<PlantSnapshot>,
}

/// The recorder node: the same MCAP channels as `spinal run` (`spinal_runner::RunRecorder`). It keeps a plant of
/// its own built from the scenario and restores the plant's published state into it, so the ground truth, the
/// frames and the scene come from the very code `spinal run` uses.
pub fn run_recorder(setup: &NodeSetup, out: &Path) -> Result<(), String> {
    const NODE: &str = keys::RECORDER;
    let lp = setup.scenario.build().map_err(err)?;
    let mut plant = lp.plant;
    let parameters = lp.controller.params().to_toml();
    let mut recorder =
        RunRecorder::create(out, &setup.scenario, &plant, &parameters).map_err(err)?;
    let k_ = &setup.keys;
    let session = open(setup, NODE)?;
    let topics = [
        k_.sensors(),
        k_.attitude(),
        k_.cpg(),
        k_.commands(),
        k_.plant_state(),
        k_.events(),
    ];
    let (_subs, _tx, rx) = subscribe(&session, &topics)?;
    let presence = announce(&session, setup, NODE)?;
    let mut decoder = Decoder::new(NODE);
    let mut periods: Gather<Partial> = Gather::new();
    let mut end = None;
    while end.is_none_or(|n| periods.next < n) {
        let Input::Sample(key, bytes) = recv(&rx, setup, NODE, "messages")? else {
            continue;
        };
        if key == topics[5] {
            if let Some(e) = decoder.decode::<RunEvent>(&key, schema::EVENT, &bytes) {
                let RunEvent::End { periods, .. } = e.data;
                end = Some(periods);
            }
            continue;
        }
        macro_rules! take {
            ($ty:ty, $schema:expr, $field:ident) => {
                if let Some(e) = decoder.decode::<$ty>(&key, $schema, &bytes)
                    && let Some(slot) = periods.slot(e.seq)
                {
                    slot.$field = Some(e.data);
                }
            };
        }
        match topics.iter().position(|t| *t == key) {
            Some(0) => take!(Sensors, schema::SENSORS, sensors),
            Some(1) => take!(Attitude, schema::ATTITUDE, attitude),
            Some(2) => take!(CpgOutput, schema::CPG, cpg),
            Some(3) => take!(Commands, schema::COMMANDS, commands),
            Some(4) => take!(PlantSnapshot, schema::PLANT_STATE, state),
            _ => {}
        }
        // Record every complete period, in order.
        while let Some((_, p)) = periods.take(|_, p| {
            p.sensors.is_some()
                && p.attitude.is_some()
                && p.cpg.is_some()
                && p.commands.is_some()
                && p.state.is_some()
        }) {
            let (Some(sensors), Some(attitude), Some(cpg), Some(commands), Some(state)) =
                (p.sensors, p.attitude, p.cpg, p.commands, p.state)
            else {
                unreachable!("taken complete")
            };
            // The ground truth at t_k is the plant's before the period; the frames are taken after it.
            let truth = plant.ground_truth();
            plant.restore(state).map_err(err)?;
            let period = Period {
                sensors,
                attitude,
                cpg: cpg.cpg,
                commands,
                truth,
            };
            recorder.record(period, &plant).map_err(err)?;
        }
    }
    recorder.finish().map_err(err)?;
    log(
        NODE,
        &format!("{} periods written to {}", periods.next, out.display()),
    );
    report_dropped(NODE, &decoder);
    drop(presence);
    session.close().wait().map_err(err)?;
    Ok(())
}
