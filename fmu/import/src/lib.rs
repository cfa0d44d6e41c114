//! # spinal-fmu-import
//!
//! The two FMUs as an independent importer sees them. They are packed by [`spinal_fmu_package`] (the code behind
//! `spinal fmu build`) and loaded with the `fmi` crate from crates.io, which brings its own zip reader, its own
//! `modelDescription.xml` parser (`fmi-schema`) and bindings generated from the standard's C headers (`fmi-sys`).
//! Variables are found by *name* in the importer's parse of the description, so a value reference or a type that
//! disagrees with the XML shows up as a wrong value, not as a silently consistent one.
//!
//! Used by the tests (`tests/import.rs`: the FMUs against the in-process models; `tests/c_abi.rs`: random call
//! sequences through the raw C functions; `tests/foreign_pointers.rs`: both binaries in one process, each handed
//! the other's pointers) and by `benches/do_step.rs` (fmi2DoStep through the importer vs the
//! same step in process).

use fmi::fmi2::binding::fmi2ValueReference;
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{Common, InstanceCS};
use fmi::traits::FmiImport;
use spinal_fmi2::{Causality, Value, VarType};
use spinal_fmu_package::{Binaries, Packed};
use spinal_fmu_signals::{
    SensorSlot, read_sensor, sensor_variables, torque_variables, write_sensor,
};
use spinal_msgs::{Commands, Leg, LegJoint, Sensors};
use std::path::Path;
use std::sync::OnceLock;

pub use spinal_fmu_package::{CONTROLLER, PLANT};

/// The FMUs, packed once per process into `dir` from the binaries that `cargo build --release --workspace` left
/// beside this executable's `deps/` folder (`scripts/test-all` builds them before it tests).
///
/// The packer is not asked to run cargo itself here: a cargo started from inside `cargo test` inherits the test's
/// environment, which gives some build scripts (ring, under zenoh) other fingerprints, so it rebuilds a part of
/// the workspace and the next plain build rebuilds it back.
pub fn packed(dir: &Path) -> &'static Packed {
    static PACKED: OnceLock<Packed> = OnceLock::new();
    PACKED.get_or_init(|| {
        let exe = std::env::current_exe().expect("the path of this executable");
        let built = exe
            .ancestors()
            .nth(2)
            .expect("a test or bench executable lives in <target>/<profile>/deps/");
        spinal_fmu_package::build(&Binaries::Dir(built.to_path_buf()), dir)
            .unwrap_or_else(|e| panic!("packing the FMUs into {}: {e}", dir.display()))
    })
}

/// FMU `identifier` of `packed`, unzipped and parsed by the `fmi` crate.
pub fn import(packed: &Packed, identifier: &str) -> Fmi2Import {
    let path = packed.fmu(identifier);
    fmi::import::from_path(path)
        .unwrap_or_else(|e| panic!("fmi cannot import {}: {e}", path.display()))
}

/// The value reference of variable `name`, as the importer read it from `modelDescription.xml`.
pub fn vr(import: &Fmi2Import, name: &str) -> fmi2ValueReference {
    import
        .model_description()
        .model_variable_by_name(name)
        .unwrap_or_else(|e| panic!("no variable '{name}' in the description: {e}"))
        .value_reference
}

/// The sensor signals of the one schedule on one FMU: the plant's outputs or the controller's inputs, both under
/// the names of `spinal-fmu-signals`, split by FMI base type because each type has its own get/set function.
pub struct SensorPort {
    real_vrs: Vec<fmi2ValueReference>,
    real: Vec<SensorSlot>,
    boolean_vrs: Vec<fmi2ValueReference>,
    boolean: Vec<SensorSlot>,
}

impl SensorPort {
    pub fn new(import: &Fmi2Import, causality: Causality) -> SensorPort {
        let mut port = SensorPort {
            real_vrs: Vec::new(),
            real: Vec::new(),
            boolean_vrs: Vec::new(),
            boolean: Vec::new(),
        };
        for (v, slot) in sensor_variables(causality) {
            let vr = vr(import, &v.name);
            if v.ty == VarType::Boolean {
                port.boolean_vrs.push(vr);
                port.boolean.push(slot);
            } else {
                port.real_vrs.push(vr);
                port.real.push(slot);
            }
        }
        port
    }

