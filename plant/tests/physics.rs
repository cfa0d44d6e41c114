//! Physical checks of the whole plant: energy, contact springs, friction, a standing robot, divergence reports,
//! bit-identical restore, the toe switch.

use nalgebra::Vector3;
use spinal_plant::dynamics::{
    Acceleration, ArticulatedBodies, Kinematics, State, forward_dynamics_crba,
};
use spinal_plant::model::Base;
use spinal_plant::robot::Robot;
use spinal_plant::spatial::Motion;
use spinal_plant::terrain::{Face, Feature, Ground, Terrain, TerrainSpec};
use spinal_plant::{Integrator, Load, Plant, PlantConfig, PlantError};

const BLOCK_URDF: &str = r#"<robot name="block"><link name="body"><inertial><mass value="2.0"/>
  <inertia ixx="0.0070833" iyy="0.0070833" izz="0.0133333" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"#;

/// A 0.2 × 0.2 × 0.05 m, 2 kg block resting on four corner spheres.
fn block() -> Robot {
    let mut extras = String::from(
        "name = \"block\"\nurdf = \"block.urdf\"\nbase = \"floating\"\nstanding_height = 0.035\n[imu]\nlink = \"body\"\n",
    );
    for (k, (x, y)) in [(0.1, 0.1), (0.1, -0.1), (-0.1, 0.1), (-0.1, -0.1)]
        .iter()
        .enumerate()
    {
        extras += &format!(
            "[[contact]]\nname = \"corner{k}\"\nlink = \"body\"\nposition = [{x}, {y}, -0.025]\nradius = 0.01\nrole = \"body\"\n"
        );
    }
    Robot::from_description(BLOCK_URDF, "block.urdf", &extras, "block.toml", None).unwrap()
}

fn energy(plant: &Plant) -> f64 {
    let t = plant.ground_truth();
    t.kinetic_energy + t.potential_energy
}

#[test]
fn aba_equals_crba_on_every_builtin_robot() {
    for name in Robot::builtin_names() {
        let robot = Robot::builtin(name).unwrap();
        let model = &robot.model;
        let mut kin = Kinematics::new(model);
        let mut aba = ArticulatedBodies::new(model);
        let mut out = Acceleration {
            base: Motion::zeros(),
            qdd: vec![],
        };
        for k in 0..20 {
            let mut s = State::zero(model);
            s.position = Vector3::new(0.1, -0.2, 0.3);
            s.orientation = nalgebra::UnitQuaternion::from_euler_angles(0.1 * k as f64, -0.3, 0.7);
            s.twist = Motion::from_fn(|i, _| ((i + k) as f64 * 0.37).sin());
            for j in 0..model.joint_count() {
                s.q[j] = ((j * 7 + k) as f64 * 0.61).sin();
                s.qd[j] = ((j * 3 + k) as f64 * 1.3).cos() * 2.0;
            }
            kin.update(model, &s);
            let tau: Vec<f64> = (0..model.joint_count())
                .map(|j| ((j + k) as f64).sin())
                .collect();
            let g = Vector3::new(0.0, 0.0, -9.81);
            aba.forward(model, &kin, &tau, &[], &g, &mut out);
            let check = forward_dynamics_crba(model, &kin, &tau, &[], &g);
            for (a, b) in out
                .base
                .iter()
                .chain(&out.qdd)
                .zip(check.base.iter().chain(&check.qdd))
            {
                assert!(
                    (a - b).abs() <= 1e-9 * 1f64.max(a.abs()),
                    "{name}: {a} vs {b}"
                );
            }
        }
    }
}

#[test]
fn energy_drift_with_damping_and_contact_off_is_below_1e_6_over_5_s() {
    for (gravity, label) in [([0.0, 0.0, -9.81], "falling"), ([0.0; 3], "tumbling")] {
        let config = PlantConfig {
            integrator: Integrator::Rk4,
            internal_step: 2e-4,
            gravity,
            contacts: false,
            joint_damping: false,
            ..PlantConfig::default()
        };
        let mut plant = Plant::new(
            Robot::builtin("tekken2").unwrap(),
            Terrain::default(),
            config,
        )
        .unwrap();
        let mut s = plant.state().clone();
        s.twist = Motion::new(0.5, -0.3, 0.8, 0.2, 0.0, 1.5);
        // Joints swing well inside their limits (the limit penalty is not smooth).
        for j in 0..s.qd.len() {
            s.qd[j] = 0.3 * ((j as f64) * 1.1).sin();
        }
        plant.set_state(s).unwrap();
        let e0 = energy(&plant);
        let scale = e0.abs().max(plant.ground_truth().kinetic_energy);
        let mut worst: f64 = 0.0;
        for _ in 0..500 {
            plant.advance(0.01).unwrap();
            worst = worst.max((energy(&plant) - e0).abs() / scale);
        }
        assert!(worst < 1e-6, "{label}: relative energy drift {worst:e}");
    }
}

#[test]
fn a_block_at_rest_sinks_to_m_g_over_k() {
    let mut plant = Plant::new(block(), Terrain::default(), PlantConfig::default()).unwrap();
    plant.advance(2.0).unwrap();
    let k = plant.terrain().spec.material.stiffness;
    let expected = 2.0 * 9.81 / (4.0 * k);
    for c in plant.contacts() {
        assert!(c.active);
        assert!(
            (c.depth - expected).abs() < 0.02 * expected,
            "depth {} vs m g / 4k = {expected}",
            c.depth
        );
    }
    assert!(plant.ground_truth().kinetic_energy < 1e-8);
}

/// The block laid flat on a slope of `pitch_deg`, `lift` above it.
fn block_on_slope(pitch_deg: f64, lift: f64) -> Plant {
    let terrain = Terrain::new(TerrainSpec {
        ground: Ground {
            pitch_deg,
            ..Default::default()
        },
        ..Default::default()
    })
    .unwrap();
    let mut plant = Plant::new(block(), terrain, PlantConfig::default()).unwrap();
    // Tilt it nose up by the slope angle.
    let mut s = plant.state().clone();
    s.orientation =
        nalgebra::UnitQuaternion::from_axis_angle(&-Vector3::y_axis(), pitch_deg.to_radians());
    s.position.z += lift;
    plant.set_state(s).unwrap();
    plant
}

fn slide_on_slope(pitch_deg: f64) -> f64 {
    let mut plant = block_on_slope(pitch_deg, 0.005);
    plant.advance(0.5).unwrap();
    let before = plant.ground_truth().position;
    plant.advance(1.0).unwrap();
    let after = plant.ground_truth().position;
    ((after[0] - before[0]).powi(2) + (after[2] - before[2]).powi(2)).sqrt()
}

