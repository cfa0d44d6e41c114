//! The closed loop: determinism, scenario errors, and agreement between controller presets and robot descriptions.

use spinal_msgs::{Leg, LegJoint};
use spinal_plant::robot::Robot;
use spinal_runner::{Scenario, metrics, run};

#[test]
fn two_runs_of_a_scenario_are_identical() {
    let mut s = Scenario::default_scenario();
    s.duration = 0.3;
    let mut a = Vec::new();
    let mut b = Vec::new();
    run(&s, |p, _| a.push((p.sensors, p.commands, p.truth.position))).unwrap();
    run(&s, |p, _| b.push((p.sensors, p.commands, p.truth.position))).unwrap();
    assert_eq!(a.len(), 300);
    assert!(a == b, "same scenario, same seed: traces must be equal");
}

#[test]
fn the_loop_holds_commands_over_the_period() {
    let s = Scenario::default_scenario();
    let mut lp = s.build().unwrap();
    let first = lp.step().unwrap();
    assert_eq!(first.sensors.time, 0.0);
    assert!((lp.plant.time() - s.control_period).abs() < 1e-15);
    let second = lp.step().unwrap();
    assert!((second.sensors.time - s.control_period).abs() < 1e-15);
    assert!(
        first
            .commands
            .legs
            .iter()
            .any(|l| l.hip_pitch != 0.0 || l.knee != 0.0),
        "the controller acts from step 0"
    );
}

/// `late_commands` at fraction 0 is the run without it, bit for bit; at fraction 1 the plant holds every period the
/// commands of the period before, their servo laws evaluated on this period's sensors (the loop stepped by hand
/// that way gives the same trace; replaying the old torques gives another).
#[test]
fn late_commands_hold_the_previous_periods_commands() {
    let mut s = Scenario::default_scenario();
    s.duration = 0.3;
    let trace = |s: &Scenario| {
        let mut t = Vec::new();
        run(s, |p, _| t.push((p.sensors, p.commands, p.truth.position))).unwrap();
        t
    };
    let on_time = trace(&s);
    let mut never = s.clone();
    never
        .set(&spinal_runner::Override {
            key: "late_commands.fraction".into(),
            value: 0.0.into(),
        })
        .unwrap();
    assert!(never.late_commands.is_some());
    assert!(trace(&never) == on_time, "fraction 0 changes nothing");

    let mut always = s.clone();
    always.late_commands = Some(spinal_runner::schedule::LateCommands {
        fraction: 1.0,
        periods: 1,
        seed: 3,
    });
    let late = trace(&always);
    let by_hand = |fresh: bool| {
        let mut lp = s.build().unwrap();
        let mut trace = Vec::new();
        let mut previous: Option<spinal_msgs::Commands> = None;
        for _ in 0..300 {
            let sensors = lp.plant.sensors();
            let position = lp.plant.ground_truth().position;
            let commands = lp.controller.step(&sensors, lp.period);
            let held = match previous {
                Some(c) if fresh => c.evaluated_on(&sensors),
                Some(c) => c,
                None => commands,
            };
            lp.plant.hold_commands(&held).unwrap();
            lp.plant.advance(lp.period).unwrap();
            previous = Some(commands);
            trace.push((sensors, commands, position));
        }
        trace
    };
    assert!(
        late == by_hand(true),
        "fraction 1: every period one period late"
    );
    assert!(
        late != by_hand(false),
        "the held laws are closed on the fresh sensors"
    );
    assert!(late != on_time, "late commands change the run");
    assert_eq!(
        late[..2],
        on_time[..2],
        "period 0 has nothing older to hold"
    );
}

/// The operator steers the turn command against the heading: a trot whose fore hip yaws are set 0.05 rad off turns
/// left (0.31 rad in 4 s), and with an operator it stays near its course, the turn command it gives leaning right.
#[test]
fn an_operator_steers_a_turning_trot_back_to_its_course() {
    let mut s = Scenario::default_scenario();
    s.set_args(&["duration=4", "reflex.spring_damper.fore.yaw_target=0.05"])
        .unwrap();
    let heading_and_turns = |s: &Scenario| {
        let mut lp = s.build().unwrap();
        let mut figures = metrics::MetricsAccumulator::new(&lp.plant, lp.period);
        let mut turns = Vec::new();
        for _ in 0..s.periods() {
            figures.add(&lp.step().unwrap());
            turns.push(lp.controller.upper_level().turn);
        }
        (figures.finish().heading_drift, turns)
    };
    let (free, free_turns) = heading_and_turns(&s);
    assert!(free > 0.2, "the biased trot turns left: {free}");
    assert!(free_turns.iter().all(|&t| t == 0.0), "no one steers it");

    let mut steered = s.clone();
    steered.set_args(&["operator.heading_gain=0.5"]).unwrap();
    let (held, turns) = heading_and_turns(&steered);
    assert!(held.abs() < free / 3.0, "steered {held} against {free} rad");
    let mean_turn = turns.iter().sum::<f64>() / turns.len() as f64;
    assert!(
        mean_turn < -0.005,
        "the operator leans the turn right: {mean_turn}"
    );
}

