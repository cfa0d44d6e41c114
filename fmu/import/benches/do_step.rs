//! `fmi2DoStep` through the `fmi` crate against the same step in process, side by side in one run.
//!
//! In process, a controller period is `Controller::step(sensors, h)` and a plant period is
//! `Plant::hold_commands` + `Plant::advance(h)` + `Plant::sensors` + `Plant::ground_truth` (what the plant FMU's
//! step computes for its outputs). Through the importer, the same period is `fmi2DoStep` alone, and then with the
//! exchange a master does every period (the controller: set every sensor input, step, get every torque; the
//! plant: set every torque, step, get every sensor). Blocks of steps alternate between the two so that both see
//! the same load on a shared machine; the figures are the medians over the blocks, and the ratio is FMU /
//! in-process (the goal: an overhead below 10 %).
//!
//! `cargo build --release --workspace && cargo bench -p spinal-fmu-import --bench do_step` (packs the FMUs from
//! the built cdylibs first, like the tests).

use fmi::fmi2::instance::CoSimulation;
use spinal_controller::Controller;
use spinal_fmi2::Causality;
use spinal_fmu_import::{CONTROLLER, PLANT, SensorPort, TorquePort, import, initialized, packed};
use spinal_msgs::{Commands, Sensors};
use spinal_runner::Scenario;
use std::hint::black_box;
use std::time::Instant;

const H: f64 = 1e-3;
const BLOCKS: usize = 21;

/// The standing robot's reading of the controller benchmark (components/controller/benches/step.rs): all feet
/// down, joints at rest, so every layer runs its full path.
fn standing_sensors() -> Sensors {
    let mut s = Sensors::default();
    for leg in s.legs.iter_mut() {
        leg.hip_pitch.angle = -0.34;
        leg.knee.angle = 0.61;
        leg.foot_contact = true;
        leg.foot_load = 10.0;
    }
    s
}

/// Median seconds per step of `step` over blocks of `n` steps, the blocks of every contender interleaved.
fn interleaved<const K: usize>(n: usize, contenders: &mut [&mut dyn FnMut(); K]) -> [f64; K] {
    let mut times = vec![Vec::with_capacity(BLOCKS); K];
    for _ in 0..BLOCKS {
        for (k, step) in contenders.iter_mut().enumerate() {
            let t0 = Instant::now();
            for _ in 0..n {
                step();
            }
            times[k].push(t0.elapsed().as_secs_f64() / n as f64);
        }
    }
    std::array::from_fn(|k| {
        let mut t = times[k].clone();
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    })
}

fn report(what: &str, [in_process, step, exchange]: [f64; 3]) {
    println!("{what}:");
    println!(
        "  in process                     {:8.2} µs",
        in_process * 1e6
    );
    println!(
        "  fmi2DoStep through fmi         {:8.2} µs   ratio {:.3} ({:+.1} %)",
        step * 1e6,
        step / in_process,
        100.0 * (step / in_process - 1.0)
    );
    println!(
        "  set inputs + step + get outputs {:7.2} µs   ratio {:.3} ({:+.1} %)",
        exchange * 1e6,
        exchange / in_process,
        100.0 * (exchange / in_process - 1.0)
    );
}

/// The communication points of one contender: 0, H, 2H, …
struct Clock(u64);

impl Clock {
    fn tick(&mut self) -> f64 {
        self.0 += 1;
        (self.0 - 1) as f64 * H
    }
}

fn main() {
    let p = packed(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")));
    let (controller, plant) = (import(p, CONTROLLER), import(p, PLANT));
    let machine = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_default();
    println!(
        "machine: {machine}, {} logical CPUs; medians of {BLOCKS} interleaved blocks",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );

    // The controller: one 1 ms control period of the default preset.
    let s = standing_sensors();
    let mut reference = Controller::from_preset(spinal_controller::DEFAULT_PRESET)
        .expect("the FMU's default preset");
    let (mut fmu_a, mut fmu_b) = (
        initialized(&controller, "a", None),
        initialized(&controller, "b", None),
    );
    let (sensors_in, torques_out) = (
        SensorPort::new(&controller, Causality::Input),
        TorquePort::new(&controller, Causality::Output),
    );
    sensors_in.write(&mut fmu_a, &s);
    let (mut ta, mut tb, mut tr) = (Clock(0), Clock(0), Clock(0));
    let times = interleaved(
        2000,
        &mut [
            &mut || {
                black_box(reference.step(
                    &Sensors {
                        time: tr.tick(),
                        ..s
                    },
                    H,
                ));
            },
            &mut || {
                fmu_a.do_step(ta.tick(), H, true).expect("fmi2DoStep");
            },
            &mut || {
                sensors_in.write(&mut fmu_b, black_box(&s));
                fmu_b.do_step(tb.tick(), H, true).expect("fmi2DoStep");
                black_box(torques_out.read(&mut fmu_b));
            },
        ],
    );
    report(
        "NeuralController, one 1 ms period (the default preset, standing sensors)",
        times,
    );

    // The plant: one 1 ms period of the default scenario (five 0.2 ms internal steps), zero torque: it falls
    // and lies on the ground, the same in all three.
    let mut lp = Scenario::default_scenario()
        .build()
        .expect("the default scenario");
    let (fmu_a, mut fmu_b) = (
        initialized(&plant, "a", None),
        initialized(&plant, "b", None),
    );
    let (torques_in, sensors_out) = (
        TorquePort::new(&plant, Causality::Input),
        SensorPort::new(&plant, Causality::Output),
    );
    let zero = Commands::default();
    let (mut ta, mut tb, mut tr) = (Clock(0), Clock(0), Clock(0));
    let times = interleaved(
        200,
        &mut [
            &mut || {
                let commands = Commands {
                    time: tr.tick(),
                    ..zero
                };
                lp.plant.hold_commands(&commands).expect("finite torques");
                lp.plant.advance(H).expect("the plant steps");
                black_box(lp.plant.sensors());
                black_box(lp.plant.ground_truth());
            },
            &mut || {
                fmu_a.do_step(ta.tick(), H, true).expect("fmi2DoStep");
            },
            &mut || {
                torques_in.write(&mut fmu_b, black_box(&zero));
                fmu_b.do_step(tb.tick(), H, true).expect("fmi2DoStep");
                black_box(sensors_out.read(&mut fmu_b));
            },
        ],
    );
    report(
        "QuadrupedPlant, one 1 ms period (default scenario, zero torque)",
        times,
    );
}