#[test]
fn a_block_on_a_slope_sticks_below_atan_mu_and_slides_above() {
    let mu: f64 = spinal_plant::terrain::Material::default().friction;
    let critical = mu.atan().to_degrees();
    let stuck = slide_on_slope(critical - 4.0);
    let sliding = slide_on_slope(critical + 4.0);
    assert!(
        stuck < 1e-4,
        "{:.1}° below atan(μ): moved {stuck} m in 1 s",
        4.0
    );
    assert!(
        sliding > 0.1,
        "{:.1}° above atan(μ): moved only {sliding} m in 1 s",
        4.0
    );
}

/// Holds each actuated joint at its standing angle with a joint spring (a test rig, not a controller).
fn propped_tekken2() -> Robot {
    let mut robot = Robot::builtin("tekken2").unwrap();
    for j in 0..robot.model.joint_count() {
        let rest = robot.standing_pose[j];
        let body = robot.model.joint_body[j];
        let joint = robot.model.bodies[body].joint.as_mut().unwrap();
        if joint.actuated {
            joint.stiffness = 60.0;
            joint.damping = 0.5;
            joint.rest = rest;
        }
    }
    robot
}

#[test]
fn tekken2_dropped_on_flat_ground_comes_to_rest_on_its_feet() {
    let mut plant = Plant::new(
        propped_tekken2(),
        Terrain::default(),
        PlantConfig::default(),
    )
    .unwrap();
    let mut s = plant.state().clone();
    s.position.z += 0.05;
    plant.set_state(s).unwrap();
    plant.advance(3.0).unwrap();
    let truth = plant.ground_truth();
    assert!(
        truth.kinetic_energy < 1e-4,
        "still moving: {} J",
        truth.kinetic_energy
    );
    assert!(!truth.body_touches_ground);
    let sensors = plant.sensors();
    assert!(sensors.legs.iter().all(|l| l.foot_contact), "{sensors:?}");
    let load: f64 = sensors.legs.iter().map(|l| l.foot_load).sum();
    let weight = plant.robot().model.total_mass() * 9.81;
    assert!(
        (load - weight).abs() < 0.01 * weight,
        "feet carry {load} N of {weight} N"
    );
    assert!(
        truth
            .position
            .iter()
            .chain(&truth.orientation)
            .all(|v| v.is_finite())
    );
}

#[test]
fn an_unpowered_tekken2_collapses_without_nan() {
    let mut plant = Plant::new(
        Robot::builtin("tekken2").unwrap(),
        Terrain::default(),
        PlantConfig::default(),
    )
    .unwrap();
    plant.advance(3.0).unwrap();
    let truth = plant.ground_truth();
    assert!(
        truth.position[2] < plant.robot().standing_height - 0.03,
        "a limp robot should sag: {:?}",
        truth.position
    );
    assert!(truth.kinetic_energy < 1e-2);
}

