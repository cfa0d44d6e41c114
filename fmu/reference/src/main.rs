//! `spinal-fmu-reference [SCENARIO.toml] [--duration S] [--out FILE]`
//!
//! The in-process reference for the FMU tests: builds the scenario (default: the embedded default), steps
//! `spinal_runner::ClosedLoop::step` — the one schedule — and writes one JSON line per control period:
//! `{"t": t_k, "sensors": {<FMU name>: value, ...}, "torques": {<FMU name>: value, ...}}` with the sensor and
//! torque names of `spinal-fmu-signals` (the same names the two FMUs use). Floats are printed in shortest
//! round-trip form, so a reader gets the exact f64 values. Until the MCAP trace and `spinal compare` can be used
//! for this, the Python FMU tests compare against this dump.

use spinal_fmi2::{Causality, Value};
use spinal_fmu_signals::{read_sensor, sensor_variables, torque_variables};
use spinal_runner::Scenario;
use std::io::Write;

fn main() {
    if let Err(e) = run() {
        eprintln!("spinal-fmu-reference: {e}");
        std::process::exit(2);
    }
}

fn json(v: Value) -> serde_json::Value {
    match v {
        Value::Real(x) => serde_json::json!(x),
        Value::Boolean(b) => serde_json::json!(b),
        Value::Integer(i) => serde_json::json!(i),
        Value::String(s) => serde_json::json!(s),
    }
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let (mut scenario, mut duration, mut out) = (None, None, None);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--duration" => {
                let v = args.next().ok_or("--duration needs a value")?;
                duration = Some(
                    v.parse::<f64>()
                        .map_err(|e| format!("--duration {v}: {e}"))?,
                );
            }
            "--out" => out = Some(args.next().ok_or("--out needs a path")?),
            "-h" | "--help" => {
                println!("usage: spinal-fmu-reference [SCENARIO.toml] [--duration S] [--out FILE]");
                return Ok(());
            }
            s if !s.starts_with('-') => scenario = Some(s.to_string()),
            s => return Err(format!("unknown option {s}")),
        }
    }
    let mut s = match &scenario {
        Some(p) => Scenario::load(std::path::Path::new(p)).map_err(|e| e.to_string())?,
        None => Scenario::default_scenario(),
    };
    if let Some(d) = duration {
        s.duration = d;
    }
    let mut lp = s.build().map_err(|e| e.to_string())?;
    let steps = s.periods();
    let sensors = sensor_variables(Causality::Output);
    let torques = torque_variables(Causality::Output);
    let mut w: Box<dyn Write> = match &out {
        Some(p) => Box::new(std::io::BufWriter::new(
            std::fs::File::create(p).map_err(|e| format!("{p}: {e}"))?,
        )),
        None => Box::new(std::io::BufWriter::new(std::io::stdout())),
    };
    for _ in 0..steps {
        let p = match lp.step() {
            Ok(p) => p,
            Err(e) => {
                eprintln!(
                    "spinal-fmu-reference: stopped at t = {}: {e}",
                    lp.plant.time()
                );
                break;
            }
        };
        let mut sj = serde_json::Map::new();
        for (v, slot) in &sensors {
            sj.insert(v.name.clone(), json(read_sensor(&p.sensors, *slot)));
        }
        let mut tj = serde_json::Map::new();
        for (v, (leg, joint)) in &torques {
            tj.insert(
                v.name.clone(),
                serde_json::json!(p.commands.leg(*leg).torque(*joint)),
            );
        }
        let line = serde_json::json!({ "t": p.sensors.time, "sensors": sj, "torques": tj });
        writeln!(w, "{line}").map_err(|e| e.to_string())?;
    }
    w.flush().map_err(|e| e.to_string())
}