#[test]
fn invalid_scenarios_name_the_file_key_and_reason() {
    let base = "name = \"x\"\nrobot = \"tekken2\"\npreset = \"tekken2-trot\"\nduration = 1.0\n";
    let e =
        Scenario::parse(&base.replace("tekken2-trot", "tekken2-moonwalk"), "x.toml").unwrap_err();
    assert_eq!(
        (e.file.as_str(), e.fault.key.as_str()),
        ("x.toml", "preset")
    );
    assert!(e.fault.reason.contains("moonwalk"), "{e}");
    let e = Scenario::parse(&base.replace("1.0", "-2.0"), "x.toml").unwrap_err();
    assert_eq!(e.fault.key, "duration");
    // What a key added to the base scenario is refused for: the key named, and a word of the reason.
    let cases = [
        (
            "late_commands = { fraction = 1.5 }\n",
            "late_commands.fraction",
            "1.5",
        ),
        (
            "operator = { heading_gain = 0.0 }\n",
            "operator.heading_gain",
            "> 0",
        ),
        (
            "operator = { heading_gain = 0.1 }\n[[event]]\nat = 0.5\nturn = 0.2\n",
            "event[0].turn",
            "operator",
        ),
        (
            "operator = { heading_gain = 0.1 }\n[controller]\n\"upper.turn\" = 0.2\n",
            "controller.upper.turn",
            "operator",
        ),
        (
            "[[terrain.feature]]\nkind = \"step\"\nat = 1.0\nheight = inf\n",
            "terrain.feature[0].height",
            "",
        ),
    ];
    for (extra, key, reason) in cases {
        let e = Scenario::parse(&format!("{base}{extra}"), "x.toml").unwrap_err();
        assert_eq!(e.fault.key, key, "{extra}: {e}");
        assert!(e.fault.reason.contains(reason), "{extra}: {e}");
    }
    let e = Scenario::parse(&format!("{base}speed = 3\n"), "x.toml").unwrap_err();
    assert!(e.fault.reason.contains("speed"), "{e}");
    let e = Scenario::load(std::path::Path::new("/nonexistent/s.toml")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("/nonexistent/s.toml: -: cannot read"),
        "{e}"
    );
}

/// The reflex layer's inverse kinematics needs the leg lengths; they must be the robot's.
#[test]
fn preset_leg_geometry_matches_the_robot_description() {
    for (preset, robot) in [
        ("tekken2-trot", "tekken2"),
        ("tekken-walk", "tekken"),
        ("patrush-trot", "patrush"),
    ] {
        let params = spinal_controller::preset(preset).unwrap();
        let geometry = params
            .reflex
            .expect("a Matsuoka preset has a reflex layer")
            .geometry;
        let robot = Robot::builtin(robot).unwrap();
        let model = &robot.model;
        let joint_offset = |slot| {
            let j = robot.leg_joint(Leg::LF, slot).unwrap();
            model.bodies[model.joint_body[j]].tree.trans.norm()
        };
        let thigh = joint_offset(LegJoint::Knee);
        let toe = robot.contacts.iter().find(|c| c.name == "lf_toe").unwrap();
        let shank = joint_offset(LegJoint::Ankle) + toe.position.norm();
        assert!(
            (geometry.thigh - thigh).abs() < 1e-3,
            "{preset}: thigh {} vs {thigh}",
            geometry.thigh
        );
        assert!(
            (geometry.shank - shank).abs() < 1e-3,
            "{preset}: shank {} vs {shank}",
            geometry.shank
        );
    }
}

/// Every preset's commands carry the servo laws of their torques, in the frame of the plant's sensors: the laws
/// evaluated on the sensors the commands answer give the commands' torques (to rounding: the reflex layer sums in
/// the papers' hip frame). A plant holding the commands in a late period evaluates those laws on fresh sensors.
#[test]
fn every_presets_servo_laws_give_its_torques_on_its_sensors() {
    for preset in spinal_controller::PRESETS {
        let robot = match *preset {
            "patrush-pronk" | "patrush-bound" => "patrush_running",
            other => other.split('-').next().unwrap(),
        };
        let mut s = Scenario::default_scenario();
        s.preset = preset.to_string();
        s.robot = robot.to_string();
        s.duration = 0.5;
        let mut worst = 0.0f64;
        let mut driven = 0;
        run(&s, |p, _| {
            let again = p.commands.evaluated_on(&p.sensors);
            for leg in Leg::ALL {
                for joint in LegJoint::ALL {
                    let (a, b) = (
                        p.commands.leg(leg).torque(joint),
                        again.leg(leg).torque(joint),
                    );
                    worst = worst.max((a - b).abs());
                    driven += usize::from(a != 0.0);
                }
            }
        })
        .unwrap();
        assert!(
            worst < 1e-9,
            "{preset}: the laws give torques up to {worst} N m off"
        );
        assert!(driven > 0, "{preset}: no torque at all");
    }
}