#[test]
fn a_diverging_run_names_time_body_and_quantity() {
    let mut spec = TerrainSpec::default();
    spec.material.stiffness = 1e9;
    spec.material.tangential_stiffness = 1e9;
    // Undamped: the implicit dampers would otherwise hold even these springs down.
    spec.material.damping = 0.0;
    spec.material.tangential_damping = 0.0;
    let config = PlantConfig {
        internal_step: 5e-3,
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(block(), Terrain::new(spec).unwrap(), config.clone()).unwrap();
    let mut s = plant.state().clone();
    s.position.z += 0.002;
    plant.set_state(s).unwrap();
    let err = (0..100)
        .find_map(|_| plant.advance(0.01).err())
        .expect("such stiff springs at 5 ms must diverge");
    let PlantError::Diverged(d) = err else {
        panic!("{err}")
    };
    assert!(d.time > 0.0 && d.time <= 1.0);
    // Springs too stiff for the step throw the block about before anything is infinite.
    assert_eq!(
        (d.body.as_str(), d.quantity.as_str()),
        ("body", "trunk twist"),
        "{d}"
    );
    assert!(
        d.value > 1e3 && d.reason.contains("too stiff for the step"),
        "{d}"
    );
    // Stamped with the time of the state it names, the state the plant keeps to be inspected.
    assert_eq!(d.time, plant.time(), "{d}");
    // A state that diverges in the first step is the one at the end of that step, not the (sound) one at 0.
    let mut plant = Plant::new(block(), Terrain::default(), config).unwrap();
    let mut s = plant.state().clone();
    s.position.z -= 0.05;
    plant.set_state(s).unwrap();
    let Err(PlantError::Diverged(d)) = plant.advance(5e-3) else {
        panic!("a block 5 cm into the ground is past the contact model's 2 cm")
    };
    assert_eq!((d.quantity.as_str(), d.time), ("penetration", 5e-3), "{d}");
    assert!(d.body.starts_with("corner"), "a contact sphere: {d}");
    assert!(
        d.to_string()
            .starts_with("simulation diverged at t = 0.005000 s: corner"),
        "{d}"
    );
    assert!(plant.ground_truth().position.iter().all(|v| v.is_finite()));
}

#[test]
fn restoring_a_snapshot_resumes_bit_identically() {
    let mut plant = Plant::new(
        propped_tekken2(),
        Terrain::default(),
        PlantConfig::default(),
    )
    .unwrap();
    plant.advance(0.3).unwrap();
    let saved = plant.snapshot();
    let mut unbroken = plant.clone();
    unbroken.advance(0.2).unwrap();
    plant.advance(0.1).unwrap();
    plant.restore(saved).unwrap();
    plant.advance(0.2).unwrap();
    assert_eq!(plant.snapshot(), unbroken.snapshot());
    assert_eq!(plant.sensors(), unbroken.sensors());
}

/// Tekken2 propped up with a toe switch instead of its ankle as the stumble sensor (as Patrush senses them).
fn propped_tekken2_with_a_toe_switch() -> Robot {
    Robot {
        stumble_ankle: None,
        ..propped_tekken2()
    }
}

#[test]
fn a_toe_against_an_obstacle_closes_the_toe_switch() {
    let probe = Plant::new(
        propped_tekken2_with_a_toe_switch(),
        Terrain::default(),
        PlantConfig::default(),
    )
    .unwrap();
    let toe = probe
        .robot()
        .contacts
        .iter()
        .find(|c| c.name == "lf_toe")
        .unwrap();
    let (lf, radius) = (
        probe.kinematics().pose[toe.body].point_to_world(&toe.position),
        toe.radius,
    );
    // A box whose back face is 3 mm inside the LF toe sphere, on the LF side only.
    let face = lf.x + radius - 0.003;
    let terrain = Terrain::new(TerrainSpec {
        features: vec![Feature::Box {
            center: [face + 0.02, lf.y, lf.z],
            size: [0.04, 0.04, 0.04],
        }],
        ..Default::default()
    })
    .unwrap();
    // Tekken2 itself has no toe switch: the same face does not bend its ankle at rest.
    let mut own = Plant::new(propped_tekken2(), terrain.clone(), PlantConfig::default()).unwrap();
    assert!(own.sensors().legs.iter().all(|l| !l.toe_contact));
    let mut plant = Plant::new(
        propped_tekken2_with_a_toe_switch(),
        terrain,
        PlantConfig::default(),
    )
    .unwrap();
    let sensors = plant.sensors();
    assert!(sensors.legs[0].toe_contact, "LF toe should sense the face");
    assert!(sensors.legs[1..].iter().all(|l| !l.toe_contact));
    // The face the toe meets is kept for it (the way out should its centre get inside), and goes with a
    // snapshot; the JSON of a snapshot from before the field restores without faces.
    let k = plant
        .robot()
        .contacts
        .iter()
        .position(|c| c.name == "lf_toe")
        .unwrap();
    plant.advance(0.01).unwrap();
    let saved = plant.snapshot();
    assert_eq!(saved.entries.len(), plant.contacts().len());
    assert_eq!(saved.entries[k].map(|e| e.face), Some(Face::MinX));
    assert_eq!(saved.entries.iter().flatten().count(), 1, "{saved:?}");
    let mut json = serde_json::to_value(&saved).unwrap();
    json.as_object_mut().unwrap().remove("entries").unwrap();
    let old: spinal_plant::PlantSnapshot = serde_json::from_value(json).unwrap();
    assert!(old.entries.is_empty());
    plant.restore(old).unwrap();
    assert_eq!(plant.snapshot().entries[k], None, "restored as no face");
    plant.advance(0.0002).unwrap();
    assert_eq!(
        plant.snapshot().entries[k].map(|e| e.face),
        Some(Face::MinX),
        "met again"
    );
}

/// Seed 001 §2: Tekken2 tells a stumble from its passive ankle's encoder, the foot bent toe-back past 5°.
#[test]
fn tekken2_reads_a_stumble_from_its_ankle_bent_toe_back() {
    let robot = propped_tekken2();
    assert!((robot.stumble_ankle.unwrap() - 5f64.to_radians()).abs() < 1e-12);
    let lf_ankle = robot
        .leg_joint(spinal_msgs::Leg::LF, spinal_msgs::LegJoint::Ankle)
        .unwrap();
    let mut plant = Plant::new(robot, Terrain::default(), PlantConfig::default()).unwrap();
    let bent = |plant: &mut Plant, angle: f64| {
        let mut state = plant.state().clone();
        state.q[lf_ankle] = angle;
        plant.set_state(state).unwrap();
        plant.sensors().legs.map(|l| l.toe_contact)
    };
    assert_eq!(bent(&mut plant, -0.1), [true, false, false, false]);
    assert_eq!(
        bent(&mut plant, -0.08),
        [false; 4],
        "4.6° toe-back is a foot in the air"
    );
    assert_eq!(
        bent(&mut plant, 0.2),
        [false; 4],
        "toe-forward is the stance's bend"
    );
}

#[test]
fn pulling_the_stance_legs_back_moves_the_trunk_forward_on_stuck_feet() {
    // The sign chain commands → joints → contacts → trunk that every controller relies on: the rig holds knees and
    // hip yaws; the hips are free and pulled back by a small torque.
    let mut robot = propped_tekken2();
    for j in 0..robot.model.joint_count() {
        let body = robot.model.joint_body[j];
        let joint = robot.model.bodies[body].joint.as_mut().unwrap();
        if joint.name.ends_with("hip_pitch") {
            joint.stiffness = 0.0;
        }
    }
    let mut plant = Plant::new(robot, Terrain::default(), PlantConfig::default()).unwrap();
    let (x0, toe0) = (
        plant.ground_truth().position[0],
        plant.ground_truth().feet[0][0],
    );
    let mut commands = spinal_msgs::Commands::default();
    for leg in spinal_msgs::Leg::ALL {
        commands.legs[leg.index()].set_torque(spinal_msgs::LegJoint::HipPitch, -0.5);
    }
    plant.hold_commands(&commands).unwrap();
    plant.advance(0.15).unwrap();
    let truth = plant.ground_truth();
    assert!(
        truth.position[0] > x0 + 0.01,
        "trunk moved {} m",
        truth.position[0] - x0
    );
    assert!(
        (truth.feet[0][0] - toe0).abs() < 0.002,
        "the LF toe slid {} m",
        truth.feet[0][0] - toe0
    );
    assert!(
        plant.sensors().legs[0].hip_pitch.angle
            < plant.robot().standing_pose[plant
                .robot()
                .leg_joint(spinal_msgs::Leg::LF, spinal_msgs::LegJoint::HipPitch)
                .unwrap()]
    );
}

#[test]
fn restoring_while_feet_slip_resumes_bit_identically() {
    // A block sliding down a steep slope: every contact is on its friction cone, re-anchoring each step.
    let mut plant = block_on_slope(50.0, 0.003);
    plant.advance(0.2).unwrap();
    assert!(
        plant.contacts().iter().any(|c| c.slipping),
        "the block should be sliding"
    );
    let saved = plant.snapshot();
    let mut unbroken = plant.clone();
    unbroken.advance(0.1).unwrap();
    let mut restored =
        Plant::new(block(), plant.terrain().clone(), PlantConfig::default()).unwrap();
    restored.restore(saved).unwrap();
    restored.advance(0.1).unwrap();
    assert_eq!(restored.snapshot(), unbroken.snapshot());
}

/// Tekken2 floating free (no gravity, no contacts), so its centre of mass moves only under the push.
fn floating_tekken2() -> Plant {
    let config = PlantConfig {
        gravity: [0.0; 3],
        contacts: false,
        ..PlantConfig::default()
    };
    Plant::new(
        Robot::builtin("tekken2").unwrap(),
        Terrain::default(),
        config,
    )
    .unwrap()
}

#[test]
fn a_trunk_load_adds_its_mass_where_it_is_put_and_the_dynamics_carry_it() {
    let mut plant = floating_tekken2();
    let (m0, com0) = (
        plant.robot().model.total_mass(),
        Vector3::from(plant.ground_truth().center_of_mass),
    );
    let trunk_origin = Vector3::from(plant.ground_truth().position);
    let load = [0.1, 0.02, 0.03];
    plant.add_load(Load::on_trunk(0.5, load)).unwrap();
    assert!((plant.robot().model.total_mass() - m0 - 0.5).abs() < 1e-12);
    // Upright at t = 0: the trunk frame is the world frame moved to the trunk origin.
    let expected = (com0 * m0 + (trunk_origin + Vector3::from(load)) * 0.5) / (m0 + 0.5);
    let com = Vector3::from(plant.ground_truth().center_of_mass);
    assert!((com - expected).norm() < 1e-12, "{com} vs {expected}");
    // A push of F for T moves the centre of mass of the loaded robot at F T / (m0 + m).
    plant.hold_trunk_force([3.0, 0.0, 0.0]).unwrap();
    plant.advance(0.1).unwrap();
    plant.hold_trunk_force([0.0; 3]).unwrap();
    let before = Vector3::from(plant.ground_truth().center_of_mass);
    plant.advance(0.1).unwrap();
    let after = Vector3::from(plant.ground_truth().center_of_mass);
    let speed = (after - before) / 0.1;
    let expected = 3.0 * 0.1 / (m0 + 0.5);
    assert!(
        (speed.x - expected).abs() < 1e-3 * expected && speed.yz().norm() < 1e-6,
        "{speed} vs {expected}"
    );
    assert!(plant.add_load(Load::on_trunk(-1.0, load)).is_err());
    assert!(
        plant
            .add_load(Load::on_trunk(1.0, [f64::NAN, 0.0, 0.0]))
            .is_err()
    );
    let e = plant
        .hold_trunk_force([f64::INFINITY, 0.0, 0.0])
        .unwrap_err();
    // A bad input is named like a bad parameter: `key: reason`.
    assert_eq!(e.key, "trunk force");
    assert_eq!(
        e.to_string(),
        "trunk force: must be finite, got [inf, 0.0, 0.0]"
    );
}

/// A load rides on the link it names: on Owaki's hind segment it adds to that body's mass, not to the front
/// segment's (the trunk) across the spine joints, and a link the robot lacks is refused by name.
#[test]
fn a_load_on_a_link_adds_its_mass_to_that_body() {
    let config = PlantConfig {
        gravity: [0.0; 3],
        contacts: false,
        ..PlantConfig::default()
    };
    let mut plant =
        Plant::new(Robot::builtin("owaki").unwrap(), Terrain::default(), config).unwrap();
    let model = &plant.robot().model;
    let (trunk, hind) = (model.root_body(), model.link("body_hind").unwrap().0);
    let (trunk_mass, hind_mass) = (
        model.bodies[trunk].inertia.mass,
        model.bodies[hind].inertia.mass,
    );
    let (m0, com0) = (
        model.total_mass(),
        Vector3::from(plant.ground_truth().center_of_mass),
    );
    let at = [-0.12, 0.0, 0.02];
    plant
        .add_load(Load {
            link: Some("body_hind".into()),
            mass: 0.29,
            position: at,
        })
        .unwrap();
    let model = &plant.robot().model;
    assert_eq!(model.bodies[trunk].inertia.mass, trunk_mass);
    assert!((model.bodies[hind].inertia.mass - hind_mass - 0.29).abs() < 1e-12);
    // Standing with the spine straight, the hind segment's frame is 0.07 m behind the trunk's.
    let place = Vector3::from(plant.ground_truth().position)
        + Vector3::new(-0.07, 0.0, 0.0)
        + Vector3::from(at);
    let expected = (com0 * m0 + place * 0.29) / (m0 + 0.29);
    let com = Vector3::from(plant.ground_truth().center_of_mass);
    assert!((com - expected).norm() < 1e-12, "{com} vs {expected}");
    let e = plant
        .add_load(Load {
            link: Some("tail".into()),
            mass: 0.1,
            position: at,
        })
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "load.link: the robot owaki has no link \"tail\""
    );
    assert_eq!(plant.loads().len(), 1, "a refused load changes nothing");
}

