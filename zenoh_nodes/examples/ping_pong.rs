//! The transport's own floor under the lock-step loop: two zenoh sessions on loopback, peers as the nodes of
//! `spinal launch` are (one listens, the other connects; zenoh_config/peer.json5), with the nodes' publishers
//! (reliable, blocking on congestion). The ping session puts a payload the size of the sensor message (the
//! envelope of the default scenario's first `Sensors`) and waits for the pong session to put it back: one round
//! trip, two hops, where a lock-step period has four (sensors, attitude, cpg output, commands) on its critical
//! path. Prints the round trips per second; `bench/zenoh_loop.py` sets them beside the loop's cycles.
//!
//! `cargo run --release -p spinal-zenoh --example ping_pong -- [--port P] [--round-trips N]`

use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

use clap::Parser;
use zenoh::Wait;

use spinal_runner::Scenario;
use spinal_zenoh::envelope::schema;
use spinal_zenoh::{Envelope, nodes};

#[derive(Parser)]
struct Args {
    /// The loopback port the pong session listens on.
    #[arg(long, default_value_t = 7460)]
    port: u16,
    /// Timed round trips (after as many untimed ones to warm up).
    #[arg(long, default_value_t = 20_000)]
    round_trips: u32,
}

fn session(listen: &[String], connect: &[String]) -> zenoh::Session {
    let mut config = zenoh::Config::from_json5(spinal_zenoh::DEFAULT_PEER_CONFIG).unwrap();
    let list = |v: &[String]| serde_json::to_string(v).unwrap();
    config
        .insert_json5("listen/endpoints", &list(listen))
        .unwrap();
    config
        .insert_json5("connect/endpoints", &list(connect))
        .unwrap();
    zenoh::open(config).wait().unwrap()
}

fn main() {
    let args = Args::parse();
    let sensors = Scenario::default_scenario()
        .build()
        .unwrap()
        .plant
        .sensors();
    let payload = Envelope::new(schema::SENSORS, "r1", 0, &sensors).encode();
    let endpoint = vec![format!("tcp/127.0.0.1:{}", args.port)];

    let pong = session(&endpoint, &[]);
    let back = nodes::publisher(&pong, "bench/pong".into(), nodes::Carries::Loop).unwrap();
    let _echo = pong
        .declare_subscriber("bench/ping")
        .callback(move |s| back.put(s.payload().clone()).wait().unwrap())
        .wait()
        .unwrap();

    let ping = session(&[], &endpoint);
    let out = nodes::publisher(&ping, "bench/ping".into(), nodes::Carries::Loop).unwrap();
    let (tx, rx) = channel();
    let _returns = ping
        .declare_subscriber("bench/pong")
        .callback(move |_| {
            let _ = tx.send(());
        })
        .wait()
        .unwrap();
    // Until the subscriptions have crossed: the first pings may find no route yet.
    loop {
        out.put(payload.clone()).wait().unwrap();
        if rx.recv_timeout(Duration::from_millis(100)).is_ok() {
            break;
        }
    }
    while rx.try_recv().is_ok() {}
    let round_trip = || {
        out.put(payload.clone()).wait().unwrap();
        rx.recv_timeout(Duration::from_secs(10))
            .expect("the pong came back");
    };
    (0..args.round_trips).for_each(|_| round_trip());
    let start = Instant::now();
    (0..args.round_trips).for_each(|_| round_trip());
    let wall = start.elapsed().as_secs_f64();
    println!(
        "ping-pong: {} round trips of {} bytes in {wall:.3} s: {:.0} round trips/s ({:.1} us each)",
        args.round_trips,
        payload.len(),
        args.round_trips as f64 / wall,
        wall / args.round_trips as f64 * 1e6
    );
}