/// The controller's torque limits are the motors' of the robot description: a controller that believes it has
/// more torque than the plant gives plans with torque it never gets (Tekken's hip was 4.0 N m here, 3.0 there).
#[test]
fn preset_torque_limits_match_the_robot_description() {
    for (preset, robot) in [
        ("tekken-walk", "tekken"),
        ("tekken-bound", "tekken"),
        ("tekken2-walk", "tekken2"),
        ("tekken2-trot", "tekken2"),
    ] {
        let limits = spinal_controller::preset(preset)
            .unwrap()
            .reflex
            .expect("a Matsuoka preset has a reflex layer")
            .torque_limits;
        let robot = Robot::builtin(robot).unwrap();
        let joints: Vec<_> = robot.model.joints().collect();
        for leg in Leg::ALL {
            for (slot, limit) in [
                (LegJoint::HipYaw, limits.hip_yaw),
                (LegJoint::HipPitch, limits.hip_pitch),
                (LegJoint::Knee, limits.knee),
            ] {
                let effort = joints[robot.leg_joint(leg, slot).unwrap()].effort;
                assert_eq!(limit, effort, "{preset} {leg:?} {slot:?}");
            }
        }
    }
}

/// The one hip-angle mapping of the controller (θ_paper = θ_encoder + hip_offset) puts the papers' standing angle
/// θ0 on the robot's standing pose. Tekken's standing angle is tuned (`TEKKEN_STANDING_THETA`), and its walk and
/// bound take their tonic stretch origins elsewhere in that frame, so for them the frame is checked, not θ0.
#[test]
fn preset_hip_offset_maps_the_standing_angle_onto_the_standing_pose() {
    let theta0 = |preset: &str| {
        spinal_controller::preset(preset)
            .unwrap()
            .cpg
            .unwrap()
            .responses
            .tonic_stretch
            .theta0
    };
    let tekken = spinal_controller::presets::TEKKEN_STANDING_THETA;
    for (preset, robot, standing_angle) in [
        ("tekken2-trot", "tekken2", theta0("tekken2-trot")),
        ("patrush-trot", "patrush", theta0("patrush-trot")),
        ("tekken-walk", "tekken", tekken),
        ("tekken-bound", "tekken", tekken),
    ] {
        let geometry = spinal_controller::preset(preset)
            .unwrap()
            .reflex
            .unwrap()
            .geometry;
        let robot = Robot::builtin(robot).unwrap();
        for leg in Leg::ALL {
            let j = robot.leg_joint(leg, LegJoint::HipPitch).unwrap();
            let standing = robot.standing_pose[j];
            assert!(
                (geometry.paper_hip(standing) - standing_angle).abs() < 1e-9,
                "{preset} {leg:?}: standing hip {standing} maps to {} not {standing_angle}",
                geometry.paper_hip(standing)
            );
        }
    }
}

/// The running presets read Feed's hip angle from the running robot's standing pose (knees at 90°, θ = 0 there),
/// not from the encoder zero, where the shank of a 90° knee is horizontal.
#[test]
fn patrush_running_presets_measure_the_hip_from_the_running_standing_pose() {
    let robot = Robot::builtin("patrush_running").unwrap();
    for preset in ["patrush-pronk", "patrush-bound"] {
        let geometry = spinal_controller::preset(preset)
            .unwrap()
            .reflex
            .unwrap()
            .geometry;
        for leg in Leg::ALL {
            let standing = robot.standing_pose[robot.leg_joint(leg, LegJoint::HipPitch).unwrap()];
            assert!(
                geometry.paper_hip(standing).abs() < 1e-9,
                "{preset} {leg:?}: standing hip {standing} maps to {}",
                geometry.paper_hip(standing)
            );
        }
    }
}