/// A save carries the running push and the loads: restored into a fresh plant (no load, no push) it resumes
/// bit-identically, and restoring a save from before the load takes the load off again.
#[test]
fn a_snapshot_carries_the_push_and_the_loads() {
    let mut plant = floating_tekken2();
    let m0 = plant.robot().model.total_mass();
    let before_load = plant.snapshot();
    plant
        .add_load(Load::on_trunk(0.5, [0.1, 0.02, 0.03]))
        .unwrap();
    plant.hold_trunk_force([3.0, -1.0, 0.5]).unwrap();
    plant.advance(0.05).unwrap();
    let saved = plant.snapshot();
    let mut unbroken = plant.clone();
    unbroken.advance(0.05).unwrap();

    let mut restored = floating_tekken2();
    restored.restore(saved.clone()).unwrap();
    assert_eq!(restored.trunk_force(), [3.0, -1.0, 0.5]);
    assert!((restored.robot().model.total_mass() - m0 - 0.5).abs() < 1e-12);
    restored.advance(0.05).unwrap();
    assert_eq!(restored.snapshot(), unbroken.snapshot());
    assert_eq!(restored.ground_truth(), unbroken.ground_truth());

    restored.restore(before_load).unwrap();
    assert!(restored.loads().is_empty());
    assert_eq!(restored.trunk_force(), [0.0; 3]);
    assert!((restored.robot().model.total_mass() - m0).abs() < 1e-12);

    let mut bad = saved;
    bad.loads[0].mass = -1.0;
    let e = restored.restore(bad).unwrap_err();
    assert!(e.to_string().contains("plant snapshot: load.mass"), "{e}");
    assert_eq!(e.key, "plant snapshot: load.mass");
    assert!(
        restored.loads().is_empty(),
        "a rejected snapshot changes nothing"
    );
}

/// The implicit damping step against a dense solve built independently: point Jacobians by evaluating the
/// point's velocity under unit rates of each coordinate, and nalgebra's Cholesky.
#[test]
fn implicit_damping_solves_mass_plus_step_times_damping() {
    use spinal_plant::dynamics::{ImplicitDamping, mass_matrix};
    let h = 2e-4;
    for name in Robot::builtin_names() {
        let robot = Robot::builtin(name).unwrap();
        let model = &robot.model;
        let mut kin = Kinematics::new(model);
        let mut s = State::zero(model);
        s.position = Vector3::new(0.1, -0.2, 0.3);
        s.orientation = nalgebra::UnitQuaternion::from_euler_angles(0.2, -0.3, 0.7);
        for j in 0..model.joint_count() {
            s.q[j] = (j as f64 * 0.61).sin();
        }
        kin.update(model, &s);
        let base = if model.is_floating() { 6 } else { 0 };
        let dim = base + model.joint_count();
        let mut implicit = ImplicitDamping::new(model);
        implicit.clear();
        let mut dense = nalgebra::DMatrix::<f64>::zeros(dim, dim);
        for j in 0..model.joint_count() {
            let c = 0.01 * (1 + j % 3) as f64;
            implicit.add_joint(model, j, c);
            dense[(base + j, base + j)] += c;
        }
        for (k, sphere) in robot.contacts.iter().enumerate().take(6) {
            let point = kin.pose[sphere.body].point_to_world(&sphere.position);
            let n = Vector3::new(0.1 * k as f64, -0.2, 1.0).normalize();
            let c = n * n.transpose() * 300.0
                + (nalgebra::Matrix3::identity() - n * n.transpose()) * 40.0;
            implicit.add_point(model, &kin, sphere.body, &point, &c);
            let mut jacobian = nalgebra::DMatrix::<f64>::zeros(3, dim);
            for col in 0..dim {
                let mut unit = s.clone();
                if col < base {
                    unit.twist[col] = 1.0;
                } else {
                    unit.qd[col - base] = 1.0;
                }
                let mut unit_kin = Kinematics::new(model);
                unit_kin.update(model, &unit);
                let v = unit_kin.point_velocity(sphere.body, &point);
                jacobian.set_column(col, &v);
            }
            dense += jacobian.transpose() * c * &jacobian;
        }
        let mut acc = Acceleration {
            base: Motion::from_fn(|i, _| {
                if base == 6 {
                    (i as f64 * 0.9).cos()
                } else {
                    0.0
                }
            }),
            qdd: (0..model.joint_count())
                .map(|j| (j as f64 * 1.7).sin() * 30.0)
                .collect(),
        };
        let explicit = nalgebra::DVector::from_iterator(
            dim,
            acc.base.iter().take(base).chain(acc.qdd.iter()).copied(),
        );
        let mass = mass_matrix(model, &kin);
        let expected = (&mass + &dense * h)
            .cholesky()
            .unwrap()
            .solve(&(&mass * &explicit));
        implicit.apply(model, &kin, h, &mut acc);
        let got = nalgebra::DVector::from_iterator(
            dim,
            acc.base.iter().take(base).chain(acc.qdd.iter()).copied(),
        );
        let error = (&got - &expected).amax() / expected.amax();
        assert!(error < 1e-10, "{name}: relative error {error:e}");
    }
}

