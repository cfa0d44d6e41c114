//! Cross-checks of the two dynamics paths on random trees and random states.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::model::{Base, Model};

/// A random URDF tree: `n` links, each hung from a random earlier one by a revolute or prismatic joint with a
/// random axis and offset, with random (physical) inertias.
pub(crate) fn random_urdf(rng: &mut ChaCha8Rng, n: usize) -> String {
    let mut s = String::from("<robot name=\"random\">\n");
    let inertial = |rng: &mut ChaCha8Rng| {
        let (a, b, c): (f64, f64, f64) = (
            rng.random_range(0.01..0.1),
            rng.random_range(0.01..0.1),
            rng.random_range(0.01..0.1),
        );
        let m: f64 = rng.random_range(0.1..2.0);
        // A box's moments always satisfy the triangle inequality.
        let (ixx, iyy, izz) = (
            m * (b * b + c * c) / 12.0,
            m * (a * a + c * c) / 12.0,
            m * (a * a + b * b) / 12.0,
        );
        format!(
            "<inertial><origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/><mass value=\"{m}\"/><inertia ixx=\"{ixx}\" iyy=\"{iyy}\" izz=\"{izz}\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial>",
            rng.random_range(-0.1..0.1),
            rng.random_range(-0.1..0.1),
            rng.random_range(-0.1..0.1),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
    };
    s += &format!("<link name=\"l0\">{}</link>\n", inertial(rng));
    for i in 1..n {
        s += &format!("<link name=\"l{i}\">{}</link>\n", inertial(rng));
        let parent = rng.random_range(0..i);
        let kind = if rng.random_bool(0.2) {
            "prismatic"
        } else {
            "revolute"
        };
        s += &format!(
            "<joint name=\"j{i:02}\" type=\"{kind}\"><parent link=\"l{parent}\"/><child link=\"l{i}\"/><origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/><axis xyz=\"{} {} {}\"/><limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"1\"/></joint>\n",
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
    }
    s + "</robot>\n"
}

pub(crate) fn random_state(rng: &mut ChaCha8Rng, model: &Model) -> State {
    let mut state = State::zero(model);
    state.position = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(0.0..1.0),
    );
    state.orientation = UnitQuaternion::from_euler_angles(
        rng.random_range(-3.0..3.0),
        rng.random_range(-1.5..1.5),
        rng.random_range(-3.0..3.0),
    );
    for k in 0..6 {
        state.twist[k] = rng.random_range(-2.0..2.0);
    }
    for j in 0..model.joint_count() {
        state.q[j] = rng.random_range(-1.5..1.5);
        state.qd[j] = rng.random_range(-3.0..3.0);
    }
    state
}

fn assert_close(a: f64, b: f64, rel: f64, what: &str) {
    let scale = 1.0_f64.max(a.abs()).max(b.abs());
    assert!((a - b).abs() <= rel * scale, "{what}: {a} vs {b}");
}

#[test]
fn aba_equals_crba_on_random_trees_and_states() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for base in [Base::Floating, Base::Planar] {
        for trial in 0..20 {
            let n = rng.random_range(2..18);
            let mut model =
                Model::from_urdf(&random_urdf(&mut rng, n), "random.urdf", base).unwrap();
            // Half the trees get rotor inertias, which both paths must add to the joint's own diagonal.
            if trial % 2 == 1 {
                for b in &mut model.bodies {
                    if let Some(j) = &mut b.joint {
                        j.armature = rng.random_range(0.0..0.01);
                    }
                }
            }
            let mut kin = Kinematics::new(&model);
            let mut aba = ArticulatedBodies::new(&model);
            let mut out = Acceleration {
                base: Motion::zeros(),
                qdd: vec![],
            };
            for _ in 0..5 {
                let state = random_state(&mut rng, &model);
                kin.update(&model, &state);
                let tau: Vec<f64> = (0..model.joint_count())
                    .map(|_| rng.random_range(-5.0..5.0))
                    .collect();
                let external: Vec<_> = (0..model.bodies.len())
                    .map(|_| Motion::from_fn(|_, _| rng.random_range(-3.0..3.0)))
                    .collect();
                let g = Vector3::new(0.0, 0.0, -9.81);
                aba.forward(&model, &kin, &tau, &external, &g, &mut out);
                let check = forward_dynamics_crba(&model, &kin, &tau, &external, &g);
                for k in 0..6 {
                    assert_close(
                        out.base[k],
                        check.base[k],
                        1e-9,
                        &format!("{base:?} trial {trial} base[{k}]"),
                    );
                }
                for j in 0..model.joint_count() {
                    assert_close(
                        out.qdd[j],
                        check.qdd[j],
                        1e-9,
                        &format!("{base:?} trial {trial} qdd[{j}]"),
                    );
                }
            }
        }
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_gives_kinetic_energy() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let model =
        Model::from_urdf(&random_urdf(&mut rng, 12), "random.urdf", Base::Floating).unwrap();
    let mut kin = Kinematics::new(&model);
    let state = random_state(&mut rng, &model);
    kin.update(&model, &state);
    let h = mass_matrix(&model, &kin);
    assert!((&h - h.transpose()).abs().max() < 1e-12);
    assert!(h.clone().cholesky().is_some());
    let mut v = nalgebra::DVector::zeros(h.nrows());
    v.rows_mut(0, 6).copy_from(&state.twist);
    v.rows_mut(6, model.joint_count())
        .copy_from_slice(&state.qd);
    let from_h = 0.5 * v.dot(&(&h * &v));
    assert_close(
        from_h,
        kinetic_energy(&model, &kin, &state.qd),
        1e-12,
        "kinetic energy",
    );
}

#[test]
fn a_free_body_falls_with_gravity_and_spins_by_euler() {
    let urdf = r#"<robot name="b"><link name="box"><inertial><mass value="2"/><inertia ixx="0.1" iyy="0.2" izz="0.3" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"#;
    let model = Model::from_urdf(urdf, "box.urdf", Base::Floating).unwrap();
    let mut kin = Kinematics::new(&model);
    let mut state = State::zero(&model);
    state.orientation = UnitQuaternion::from_euler_angles(0.4, 0.0, 0.0);
    state.twist = Motion::new(1.0, 2.0, 3.0, 0.0, 0.0, 0.0);
    kin.update(&model, &state);
    let mut aba = ArticulatedBodies::new(&model);
    let mut out = Acceleration {
        base: Motion::zeros(),
        qdd: vec![],
    };
    let g = Vector3::new(0.0, 0.0, -9.81);
    aba.forward(&model, &kin, &[], &[], &g, &mut out);
    // Euler's equations: I ω̇ = −ω × I ω.
    let i = Matrix3::from_diagonal(&Vector3::new(0.1, 0.2, 0.3));
    let w = Vector3::new(1.0, 2.0, 3.0);
    let expected = i.try_inverse().unwrap() * -(w.cross(&(i * w)));
    for k in 0..3 {
        assert_close(out.base[k], expected[k], 1e-12, "ω̇");
    }
    // The origin (the centre of mass) accelerates with g, seen in body coordinates.
    let g_body = state.orientation.inverse() * g;
    for k in 0..3 {
        assert_close(out.base[3 + k], g_body[k], 1e-12, "v̇");
    }
}

/// A state that is not finite gives a singular articulated inertia: reported with its body, or NaN accelerations
/// from `forward`, never a panic.
#[test]
fn a_state_that_is_not_finite_names_the_singular_body_instead_of_panicking() {
    let link = |name: &str| {
        format!(
            r#"<link name="{name}"><inertial><mass value="2"/><inertia ixx="0.1" iyy="0.2" izz="0.3" ixy="0" ixz="0" iyz="0"/></inertial></link>"#
        )
    };
    let urdf = format!(
        r#"<robot name="b">{}{}<joint name="hinge" type="revolute"><parent link="trunk"/><child link="leg"/><origin xyz="0.1 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint></robot>"#,
        link("trunk"),
        link("leg")
    );
    let model = Model::from_urdf(&urdf, "b.urdf", Base::Floating).unwrap();
    let mut state = State::zero(&model);
    state.q[0] = f64::NAN;
    let e = state.check(&model).unwrap_err();
    assert_eq!(e.to_string(), "q[0]: not finite (NaN)");
    let mut kin = Kinematics::new(&model);
    kin.update(&model, &state);
    let mut aba = ArticulatedBodies::new(&model);
    let mut out = Acceleration {
        base: Motion::zeros(),
        qdd: vec![0.0],
    };
    let g = Vector3::new(0.0, 0.0, -9.81);
    let singular = aba
        .try_forward(&model, &kin, &[0.0], &[], &g, &mut out)
        .unwrap_err();
    assert_eq!(model.bodies[singular.body].name, "trunk");
    aba.forward(&model, &kin, &[0.0], &[], &g, &mut out);
    assert!(out.base.iter().chain(&out.qdd).all(|a| a.is_nan()));
}
