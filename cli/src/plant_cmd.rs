//! `spinal plant …`: the plant's contract with external checkers (Pinocchio, MuJoCo) and its benchmark.

use clap::Subcommand;
use std::path::{Path, PathBuf};
use std::time::Instant;

use spinal_plant::dynamics::{Acceleration, ArticulatedBodies, Kinematics, State};
use spinal_plant::pinocchio::{PinocchioState, forward_dynamics};
use spinal_plant::robot::Robot;
use spinal_plant::spatial::Motion;
use spinal_plant::terrain::Terrain;
use spinal_plant::{Base, Plant, PlantConfig};

#[derive(Subcommand)]
pub enum PlantCommand {
    /// Rigid-body forward dynamics alone, in Pinocchio's conventions.
    ///
    /// Reads a JSON list of states {"q": [...], "qd": [...], "tau": [...]} and prints {"qdd": [[...], ...]}. No
    /// contact, joint springs, damping or limits; gravity −9.81 along z. The conventions are Pinocchio's for the
    /// same URDF loaded with pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer()): q = base position, base
    /// quaternion (x, y, z, w), then joints in the order of that model's names[2:]; qd = base linear and angular
    /// velocity in the base frame, then joint rates; tau = one force per joint (no base wrench); qdd = the time
    /// derivative of qd.
    Dynamics {
        #[arg(long, default_value = spinal_plant::robot::DEFAULT_ROBOT)]
        robot: String,
        /// JSON file of states; `-` reads standard input.
        #[arg(long)]
        input: PathBuf,
    },
    /// Prints an MJCF of the same model: free base, masses, inertias, joints, contact spheres, a floor plane.
    Mjcf {
        #[arg(long, default_value = spinal_plant::robot::DEFAULT_ROBOT)]
        robot: String,
    },
    /// Prints the path of the URDF the robot is built from.
    Urdf {
        #[arg(long, default_value = spinal_plant::robot::DEFAULT_ROBOT)]
        robot: String,
    },
    /// Times the plant step (standing on its feet, held by joint springs to the standing pose, as
    /// bench/plant_vs_peers.py holds MuJoCo's) and the articulated-body algorithm alone.
    Bench {
        #[arg(long, default_value = spinal_plant::robot::DEFAULT_ROBOT)]
        robot: String,
        /// Approximate time per measurement, s.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(command: PlantCommand) -> Result<(), String> {
    match command {
        PlantCommand::Dynamics { robot, input } => dynamics(&robot, &input),
        PlantCommand::Mjcf { robot } => {
            let robot = Robot::load(&robot, None).map_err(|e| e.to_string())?;
            print!(
                "{}",
                spinal_plant::mjcf::to_mjcf(&robot, PlantConfig::default().internal_step)
            );
            Ok(())
        }
        PlantCommand::Urdf { robot } => {
            println!("{}", urdf_path(&robot)?.display());
            Ok(())
        }
        PlantCommand::Bench {
            robot,
            seconds,
            json,
        } => bench(&robot, seconds, json),
    }
}

fn dynamics(robot: &str, input: &Path) -> Result<(), String> {
    let robot = Robot::load(robot, Some(Base::Floating)).map_err(|e| e.to_string())?;
    let model = robot.model.without_armature();
    let text = if input == Path::new("-") {
        std::io::read_to_string(std::io::stdin()).map_err(|e| format!("standard input: {e}"))?
    } else {
        std::fs::read_to_string(input).map_err(|e| format!("{}: {e}", input.display()))?
    };
    let states: Vec<PinocchioState> = serde_json::from_str(&text).map_err(|e| {
        format!(
            "{}: not a JSON list of {{q, qd, tau}} states: {e}",
            input.display()
        )
    })?;
    let gravity = nalgebra::Vector3::from(spinal_plant::STANDARD_GRAVITY);
    let qdd = states
        .iter()
        .enumerate()
        .map(|(k, s)| {
            forward_dynamics(
                &model,
                s,
                &gravity,
                &format!("{}: state {k}", input.display()),
            )
            .map_err(|e| e.to_string())
        })
        .collect::<Result<Vec<_>, _>>()?;
    println!("{}", serde_json::json!({ "qdd": qdd }));
    Ok(())
}

/// The URDF on disk: the repository's file when the binary runs from its build tree, otherwise a copy written
/// beside the system's temporary files.
fn urdf_path(robot: &str) -> Result<PathBuf, String> {
    let loaded = Robot::load(robot, None).map_err(|e| e.to_string())?;
    if let Some(name) = loaded.urdf_source.strip_prefix("builtin:") {
        let stem = name.trim_end_matches(".urdf");
        let in_tree = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../plant/robots")
            .join(stem)
            .join(name);
        if std::fs::read_to_string(&in_tree).is_ok_and(|t| t == loaded.urdf) {
            return Ok(in_tree.canonicalize().unwrap_or(in_tree));
        }
        let dir = std::env::temp_dir().join(format!("spinal-{}", env!("CARGO_PKG_VERSION")));
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let copy = dir.join(name);
        std::fs::write(&copy, &loaded.urdf).map_err(|e| format!("{}: {e}", copy.display()))?;
        return Ok(copy);
    }
    Ok(PathBuf::from(loaded.urdf_source))
}

/// Runs `f` in growing batches until one batch takes `seconds`; returns calls per second.
fn rate(seconds: f64, mut f: impl FnMut()) -> f64 {
    let mut n = 100u64;
    loop {
        let start = Instant::now();
        for _ in 0..n {
            f();
        }
        let dt = start.elapsed().as_secs_f64();
        if dt >= seconds || n > 1 << 32 {
            return n as f64 / dt;
        }
        n = (n as f64 * (1.2 * seconds / dt.max(1e-6)).clamp(2.0, 100.0)) as u64;
        debug_assert!(n > 0, "seconds {seconds} must be checked (check_seconds)");
    }
}

/// `--seconds` of `plant bench`: NaN made the batch size 0 for good, and `rate` never returned.
fn check_seconds(seconds: f64) -> Result<(), String> {
    if seconds > 0.0 && seconds <= 3600.0 {
        Ok(())
    } else {
        Err(format!(
            "--seconds {seconds}: must be a number of seconds in (0, 3600]"
        ))
    }
}

fn bench(robot_name: &str, seconds: f64, json: bool) -> Result<(), String> {
    check_seconds(seconds)?;
    let mut robot = Robot::load(robot_name, Some(Base::Floating)).map_err(|e| e.to_string())?;
    // The same standing springs as the MuJoCo side of bench/plant_vs_peers.py: 100 N m/rad to the standing pose,
    // damping at least 1 N m s/rad, on every actuated joint.
    let standing = robot.standing_pose.clone();
    for (j, &rest) in standing.iter().enumerate().take(robot.model.joint_count()) {
        let body = robot.model.joint_body[j];
        let joint = robot.model.bodies[body]
            .joint
            .as_mut()
            .expect("jointed body");
        if joint.actuated {
            joint.stiffness = 100.0;
            joint.rest = rest;
            joint.damping = joint.damping.max(1.0);
        }
    }
    let config = PlantConfig::default();
    let h = config.internal_step;
    let mut plant =
        Plant::new(robot.clone(), Terrain::default(), config).map_err(|e| e.to_string())?;
    plant.advance(0.5).map_err(|e| e.to_string())?;
    let mut failure = None;
    let steps = rate(seconds, || {
        if failure.is_none()
            && let Err(e) = plant.advance(h)
        {
            failure = Some(e.to_string());
        }
    });
    if let Some(e) = failure {
        return Err(format!("the benchmark run failed: {e}"));
    }
    let in_contact = plant.contacts().iter().filter(|c| c.active).count();

    let model = &robot.model;
    let mut kin = Kinematics::new(model);
    let mut state = State::zero(model);
    state.position.z = 0.3;
    state.twist = Motion::new(0.1, -0.2, 0.3, 0.4, -0.5, 0.6);
    for j in 0..model.joint_count() {
        state.q[j] = 0.3 * ((j as f64) * 1.7).sin();
        state.qd[j] = (j as f64 * 0.9).cos();
    }
    kin.update(model, &state);
    let mut aba = ArticulatedBodies::new(model);
    let mut out = Acceleration {
        base: Motion::zeros(),
        qdd: vec![0.0; model.joint_count()],
    };
    let tau: Vec<f64> = (0..model.joint_count()).map(|j| (j as f64).sin()).collect();
    let gravity = nalgebra::Vector3::from(spinal_plant::STANDARD_GRAVITY);
    // Pinocchio's aba takes (q, v, tau) and does its own kinematics: time both together, as it does.
    let aba_rate = rate(seconds, || {
        kin.update(model, std::hint::black_box(&state));
        aba.forward(model, &kin, &tau, &[], &gravity, &mut out);
        std::hint::black_box(&out);
    });
    if json {
        println!(
            "{}",
            serde_json::json!({
                "robot": robot.name, "internal_step": h, "plant_steps_per_s": steps, "aba_per_s": aba_rate,
                "contacts_active": in_contact, "contact_spheres": robot.contacts.len(), "dof": model.joint_count() + 6,
            })
        );
    } else {
        println!(
            "robot {} ({} DoF), internal step {h} s",
            robot.name,
            model.joint_count() + 6
        );
        println!(
            "plant step: {steps:.0} steps/s ({} of {} contact spheres touching)",
            in_contact,
            robot.contacts.len()
        );
        println!("ABA (with kinematics): {aba_rate:.0} calls/s");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_seconds_must_be_in_range() {
        for ok in [0.01, 2.0, 3600.0] {
            assert_eq!(check_seconds(ok), Ok(()));
        }
        for bad in [f64::NAN, 0.0, -1.0, 3600.5, f64::INFINITY] {
            let e = check_seconds(bad).expect_err("refused");
            assert!(e.starts_with("--seconds "), "{e}");
        }
    }
}