/// The light passive foot under stiff contact damping: the explicit step overshoots the damper and diverges, the
/// implicit one lands and settles.
#[test]
fn the_light_feet_land_where_explicit_dampers_diverge() {
    let mut spec = TerrainSpec::default();
    // Three times the default Hunt–Crossley damping: the explicit step's h·c/I on the foot passes 2.
    spec.material.damping *= 3.0;
    let landing = |integrator| {
        let config = PlantConfig {
            integrator,
            ..PlantConfig::default()
        };
        let mut plant = Plant::new(
            Robot::builtin("tekken2").unwrap(),
            Terrain::new(spec.clone()).unwrap(),
            config,
        )
        .unwrap();
        let mut s = plant.state().clone();
        s.position.z += 0.02;
        plant.set_state(s).unwrap();
        plant.advance(3.0).map(|_| plant.ground_truth())
    };
    let err = landing(Integrator::SemiImplicitEuler).expect_err("explicit dampers should diverge");
    assert!(matches!(err, PlantError::Diverged(_)), "{err}");
    let truth = landing(Integrator::ImplicitDamping).expect("implicit dampers land");
    assert!(
        truth.kinetic_energy < 1e-2,
        "settled: {}",
        truth.kinetic_energy
    );
}

/// A 0.01 kg m² wheel on a revolute joint with `friction` N m of Coulomb friction, on a hub far heavier than it,
/// floating without gravity or ground: the joint's own torque balance only.
fn wheel(friction: f64) -> Plant {
    wheel_damped(friction, 0.0)
}

fn wheel_damped(friction: f64, damping: f64) -> Plant {
    let urdf = format!(
        r#"<robot name="wheel"><link name="hub"><inertial><mass value="100.0"/>
  <inertia ixx="1000" iyy="1000" izz="1000" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="wheel"><inertial><mass value="0.1"/>
  <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="spin" type="continuous"><parent link="hub"/><child link="wheel"/><axis xyz="0 0 1"/>
  <limit effort="10" velocity="100"/><dynamics damping="{damping:e}" friction="{friction}"/></joint></robot>"#
    );
    let extras = "name = \"wheel\"\nurdf = \"wheel.urdf\"\nbase = \"floating\"\nstanding_height = 1.0\n[imu]\nlink = \"hub\"\n";
    let robot = Robot::from_description(&urdf, "wheel.urdf", extras, "wheel.toml", None).unwrap();
    let config = PlantConfig {
        gravity: [0.0; 3],
        contacts: false,
        ..PlantConfig::default()
    };
    Plant::new(robot, Terrain::default(), config).unwrap()
}

/// A joint whose link carries no mass leaves a zero row in the mass matrix: the description is refused, naming the
/// joint and the file, instead of the first step failing inside the solver; with a rotor inertia it moves again.
#[test]
fn a_joint_that_moves_no_mass_is_refused_by_name() {
    let urdf = r#"<robot name="wheel"><link name="hub"><inertial><mass value="1.0"/>
  <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="ghost"/>
  <joint name="spin" type="continuous"><parent link="hub"/><child link="ghost"/><axis xyz="0 0 1"/>
  <limit effort="10" velocity="100"/></joint></robot>"#;
    let extras = |armature: f64| {
        format!(
            "name = \"wheel\"\nurdf = \"wheel.urdf\"\nbase = \"floating\"\nstanding_height = 1.0\n[imu]\n\
             link = \"hub\"\n[[joint]]\nname = \"spin\"\narmature = {armature}\n"
        )
    };
    let e = Robot::from_description(urdf, "ghost.urdf", &extras(0.0), "ghost.toml", None)
        .expect_err("a massless joint");
    let text = e.to_string();
    assert!(
        text.contains("ghost.urdf") && text.contains("joint 'spin' moves no mass"),
        "{text}"
    );
    Robot::from_description(urdf, "ghost.urdf", &extras(1e-4), "ghost.toml", None)
        .expect("a rotor inertia moves");
}

/// Numbers a description cannot mean (an infinite damping, a NaN rest angle or contact position, an infinite
/// standing height) and a joint given twice are refused naming the key, before any step turns them into NaN.
#[test]
fn a_description_with_a_number_it_cannot_mean_is_refused_by_key() {
    let urdf = |damping: &str| {
        format!(
            r#"<robot name="wheel"><link name="hub"><inertial><mass value="1.0"/>
  <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="rim"><inertial><mass value="0.1"/>
  <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="spin" type="continuous"><parent link="hub"/><child link="rim"/><axis xyz="0 0 1"/>
  <limit effort="10" velocity="100"/><dynamics damping="{damping}"/></joint></robot>"#
        )
    };
    let extras = |height: &str, more: &str| {
        format!(
            "name = \"wheel\"\nurdf = \"wheel.urdf\"\nbase = \"floating\"\nstanding_height = {height}\n[imu]\n\
             link = \"hub\"\n{more}"
        )
    };
    let refused = |urdf: &str, extras: &str| {
        Robot::from_description(urdf, "w.urdf", extras, "w.toml", None)
            .expect_err("refused")
            .to_string()
    };
    assert!(
        Robot::from_description(&urdf("0.1"), "w.urdf", &extras("1.0", ""), "w.toml", None).is_ok()
    );
    let e = refused(&urdf("inf"), &extras("1.0", ""));
    assert!(e.contains("damping='inf' is not a finite number"), "{e}");
    let e = refused(&urdf("0.1"), &extras("inf", ""));
    assert!(e.contains("standing_height: must be finite"), "{e}");
    let e = refused(
        &urdf("0.1"),
        &extras("1.0", "[[joint]]\nname = \"spin\"\nrest = nan\n"),
    );
    assert!(e.contains("joint.spin.rest: must be finite"), "{e}");
    let twice = "[[joint]]\nname = \"spin\"\nstiffness = 2.0\n[[joint]]\nname = \"spin\"\narmature = 1e-4\n";
    let e = refused(&urdf("0.1"), &extras("1.0", twice));
    assert!(e.contains("joint.spin: given twice"), "{e}");
    let contact = "[[contact]]\nname = \"tyre\"\nlink = \"rim\"\nposition = [0.0, nan, 0.0]\nradius = 0.01\nrole = \"body\"\n";
    let e = refused(&urdf("0.1"), &extras("1.0", contact));
    assert!(e.contains("contact.tyre.position: must be finite"), "{e}");
    let e = refused(&urdf("0.1"), &extras("1.0\nstumble_ankle = -0.1", ""));
    assert!(e.contains("stumble_ankle: must be finite and > 0"), "{e}");
    let e = refused(&urdf("0.1"), &extras("1.0\nstumble_ankle = 0.1", ""));
    assert!(
        e.contains(
            "stumble_ankle: the stumble is read from the ankle, but leg lf has no ankle joint"
        ),
        "{e}"
    );
}

