//! The packed FMUs loaded with the `fmi` crate (an importer this project did not write) and compared with the
//! in-process models they wrap: the same numbers, bit for bit, through the C ABI.

use fmi::fmi2::Fmi2Error;
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::traits::{FmiImport, FmiStatus};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spinal_controller::Controller;
use spinal_fmi2::{Causality, Value, VarType};
use spinal_fmu_import::{
    CONTROLLER, PLANT, SensorPort, TorquePort, import, initialized, packed, vr,
};
use spinal_fmu_signals::{sensor_variables, write_sensor};
use spinal_msgs::{Commands, Leg, LegJoint, Reflex, Sensors, SpringDamperState};
use spinal_runner::Scenario;

/// The communication step: the default scenario's control period.
const H: f64 = 1e-3;

fn imports() -> (Fmi2Import, Fmi2Import) {
    let p = packed(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")));
    (import(p, CONTROLLER), import(p, PLANT))
}

fn real(fmu: &mut InstanceCS, import: &Fmi2Import, name: &str) -> f64 {
    let mut x = [0.0];
    fmu.get_real(&[vr(import, name)], &mut x)
        .unwrap_or_else(|e| panic!("fmi2GetReal {name}: {e}"));
    x[0]
}

#[test]
fn the_importer_reads_both_descriptions_and_binaries() {
    let p = packed(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")));
    for id in [CONTROLLER, PLANT] {
        let imp = import(p, id);
        let d = imp.model_description();
        let f = p.fmus.iter().find(|f| f.identifier == id).unwrap();
        assert_eq!(d.fmi_version, "2.0");
        assert_eq!(d.guid, f.guid);
        assert_eq!(d.num_variables(), f.variables);
        assert_eq!(d.variable_naming_convention.as_deref(), Some("structured"));
        let cs = d.co_simulation.as_ref().expect("a co-simulation FMU");
        assert_eq!(cs.model_identifier, id);
        // Value references are the table's indices: the importer must see 0..n without gaps.
        let mut vrs: Vec<u32> = d.get_model_variables().map(|v| v.value_reference).collect();
        vrs.sort();
        assert_eq!(vrs, (0..f.variables as u32).collect::<Vec<_>>());
        let fmu = imp
            .instantiate_cs("probe", false, false)
            .expect("fmi2Instantiate");
        assert_eq!(Common::get_version(&fmu), "2.0");
        assert_eq!(fmu.get_types_platform(), "default");
    }
}

#[test]
fn the_plant_alone_with_zero_torque_falls_onto_its_knees_and_trunk_and_settles() {
    let (_, plant) = imports();
    let mut fmu = initialized(&plant, "plant", Some(3.0));
    let z0 = real(&mut fmu, &plant, "truth.position.z");
    for k in 0..3000 {
        fmu.do_step(k as f64 * H, H, true).expect("fmi2DoStep");
    }
    let z = real(&mut fmu, &plant, "truth.position.z");
    let vz = real(&mut fmu, &plant, "truth.linear_velocity.z");
    let ke = real(&mut fmu, &plant, "truth.kinetic_energy");
    // tekken2.urdf: the trunk box is 0.07 m tall, the hip pitch axis 0.055 m below its centre and the thigh
    // 0.111 m long. Folded legs leave the trunk centre between lying on the box (0.035 m) and resting on
    // vertical thighs (0.166 m); standing straight it would be near 0.3 m.
    assert!(z < z0 - 0.02, "the trunk does not sink: {z0} -> {z}");
    assert!(
        (0.03..0.17).contains(&z),
        "trunk centre at {z} m: not on its knees or trunk"
    );
    assert!(
        vz.abs() < 1e-2 && ke < 1e-3,
        "not settled: v_z = {vz}, E_k = {ke}"
    );
}

/// A random but physically shaped sensor reading: every signal of the controller's inputs drawn in its range.
fn random_sensors(rng: &mut ChaCha8Rng) -> Sensors {
    let mut s = Sensors::default();
    for (v, slot) in sensor_variables(Causality::Input) {
        let value = match v.ty {
            VarType::Boolean => Value::Boolean(rng.random_bool(0.5)),
            _ if v.name.ends_with(".rate") || v.name.starts_with("gyro.") => {
                Value::Real(rng.random_range(-3.0..3.0))
            }
            _ if v.name.ends_with(".foot_load") => Value::Real(rng.random_range(0.0..15.0)),
            _ => Value::Real(rng.random_range(-0.6..0.6)),
        };
        write_sensor(&mut s, slot, &value).expect("a value of the slot's type");
    }
    s
}

/// Every joint torque of `c`, leg by leg in the order of the FMU variables.
fn torques(c: &Commands) -> Vec<f64> {
    Leg::ALL
        .iter()
        .flat_map(|leg| LegJoint::ALL.map(|j| c.leg(*leg).torque(j)))
        .collect()
}

fn state_item(s: SpringDamperState) -> i32 {
    // The enumeration SpringDamperState of the description: A=1, B=2, C=3.
    match s {
        SpringDamperState::A => 1,
        SpringDamperState::B => 2,
        SpringDamperState::C => 3,
    }
}

#[test]
fn controller_outputs_equal_the_in_process_controller_exactly() {
    let (controller, _) = imports();
    let mut fmu = initialized(&controller, "controller", Some(2.0));
    let mut reference = Controller::from_preset(spinal_controller::DEFAULT_PRESET)
        .expect("the FMU's default preset");
    let sensors_in = SensorPort::new(&controller, Causality::Input);
    let torques_out = TorquePort::new(&controller, Causality::Output);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    // Held random readings (changed every 20 periods) let the CPGs and the reflex state machines move.
    let mut s = random_sensors(&mut rng);
    for k in 0..2000 {
        let t = k as f64 * H;
        if k % 20 == 0 {
            s = random_sensors(&mut rng);
        }
        sensors_in.write(&mut fmu, &s);
        fmu.do_step(t, H, true).expect("fmi2DoStep");
        let expected = reference.step(&Sensors { time: t, ..s }, H);
        assert_eq!(
            torques(&torques_out.read(&mut fmu)),
            torques(&expected),
            "torques at t = {t}"
        );
        for leg in Leg::ALL {
            let p = leg.prefix();
            let y = real(&mut fmu, &controller, &format!("{p}.cpg.y"));
            assert_eq!(
                y.to_bits(),
                reference.cpg_state().legs[leg.index()].y.to_bits(),
                "{p}.cpg.y at t = {t}"
            );
            let mut state = [0];
            fmu.get_integer(&[vr(&controller, &format!("{p}.state"))], &mut state)
                .unwrap();
            assert_eq!(
                state[0],
                state_item(expected.leg(leg).state),
                "{p}.state at t = {t}"
            );
            for r in Reflex::ALL {
                let name = format!(
                    "{p}.reflex.{}",
                    serde_json::to_value(r).unwrap().as_str().unwrap()
                );
                let mut on = [0];
                fmu.get_boolean(&[vr(&controller, &name)], &mut on).unwrap();
                assert_eq!(
                    on[0] != 0,
                    expected.events.legs[leg.index()].contains(r),
                    "{name} at t = {t}"
                );
            }
        }
        let a = reference.attitude();
        assert_eq!(
            real(&mut fmu, &controller, "attitude.pitch").to_bits(),
            a.pitch.to_bits()
        );
        assert_eq!(
            real(&mut fmu, &controller, "attitude.roll").to_bits(),
            a.roll.to_bits()
        );
    }
}

/// Periods of the one schedule with both FMUs: plant outputs → controller inputs, controller step, torques →
/// plant inputs, plant step. Returns every period's sensors and torques.
fn closed_loop(
    controller: &Fmi2Import,
    plant: &Fmi2Import,
    name: &str,
    periods: usize,
) -> Vec<(Sensors, Commands)> {
    let mut c = initialized(
        controller,
        &format!("{name}.controller"),
        Some(periods as f64 * H),
    );
    let mut p = initialized(plant, &format!("{name}.plant"), Some(periods as f64 * H));
    let (sensors_out, sensors_in) = (
        SensorPort::new(plant, Causality::Output),
        SensorPort::new(controller, Causality::Input),
    );
    let (torques_out, torques_in) = (
        TorquePort::new(controller, Causality::Output),
        TorquePort::new(plant, Causality::Input),
    );
    (0..periods)
        .map(|k| {
            let t = k as f64 * H;
            let s = Sensors {
                time: t,
                ..sensors_out.read(&mut p)
            };
            sensors_in.write(&mut c, &s);
            c.do_step(t, H, true).expect("controller fmi2DoStep");
            let commands = torques_out.read(&mut c);
            torques_in.write(&mut p, &commands);
            p.do_step(t, H, true).expect("plant fmi2DoStep");
            (s, commands)
        })
        .collect()
}

#[test]
fn the_pair_in_the_one_schedule_equals_the_in_process_closed_loop() {
    let (controller, plant) = imports();
    let periods = 2000;
    let through_fmi = closed_loop(&controller, &plant, "loop", periods);
    let mut lp = Scenario::default_scenario()
        .build()
        .expect("the default scenario");
    for (k, (s, c)) in through_fmi.iter().enumerate() {
        let period = lp.step().expect("the in-process loop runs");
        // The FMU outputs carry no time stamp (the master's clock is the time): everything else is compared.
        let untimed = |s: &Sensors| Sensors { time: 0.0, ..*s };
        assert_eq!(
            untimed(s),
            untimed(&period.sensors),
            "sensors of period {k}"
        );
        assert_eq!(
            torques(c),
            torques(&period.commands),
            "torques of period {k}"
        );
    }
}

#[test]
fn two_closed_loops_in_parallel_threads_agree_with_one_alone() {
    let (controller, plant) = imports();
    let periods = 1000;
    let alone = closed_loop(&controller, &plant, "alone", periods);
    let (a, b) = std::thread::scope(|scope| {
        let a = scope.spawn(|| closed_loop(&controller, &plant, "a", periods));
        let b = scope.spawn(|| closed_loop(&controller, &plant, "b", periods));
        (a.join().unwrap(), b.join().unwrap())
    });
    assert_eq!(a, alone);
    assert_eq!(b, alone);
}

#[test]
fn fmu_state_through_the_importer_resumes_exactly_in_this_and_another_instance() {
    let (_, plant) = imports();
    let mut fmu = initialized(&plant, "plant", Some(1.0));
    let torques = TorquePort::new(&plant, Causality::Input);
    let sensors = SensorPort::new(&plant, Causality::Output);
    let mut push = Commands::default();
    push.legs[0].set_torque(LegJoint::HipPitch, 0.3);
    push.legs[3].set_torque(LegJoint::Knee, -0.2);
    torques.write(&mut fmu, &push);
    for k in 0..200 {
        fmu.do_step(k as f64 * H, H, true).unwrap();
    }
    let saved = fmu.get_fmu_state().expect("fmi2GetFMUstate");
    let bytes = fmu
        .serialize_fmu_state(&saved)
        .expect("fmi2SerializeFMUstate");
    let run = |fmu: &mut InstanceCS| -> Vec<Sensors> {
        (200..400)
            .map(|k| {
                fmu.do_step(k as f64 * H, H, true).unwrap();
                sensors.read(fmu)
            })
            .collect()
    };
    let first = run(&mut fmu);
    fmu.set_fmu_state(&saved).ok().expect("fmi2SetFMUstate");
    assert_eq!(run(&mut fmu), first, "get → step → set → step");
    let mut other = plant.instantiate_cs("other", false, false).unwrap();
    let state = other
        .deserialize_fmu_state(&bytes)
        .expect("fmi2DeSerializeFMUstate");
    other
        .set_fmu_state(&state)
        .ok()
        .expect("fmi2SetFMUstate of a deserialized state");
    assert_eq!(
        run(&mut other),
        first,
        "serialized in one instance, resumed in another"
    );
}

#[test]
fn bad_calls_come_back_as_fmi2_error_and_reset_recovers() {
    let (controller, _) = imports();
    let mut fmu = controller.instantiate_cs("bad", false, false).unwrap();
    // Not initialized yet.
    assert!(matches!(fmu.do_step(0.0, H, true), Err(Fmi2Error::Error)));
    fmu.reset().unwrap();
    let angle = vr(&controller, "lf.hip_pitch.angle");
    assert!(matches!(
        fmu.set_real(&[angle], &[f64::NAN]),
        Err(Fmi2Error::Error)
    ));
    fmu.reset().unwrap();
    assert!(matches!(
        fmu.set_real(&[angle], &[f64::INFINITY]),
        Err(Fmi2Error::Error)
    ));
    fmu.reset().unwrap();
    let period = vr(&controller, "control_period");
    assert!(
        matches!(fmu.set_real(&[period], &[1.0]), Err(Fmi2Error::Error)),
        "above its max 0.05 s"
    );
    fmu.reset().unwrap();
    let unknown = controller.model_description().num_variables() as u32;
    let mut x = [0.0];
    assert!(matches!(
        fmu.get_real(&[unknown], &mut x),
        Err(Fmi2Error::Error)
    ));
    fmu.reset().unwrap();
    // After all that, a normal run.
    fmu.setup_experiment(None, 0.0, None).unwrap();
    fmu.enter_initialization_mode().unwrap();
    fmu.exit_initialization_mode().unwrap();
    fmu.do_step(0.0, H, true).expect("a reset instance steps");
}