/// Issue 6's bar: Tekken2 walks over the whole default course (two 1 cm strips, then a 4° slope) without falling,
/// in a trot, and straight. The default run's tekken2-low-trot: 3.57 m, LH 0.46, RF 0.53, RH 0.96 of a cycle after
/// LF, its heading 0.005 rad off at the end (on its own gains since session 23, its stumbles read from its ankle
/// since session 24; 3.60 m and 0.044 rad before session 23).
/// tekken2-trot, the stiffer stance the experiment rows ran until session 17, turned 0.65 rad and drifted 0.9 m
/// sideways over the same course, and fell in 33 of 60 noise draws of it before session 18's contact springs, this
/// one in none then and none since (components/NOTEBOOK.md, "P1 and P2 against tekken2-trot").
#[test]
fn tekken2_trots_over_the_default_course() {
    let s = Scenario::default_scenario();
    assert_eq!(
        s.preset,
        spinal_controller::DEFAULT_PRESET,
        "the default run's preset has one name, the controller FMU's default"
    );
    let summary = run(&s, |_, _| {}).unwrap();
    let m = &summary.metrics;
    assert_eq!(summary.stopped, None, "the run must reach its end");
    assert_eq!(m.fell_at, None, "fell: {m:?}");
    // The slope starts at 2.8 m: the robot must be on it by the end.
    assert!(m.distance > 2.8, "distance {:.2} m: {m:?}", m.distance);
    assert!(
        m.heading_drift.abs() < 0.1 && m.lateral_drift.abs() < 0.2,
        "straight: heading {:.3} rad, sideways {:.3} m",
        m.heading_drift,
        m.lateral_drift
    );
    let [lf, lh, rf, rh] = &summary.stances;
    let after_lh = |other| metrics::relative_phase(lh, other).expect("a phase");
    eprintln!(
        "after LH: LF {:.2}, RF {:.2}, RH {:.2}",
        after_lh(lf),
        after_lh(rf),
        after_lh(rh)
    );
    assert!(
        metrics::phase_distance(after_lh(rh), 0.5) < 0.1,
        "hind legs alternate: RH {:.2} after LH",
        after_lh(rh)
    );
    // The diagonal pairs move together: what makes it a trot.
    assert!(
        metrics::phase_distance(after_lh(rf), 0.0) < 0.1,
        "LH and RF together: RF {:.2} after LH",
        after_lh(rf)
    );
    // A loose trot: the strides keep those phases with a coherence of 0.81 here (0.78–0.89, mean 0.80, over 60
    // draws of sensor noise; 0.57 on session 18's gains), under the 0.82 a named gait needs, so the summary labels
    // it free. Far from phases that wander (0.3 or less).
    let coherence = m.phase_coherence.expect("phases");
    assert!(coherence > 0.5, "phase coherence {coherence:.2}");
}

/// The lateral-sequence walk is the robust Tekken2 gait: the default course at the default plant step and at half
/// of it (the implicit dampers make the two agree), without a fall.
#[test]
fn tekken2_walk_crosses_the_default_course_at_two_plant_steps() {
    for step in ["2e-4", "1e-4"] {
        let mut s = Scenario::default_scenario();
        for arg in [
            "preset=\"tekken2-walk\"".to_string(),
            format!("plant.internal_step={step}"),
        ] {
            s.set(&spinal_runner::overrides::Override::parse(&arg).unwrap())
                .unwrap();
        }
        let summary = run(&s, |_, _| {}).unwrap();
        let m = &summary.metrics;
        assert_eq!(
            summary.stopped, None,
            "step {step}: the run must reach its end"
        );
        assert_eq!(m.fell_at, None, "step {step}: fell: {m:?}");
        assert!(
            m.distance > 4.0,
            "step {step}: distance {:.2} m",
            m.distance
        );
    }
}

/// Owaki's leg servos are PDs at the control period on a light leg: their damping must not overshoot within a
/// step, or an unloaded swing leg's servo chatters between its torque limits (issue 7: D·h/I was 1.3).
#[test]
fn owaki_swing_leg_servos_do_not_chatter() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/experiments/E19.toml"
    );
    let mut s = Scenario::load(std::path::Path::new(path)).unwrap();
    s.duration = 3.0;
    let limit = s
        .controller_params()
        .unwrap()
        .phase
        .unwrap()
        .hip_torque_limit;
    let mut previous: Option<[(f64, f64, bool); 4]> = None;
    let (mut swing_steps, mut flips) = (0, 0);
    run(&s, |p, _| {
        let now = std::array::from_fn(|i| {
            let c = &p.commands.legs[i];
            (c.hip_pitch, c.hip_roll, p.sensors.legs[i].foot_contact)
        });
        if let Some(before) = previous {
            for (b, n) in before.iter().zip(&now) {
                if b.2 || n.2 {
                    continue;
                }
                swing_steps += 1;
                let flip = |x: f64, y: f64| x * y < 0.0 && x.abs().min(y.abs()) > 0.5 * limit;
                flips += usize::from(flip(b.0, n.0) || flip(b.1, n.1));
            }
        }
        previous = Some(now);
    })
    .unwrap();
    assert!(swing_steps > 500, "the legs swing: {swing_steps} steps");
    assert!(
        flips * 100 < swing_steps,
        "{flips} of {swing_steps} swing steps flip a servo torque past half its limit"
    );
}