fn wheel_rate_after(friction: f64, torque: f64, seconds: f64) -> f64 {
    let mut plant = wheel(friction);
    plant.hold_joint_forces(&[torque]).unwrap();
    plant.advance(seconds).unwrap();
    plant.state().qd[0]
}

/// The gear train's Coulomb friction (URDF `<dynamics friction>`): a torque below it holds the joint (up to the
/// smoothing's creep), one above it accelerates the joint by the excess only, and a spinning joint stops in
/// I ω / friction.
#[test]
fn joint_friction_holds_below_its_torque_and_takes_its_torque_off_above() {
    let (inertia, friction) = (0.01, 0.2);
    assert_eq!(wheel(friction).robot().model.joint(0).friction, friction);
    // Held: 0.1 N m would spin the free wheel to 10 rad/s in 1 s; the friction balances it at a creep rate of
    // v₀ atanh(0.1 / 0.2).
    let free = wheel_rate_after(0.0, 0.1, 1.0);
    assert!((free - 10.0).abs() < 0.05, "free wheel {free} rad/s");
    let held = wheel_rate_after(friction, 0.1, 1.0);
    let creep = spinal_plant::model::FRICTION_SMOOTHING_RATE * 0.5f64.atanh();
    assert!(
        (held - creep).abs() < 0.1 * creep,
        "held {held} against {creep} rad/s"
    );
    // Sliding: 0.3 N m against 0.2 N m leaves 0.1 N m, 10 rad/s after 1 s.
    let sliding = wheel_rate_after(friction, 0.3, 1.0);
    assert!(
        (sliding - (0.3 - friction) / inertia).abs() < 0.1,
        "sliding {sliding} rad/s"
    );
    // Spinning down from 5 rad/s: stopped after I ω / friction = 0.25 s, not reversed.
    let mut plant = wheel(friction);
    let mut state = plant.state().clone();
    state.qd[0] = 5.0;
    plant.set_state(state).unwrap();
    plant.advance(0.2).unwrap();
    let before = plant.state().qd[0];
    assert!((before - 1.0).abs() < 0.05, "after 0.2 s: {before} rad/s");
    plant.advance(0.3).unwrap();
    let after = plant.state().qd[0];
    assert!(after.abs() < 1e-3, "after 0.5 s: {after} rad/s");
    // A negative friction is a description error.
    let bad = "<robot name=\"b\"><link name=\"a\"/><link name=\"c\"/><joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"c\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/><dynamics friction=\"-0.1\"/></joint></robot>";
    let e =
        spinal_plant::model::Model::from_urdf(bad, "b.urdf", spinal_plant::model::Base::Floating)
            .unwrap_err();
    assert!(e.to_string().contains("friction must be ≥ 0"), "{e}");
}

/// On a tilted ground the robot is set down along it: every toe stands off the surface as it does on level ground.
/// (A level trunk put its uphill toes 6 mm into a 4° side slope, a kick of 120 N each at t = 0.) Read against the
/// terrain itself: the vertical gap under a toe is its distance from the plane times √(1 + |∇h|²).
#[test]
fn a_robot_is_set_down_along_a_tilted_ground() {
    let gaps = |terrain: &Terrain, plant: &Plant| -> Vec<f64> {
        plant
            .ground_truth()
            .feet
            .iter()
            .map(|f| f[2] - terrain.height_at(f[0], f[1]))
            .collect()
    };
    let set_down = |name: &str, terrain: &Terrain| {
        Plant::new(
            Robot::builtin(name).unwrap(),
            terrain.clone(),
            PlantConfig::default(),
        )
        .unwrap()
    };
    for name in ["tekken2", "owaki", "patrush"] {
        let level = Terrain::default();
        let on_level = gaps(&level, &set_down(name, &level));
        let planar = Robot::builtin(name).unwrap().model.base == Base::Planar;
        for (pitch_deg, roll_deg) in [(0.0, 4.0), (6.0, 0.0), (-3.0, 5.0)] {
            let tilted = Terrain::new(TerrainSpec {
                ground: Ground {
                    height: 0.02,
                    pitch_deg,
                    roll_deg,
                },
                ..TerrainSpec::default()
            })
            .unwrap();
            let on_tilt = gaps(&tilted, &set_down(name, &tilted));
            let (tp, tr) = (pitch_deg.to_radians().tan(), roll_deg.to_radians().tan());
            for (toe, (a, b)) in on_level.iter().zip(&on_tilt).enumerate() {
                if planar {
                    // A planar base follows the pitch only: on a side roll its toes stand as on the pitched
                    // ground, each lifted or sunk by the roll's rise at its own y.
                    let y = set_down(name, &tilted).ground_truth().feet[toe][1];
                    let want = a * (1.0 + tp * tp).sqrt() - tr * y;
                    assert!(
                        (b - want).abs() < 1e-9,
                        "{name} at pitch {pitch_deg}°, roll {roll_deg}°: toe {toe} {b} m over the ground, want {want}"
                    );
                } else {
                    let want = a * (1.0 + tp * tp + tr * tr).sqrt();
                    assert!(
                        (b - want).abs() < 1e-9,
                        "{name} at pitch {pitch_deg}°, roll {roll_deg}°: toe {toe} {b} m over the ground, want {want} ({a} m on level)"
                    );
                }
            }
        }
    }
}

