//! The controller's own wide stability margin (τ = 0.12·WSM) against the plant: its body schema is the robot's,
//! and on the walking robot its estimate, from joint angles and the vestibular attitude alone, follows the
//! ground truth's margin.

use spinal_msgs::{Leg, LegJoint};
use spinal_plant::robot::Robot;
use spinal_runner::overrides::Override;
use spinal_runner::{Scenario, metrics};

#[test]
fn the_tekken2_body_schema_is_the_robot_description() {
    let params = spinal_controller::preset("tekken2-trot").unwrap();
    let schema = params.reflex.unwrap().body_schema.expect("a body schema");
    let robot = Robot::builtin("tekken2").unwrap();
    let model = &robot.model;
    for leg in Leg::ALL {
        // The hip pitch axis: the yaw joint's place on the trunk plus the pitch joint's below it.
        let offset = |slot| {
            let j = robot.leg_joint(leg, slot).unwrap();
            model.bodies[model.joint_body[j]].tree.trans
        };
        let hip = offset(LegJoint::HipYaw) + offset(LegJoint::HipPitch);
        let expected = schema.hips[leg.index()];
        for k in 0..3 {
            assert!(
                (hip[k] - expected[k]).abs() < 1e-9,
                "{leg:?}: hip {hip:?} vs schema {expected:?}"
            );
        }
    }
    // The standing robot's centre of mass, in the trunk frame.
    let lp = Scenario::default_scenario().build().unwrap();
    let truth = lp.plant.ground_truth();
    let q = truth.orientation;
    assert!(q[..3].iter().all(|c| c.abs() < 1e-9), "starts level: {q:?}");
    for k in 0..3 {
        let com = truth.center_of_mass[k] - truth.position[k];
        assert!(
            (com - schema.center_of_mass[k]).abs() < 5e-4,
            "axis {k}: {com} vs schema {:?}",
            schema.center_of_mass
        );
    }
    // The WSM's width: the robot description's (the trunk's 135 mm, seed 001 eq. 3), not the hips' distance.
    assert_eq!(schema.width, robot.wsm_width);
    assert!((schema.body_width() - metrics::body_width(&lp.plant)).abs() < 1e-12);
}

#[test]
fn the_controllers_margin_follows_the_ground_truth_while_walking() {
    // On tekken2-trot, whose margin swings by about ±0.1 within each step: the default run's lower trot swings by a
    // third of that, too little for a correlation to show that the estimate follows the swing.
    let mut s = Scenario::default_scenario();
    s.set(&Override::parse("preset=tekken2-trot").unwrap())
        .unwrap();
    let mut lp = s.build().unwrap();
    let width = metrics::body_width(&lp.plant);
    let (mut estimates, mut truths) = (Vec::new(), Vec::new());
    while lp.plant.time() < 3.0 {
        let p = lp.step().unwrap();
        let feet = p.truth.feet.map(|f| [f[0], f[1]]);
        let com = [p.truth.center_of_mass[0], p.truth.center_of_mass[1]];
        truths.push(metrics::wide_stability_margin(com, feet, width));
        estimates.push(lp.controller.wsm().expect("tekken2 has a body schema"));
    }
    let n = truths.len() as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / n;
    let (me, mt) = (mean(&estimates), mean(&truths));
    let error = estimates
        .iter()
        .zip(&truths)
        .map(|(e, t)| (e - t).abs())
        .sum::<f64>()
        / n;
    let covariance = estimates
        .iter()
        .zip(&truths)
        .map(|(e, t)| (e - me) * (t - mt))
        .sum::<f64>();
    let spread = |v: &[f64], m: f64| v.iter().map(|x| (x - m).powi(2)).sum::<f64>().sqrt();
    let correlation = covariance / (spread(&estimates, me) * spread(&truths, mt));
    eprintln!(
        "mean estimate {me:.3}, truth {mt:.3}, mean |error| {error:.4}, correlation {correlation:.3}"
    );
    // The margin swings by about ±0.1 within each step; the estimate must follow the swing, not just the mean.
    assert!(spread(&truths, mt) / n.sqrt() > 0.03, "the margin moves");
    assert!(error < 0.03, "mean |estimate − truth| {error}");
    assert!(correlation > 0.9, "correlation {correlation}");
}