    /// The plant's current outputs as [`Sensors`] (time left at 0: the FMU's time is the master's).
    pub fn read(&self, fmu: &mut InstanceCS) -> Sensors {
        let mut s = Sensors::default();
        let mut x = vec![0.0; self.real.len()];
        fmu.get_real(&self.real_vrs, &mut x)
            .expect("fmi2GetReal of the sensors");
        for (slot, x) in self.real.iter().zip(x) {
            write_sensor(&mut s, *slot, &Value::Real(x)).expect("a Real sensor slot");
        }
        let mut b = vec![0; self.boolean.len()];
        fmu.get_boolean(&self.boolean_vrs, &mut b)
            .expect("fmi2GetBoolean of the sensors");
        for (slot, b) in self.boolean.iter().zip(b) {
            write_sensor(&mut s, *slot, &Value::Boolean(b != 0)).expect("a Boolean sensor slot");
        }
        s
    }

    /// Sets `sensors` as the controller's inputs.
    pub fn write(&self, fmu: &mut InstanceCS, sensors: &Sensors) {
        let x: Vec<f64> = self
            .real
            .iter()
            .map(|s| read_sensor(sensors, *s).real().expect("a Real sensor slot"))
            .collect();
        fmu.set_real(&self.real_vrs, &x)
            .expect("fmi2SetReal of the sensors");
        let b: Vec<i32> = self
            .boolean
            .iter()
            .map(|s| (read_sensor(sensors, *s) == Value::Boolean(true)) as i32)
            .collect();
        fmu.set_boolean(&self.boolean_vrs, &b)
            .expect("fmi2SetBoolean of the sensors");
    }
}

/// The joint torques on one FMU: the controller's outputs or the plant's inputs.
pub struct TorquePort {
    vrs: Vec<fmi2ValueReference>,
    joints: Vec<(Leg, LegJoint)>,
}

impl TorquePort {
    pub fn new(import: &Fmi2Import, causality: Causality) -> TorquePort {
        let (vrs, joints) = torque_variables(causality)
            .into_iter()
            .map(|(v, joint)| (vr(import, &v.name), joint))
            .unzip();
        TorquePort { vrs, joints }
    }

    /// The controller's torque outputs, in [`Commands`] (only the torques, each a bare torque's law).
    pub fn read(&self, fmu: &mut InstanceCS) -> Commands {
        let mut x = vec![0.0; self.vrs.len()];
        fmu.get_real(&self.vrs, &mut x)
            .expect("fmi2GetReal of the torques");
        let mut c = Commands::default();
        for ((leg, joint), x) in self.joints.iter().zip(x) {
            c.legs[leg.index()].set_torque(*joint, x);
        }
        c
    }

    /// Sets the torques of `commands` as the plant's inputs.
    pub fn write(&self, fmu: &mut InstanceCS, commands: &Commands) {
        let x: Vec<f64> = self
            .joints
            .iter()
            .map(|(leg, joint)| commands.leg(*leg).torque(*joint))
            .collect();
        fmu.set_real(&self.vrs, &x)
            .expect("fmi2SetReal of the torques");
    }
}

/// An instance of `import` with its default parameters, set up from time 0 to `stop` (None: open-ended) and
/// initialized (fmi2SetupExperiment, fmi2EnterInitializationMode, fmi2ExitInitializationMode).
pub fn initialized(import: &Fmi2Import, name: &str, stop: Option<f64>) -> InstanceCS {
    let mut fmu = import
        .instantiate_cs(name, false, false)
        .unwrap_or_else(|e| panic!("fmi2Instantiate {name}: {e}"));
    fmu.setup_experiment(None, 0.0, stop)
        .expect("fmi2SetupExperiment");
    fmu.enter_initialization_mode()
        .expect("fmi2EnterInitializationMode");
    fmu.exit_initialization_mode()
        .expect("fmi2ExitInitializationMode");
    fmu
}