/// A state the dynamics cannot step is refused where it comes in, naming the field: a NaN let in used to surface
/// a step later as a panic in the articulated inertia's Cholesky factorization.
#[test]
fn a_state_or_snapshot_that_is_not_finite_is_refused_naming_its_field() {
    let mut plant = floating_tekken2();
    let n = plant.robot().model.joint_count();
    let good = plant.state().clone();

    let mut s = good.clone();
    s.q[3] = f64::NAN;
    let e = plant.set_state(s).unwrap_err();
    assert_eq!(e.to_string(), "state.q[3]: not finite (NaN)");
    let mut s = good.clone();
    s.qd.truncate(n - 4);
    let e = plant.set_state(s).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("state.qd: {} values for a robot with {n} joints", n - 4)
    );
    let mut s = good.clone();
    s.twist[4] = f64::INFINITY;
    assert_eq!(plant.set_state(s).unwrap_err().key, "state.twist[4]");
    let mut s = good.clone();
    s.orientation =
        nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(1.0, 0.1, 0.0, 0.0));
    let e = plant.set_state(s).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("state.orientation: must be a unit quaternion"),
        "{e}"
    );
    assert_eq!(plant.state(), &good, "a refused state changes nothing");

    let saved = plant.snapshot();
    let mut bad = saved.clone();
    bad.state.q[3] = f64::NAN;
    let e = plant.restore(bad).unwrap_err();
    assert_eq!(
        e.to_string(),
        "plant snapshot: state.q[3]: not finite (NaN)"
    );
    let mut bad = saved.clone();
    bad.command[0] = f64::NAN;
    assert_eq!(
        plant.restore(bad).unwrap_err().key,
        "plant snapshot: command[0]"
    );
    let mut bad = saved.clone();
    bad.time = f64::NAN;
    assert_eq!(plant.restore(bad).unwrap_err().key, "plant snapshot: time");
    // A snapshot's commands get the same limit to each motor's effort as held ones.
    let j = (0..n)
        .find(|&j| plant.robot().model.joint(j).actuated)
        .unwrap();
    let effort = plant.robot().model.joint(j).effort;
    let mut strong = saved;
    strong.command[j] = 10.0 * effort;
    plant.restore(strong).unwrap();
    assert_eq!(plant.snapshot().command[j], effort);
}

/// After a divergence the plant is not stepped on from the diverged state (whose NaN would reach the dynamics)
/// until it gets a sound one.
#[test]
fn a_diverged_plant_refuses_to_advance_until_it_gets_a_sound_state() {
    let mut plant = floating_tekken2();
    let start = plant.state().clone();
    let mut s = start.clone();
    s.twist[5] = -1e200;
    plant.set_state(s).unwrap();
    let PlantError::Diverged(first) = plant.advance(0.01).unwrap_err() else {
        panic!("expected a divergence")
    };
    let diverged = plant.state().clone();
    // Diverged to NaN: stepping on from here is what hit the articulated inertia's Cholesky `expect`.
    assert!(first.value.is_nan(), "{first}");
    let again = plant.advance(0.01).unwrap_err();
    let PlantError::Stopped(same) = &again else {
        panic!("{again}")
    };
    assert_eq!(same.to_string(), first.to_string());
    assert!(
        again.to_string().ends_with(
            "the plant stays stopped there until a snapshot is restored or a state is set"
        ),
        "{again}"
    );
    assert_eq!(
        plant.time(),
        first.time,
        "a refused advance changes nothing"
    );
    assert_eq!(format!("{:?}", plant.state()), format!("{diverged:?}"));
    plant.set_state(start).unwrap();
    plant.advance(0.01).unwrap();
}

/// Every plant setting is checked when the plant is built: out of range they did not fail, they misbehaved (a
/// negative σ flipped the noise sample's sign, NaN made every reading NaN, a negative limit stiffness pushed
/// joints out, a negative threshold closed the foot switch on any contact).
#[test]
fn plant_settings_out_of_range_are_refused_naming_their_key() {
    let build = |config: PlantConfig| {
        Plant::new(
            Robot::builtin("tekken2").unwrap(),
            Terrain::default(),
            config,
        )
        .map(|_| ())
        .unwrap_err()
        .to_string()
    };
    let mut c = PlantConfig::default();
    c.noise.gyro = -0.01;
    assert_eq!(
        build(c),
        "plant.noise.gyro: must be finite and ≥ 0, got -0.01"
    );
    let mut c = PlantConfig::default();
    c.noise.foot_load = f64::NAN;
    assert_eq!(
        build(c),
        "plant.noise.foot_load: must be finite and ≥ 0, got NaN"
    );
    let c = PlantConfig {
        joint_limit_stiffness: -50.0,
        ..PlantConfig::default()
    };
    assert!(build(c).starts_with("plant.joint_limit_stiffness: "));
    let c = PlantConfig {
        foot_switch_threshold: -0.2,
        ..PlantConfig::default()
    };
    assert!(build(c).starts_with("plant.foot_switch_threshold: "));
    let c = PlantConfig {
        gravity: [0.0, 0.0, f64::INFINITY],
        ..PlantConfig::default()
    };
    assert_eq!(
        build(c),
        "plant.gravity: must be finite, got [0.0, 0.0, inf]"
    );
    PlantConfig::default().check().unwrap();
}

/// A command with one torque that is not finite is refused whole, naming the joint: the commands held before stay
/// as they were (none of the refused command's finite torques is held, clamped or not).
#[test]
fn a_refused_command_leaves_the_held_ones_unchanged() {
    use spinal_msgs::{Commands, Leg, LegJoint};
    let mut plant = Plant::new(
        propped_tekken2(),
        Terrain::default(),
        PlantConfig::default(),
    )
    .unwrap();
    let mut held = Commands::default();
    held.legs[Leg::LF.index()].set_torque(LegJoint::HipPitch, -0.5);
    plant.hold_commands(&held).unwrap();
    let before = plant.snapshot();
    let mut bad = Commands::default();
    bad.legs[Leg::LF.index()].set_torque(LegJoint::HipPitch, 1e6);
    bad.legs[Leg::LF.index()].set_torque(LegJoint::Ankle, 5.0);
    bad.legs[Leg::RH.index()].set_torque(LegJoint::Knee, f64::NAN);
    let e = plant.hold_commands(&bad).unwrap_err();
    assert_eq!(e.key, "commands.rh.knee", "{e}");
    assert_eq!(
        plant.snapshot(),
        before,
        "the refused command changed what the plant holds"
    );
}

const BALL_RADIUS: f64 = 0.05;

/// A 1 kg solid ball of radius 5 cm (I = 2/5 m r²), one contact sphere at its centre, resting on the ground.
fn ball() -> Plant {
    let i = 0.4 * BALL_RADIUS * BALL_RADIUS;
    let urdf = format!(
        r#"<robot name="ball"><link name="body"><inertial><mass value="1.0"/>
  <inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"#
    );
    let extras = format!(
        "name = \"ball\"\nurdf = \"ball.urdf\"\nbase = \"floating\"\nstanding_height = {BALL_RADIUS}\n\
         [imu]\nlink = \"body\"\n[[contact]]\nname = \"shell\"\nlink = \"body\"\nposition = [0, 0, 0]\n\
         radius = {BALL_RADIUS}\nrole = \"body\"\n"
    );
    let robot = Robot::from_description(&urdf, "ball.urdf", &extras, "ball.toml", None).unwrap();
    let mut plant = Plant::new(robot, Terrain::default(), PlantConfig::default()).unwrap();
    // Settled into the ground's spring before anything rolls.
    plant.advance(0.5).unwrap();
    plant
}

/// The ball's forward speed and its spin about the axis it rolls on (world y).
fn speed_and_spin(plant: &Plant) -> (f64, f64) {
    let s = plant.state();
    let v = s.orientation * spinal_plant::spatial::linear(&s.twist);
    let w = s.orientation * spinal_plant::spatial::angular(&s.twist);
    (v.x, w.y)
}

fn set_speed_and_spin(plant: &mut Plant, speed: f64, spin: f64) {
    let mut s = plant.state().clone();
    let v = s.orientation.inverse() * Vector3::new(speed, 0.0, 0.0);
    let w = s.orientation.inverse() * Vector3::new(0.0, spin, 0.0);
    s.twist = spinal_plant::spatial::spatial(w, v);
    plant.set_state(s).unwrap();
}

#[test]
fn a_ball_rolling_without_slip_rolls_on_pressing_its_weight_and_gaining_no_energy() {
    let mut plant = ball();
    let speed = 0.5;
    set_speed_and_spin(&mut plant, speed, speed / BALL_RADIUS);
    let e0 = energy(&plant);
    let weight = -plant.config().gravity[2];
    let mut highest = e0;
    for _ in 0..170 {
        plant.advance(0.01).unwrap();
        let t = plant.time();
        highest = highest.max(energy(&plant));
        let (v, w) = speed_and_spin(&plant);
        assert!(
            (v - speed).abs() < 1e-3 * speed,
            "t = {t:.2} s: speed {v} m/s, was {speed}"
        );
        assert!(
            (w * BALL_RADIUS - v).abs() < 1e-3 * speed,
            "t = {t:.2} s: skids at {} m/s",
            w * BALL_RADIUS - v
        );
        // Rolling is no change of the contact point's velocity for the implicit dampers to resist.
        let pressed = plant.contacts()[0].normal_force;
        assert!(
            (pressed - weight).abs() < 1e-3 * weight,
            "t = {t:.2} s: presses {pressed} N, weighs {weight} N"
        );
    }
    assert!(
        highest - e0 < 1e-6,
        "energy rose by {:.2e} J while rolling",
        highest - e0
    );
}

#[test]
fn a_spinning_ball_in_free_flight_keeps_its_velocity_under_every_integrator() {
    for integrator in [
        Integrator::ImplicitDamping,
        Integrator::SemiImplicitEuler,
        Integrator::Rk4,
    ] {
        let config = PlantConfig {
            contacts: false,
            gravity: [0.0; 3],
            integrator,
            ..PlantConfig::default()
        };
        let mut plant = Plant::new(ball().robot().clone(), Terrain::default(), config).unwrap();
        set_speed_and_spin(&mut plant, 0.5, 10.0);
        plant.advance(1.0).unwrap();
        let (v, w) = speed_and_spin(&plant);
        assert!(
            (v - 0.5).abs() < 1e-8 && (w - 10.0).abs() < 1e-8,
            "{integrator:?}: after 1 s at 10 rad/s: {v} m/s, {w} rad/s"
        );
    }
}

#[test]
fn a_ball_spun_on_the_spot_skids_then_rolls_at_two_sevenths_of_its_rim_speed() {
    let mut plant = ball();
    let spin = 20.0;
    set_speed_and_spin(&mut plant, 0.0, spin);
    let e0 = energy(&plant);
    let mut lowest = e0;
    for _ in 0..100 {
        plant.advance(0.01).unwrap();
        let e = energy(&plant);
        assert!(
            e <= lowest + 1e-4,
            "t = {:.2} s: energy rose from {lowest} to {e} J",
            plant.time()
        );
        lowest = lowest.min(e);
    }
    // Friction at the contact keeps the angular momentum about the contact point: I ω0 = (I + m r²) ω.
    let expected = 2.0 / 7.0 * spin * BALL_RADIUS;
    let (v, w) = speed_and_spin(&plant);
    assert!(
        (v - expected).abs() < 0.02 * expected,
        "rolls at {v} m/s, expected {expected}"
    );
    assert!(
        (w * BALL_RADIUS - v).abs() < 0.01 * expected,
        "still skids at {} m/s",
        w * BALL_RADIUS - v
    );
}

/// A force that is not finite is named where it arose, the joint and its force, before it reaches the state: the
/// plant keeps the step's start. (Through the dynamics one NaN reaches every body, so the state alone would blame
/// the trunk.) A continuous joint, meanwhile, may turn past any bound.
#[test]
fn a_force_that_is_not_finite_is_named_at_its_joint_and_a_continuous_joint_turns_without_bound() {
    let mut spinning = wheel(0.0);
    let mut s = spinning.state().clone();
    s.qd[0] = 100.0;
    spinning.set_state(s).unwrap();
    spinning.advance(11.0).unwrap();
    assert!(spinning.state().q[0] > 1000.0);

    let mut plant = wheel_damped(0.0, 1e308);
    let mut s = plant.state().clone();
    s.qd[0] = 10.0;
    plant.set_state(s.clone()).unwrap();
    let Err(PlantError::Diverged(d)) = plant.advance(0.01) else {
        panic!("a damper of 1e308 N m s at 10 rad/s gives no finite torque")
    };
    assert_eq!(
        (d.body.as_str(), d.quantity.as_str(), d.time),
        ("spin", "joint force", 0.0),
        "{d}"
    );
    assert_eq!(plant.state(), &s, "the step's start is kept");
}

/// RK4 keeps its order with a stuck contact: the tangential springs' slips are stepped with the state, each trial
/// from the previous stage's velocity, as the positions are. A block resting on its four corners, kicked sideways
/// too gently to slide, for 20 ms: halving the step cuts the error about sixteenfold.
#[test]
fn rk4_keeps_fourth_order_on_stuck_contacts() {
    let mut settled = Plant::new(block(), Terrain::default(), PlantConfig::default()).unwrap();
    settled.advance(0.5).unwrap();
    let mut kicked = settled.state().clone();
    kicked.twist[3] = 0.02;
    let run = |h: f64| {
        let config = PlantConfig {
            integrator: Integrator::Rk4,
            internal_step: h,
            ..PlantConfig::default()
        };
        let mut plant = Plant::new(block(), Terrain::default(), config).unwrap();
        plant.set_state(kicked.clone()).unwrap();
        plant.advance(0.02).unwrap();
        assert!(plant.contacts().iter().all(|c| c.active && !c.slipping));
        plant.state().position
    };
    let reference = run(2e-4 / 64.0);
    let errors: Vec<f64> = [2e-4, 1e-4, 5e-5]
        .iter()
        .map(|&h| (run(h) - reference).norm())
        .collect();
    for pair in errors.windows(2) {
        assert!(
            pair[0] / pair[1] > 10.0,
            "halving the step cut the error by {:.1} only: {errors:?}",
            pair[0] / pair[1]
        );
    }
}
