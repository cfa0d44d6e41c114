//! Each reflex fires above its threshold only, for its active time, not again within its delay; switching it off
//! removes its output and nothing else. Driven through the reflex layer with scripted sensors and CPG phases.

use spinal_controller::{ControllerParams, preset};
use spinal_msgs::{
    Attitude, Commands, CpgState, Leg, LegJoint, OscillatorState, Reflex, Sensors, UpperLevel,
};
use spinal_reflex::{ReflexLayer, ReflexParams};

const DT: f64 = 0.001;
const STEPS: usize = 1000;

/// What the script sets at step k: sensors, attitude, CPG phase y per leg.
type Script = dyn Fn(usize, f64) -> (Sensors, Attitude, [f64; 4]);

fn reflex_params(name: &str) -> (ReflexParams, UpperLevel) {
    let p: ControllerParams = preset(name).unwrap();
    (p.reflex.unwrap(), p.upper.into())
}

fn cpg(y: [f64; 4]) -> CpgState {
    CpgState {
        legs: y.map(|y| OscillatorState {
            u_e: (-y).max(0.0),
            u_f: y.max(0.0),
            y_e: (-y).max(0.0),
            y_f: y.max(0.0),
            y,
            ..Default::default()
        }),
        ..Default::default()
    }
}

fn run(p: &ReflexParams, upper: &UpperLevel, script: &Script) -> Vec<Commands> {
    let mut layer = ReflexLayer::default();
    (0..STEPS)
        .map(|k| {
            let t = k as f64 * DT;
            let (mut s, a, y) = script(k, t);
            s.time = t;
            layer.step(p, &s, &a, &cpg(y), upper, DT)
        })
        .collect()
}

/// Runs the script with `name` on and off, checks that off has no `reflex` flag and differs from on only in the
/// `joints` of the legs the reflex touches while it is flagged, and returns the "on" run.
fn compare(
    preset_name: &str,
    switch: &str,
    reflex: Reflex,
    joints: &[LegJoint],
    script: &Script,
) -> Vec<Commands> {
    compare_on_off(preset_name, switch, reflex, joints, script).0
}

/// [`compare`], returning both runs: (on, off).
fn compare_on_off(
    preset_name: &str,
    switch: &str,
    reflex: Reflex,
    joints: &[LegJoint],
    script: &Script,
) -> (Vec<Commands>, Vec<Commands>) {
    let (on_params, upper) = reflex_params(preset_name);
    let mut off_params = preset(preset_name).unwrap();
    off_params.set_enabled(switch, false).unwrap();
    let off_params = off_params.reflex.unwrap();
    let on = run(&on_params, &upper, script);
    let off = run(&off_params, &upper, script);
    for (k, (a, b)) in on.iter().zip(&off).enumerate() {
        for leg in Leg::ALL {
            let i = leg.index();
            assert!(
                !b.events.legs[i].contains(reflex),
                "{switch} off but flagged at step {k}"
            );
            let diff = a.events.legs[i].0 ^ b.events.legs[i].0;
            assert!(
                diff & !reflex.bit() == 0 || transmitted(reflex, diff),
                "{switch}: other flags changed at {k}"
            );
            for joint in LegJoint::ALL {
                let (ta, tb) = (a.legs[i].torque(joint), b.legs[i].torque(joint));
                let allowed = joints.contains(&joint) && any_flag(a, reflex);
                assert!(
                    ta == tb || allowed,
                    "{switch}: {leg:?} {joint:?} differs at step {k}: {ta} vs {tb}"
                );
            }
            assert_eq!(
                a.legs[i].state, b.legs[i].state,
                "{switch} must not change the A/B/C state"
            );
        }
    }
    assert!(
        on.iter().zip(&off).any(|(a, b)| a.legs != b.legs),
        "{switch} had no effect at all"
    );
    (on, off)
}

fn transmitted(reflex: Reflex, diff: u32) -> bool {
    reflex == Reflex::FlexorReflex && diff & !(reflex.bit() | Reflex::CrossedExtension.bit()) == 0
}

fn any_flag(c: &Commands, r: Reflex) -> bool {
    c.events.legs.iter().any(|f| f.contains(r))
}

/// Times at which `leg` carries `reflex`.
fn flagged(run: &[Commands], leg: Leg, reflex: Reflex) -> Vec<f64> {
    run.iter()
        .filter(|c| c.events.legs[leg.index()].contains(reflex))
        .map(|c| c.time)
        .collect()
}

/// Onsets (rising edges) of the flag.
fn onsets(run: &[Commands], leg: Leg, reflex: Reflex) -> Vec<f64> {
    run.windows(2)
        .filter(|w| {
            !w[0].events.legs[leg.index()].contains(reflex)
                && w[1].events.legs[leg.index()].contains(reflex)
        })
        .map(|w| w[1].time)
        .collect()
}

fn within(t: f64, a: f64, b: f64) -> bool {
    t >= a - 1e-9 && t < b - 1e-9
}

fn stand(s: &mut Sensors) {
    for l in &mut s.legs {
        l.hip_pitch.angle = -0.5;
        l.knee.angle = 0.61;
    }
}

#[test]
fn stretch_reflex_fires_at_touchdown_for_its_active_time_and_reaches_the_diagonal_leg() {
    // Touchdowns of LF at 0.1 s, 0.4 s (inside the 0.4 s non-responsive time) and 0.6 s.
    let script = |_k: usize, t: f64| {
        let mut s = Sensors::default();
        stand(&mut s);
        s.legs[0].foot_contact = within(t, 0.1, 0.35) || within(t, 0.4, 0.45) || t >= 0.6 - 1e-9;
        (s, Attitude::default(), [-0.1, 0.1, 0.1, -0.1])
    };
    let (on, off) = compare_on_off(
        "patrush-trot",
        "stretch_reflex",
        Reflex::StretchReflex,
        &[LegJoint::HipPitch],
        &script,
    );
    let lf = flagged(&on, Leg::LF, Reflex::StretchReflex);
    assert!(
        lf.iter()
            .all(|&t| within(t, 0.1, 0.3) || within(t, 0.6, 0.8)),
        "{lf:?}"
    );
    assert_eq!(lf.len(), 400, "two active times of 0.2 s");
    assert_eq!(onsets(&on, Leg::LF, Reflex::StretchReflex), vec![0.1, 0.6]);
    // Transmitted to RH, with its torque.
    assert_eq!(flagged(&on, Leg::RH, Reflex::StretchReflex), lf);
    assert!(flagged(&on, Leg::LH, Reflex::StretchReflex).is_empty());
    let hip_torque = reflex_params("patrush-trot").0.stretch_reflex.hip_torque;
    let k = 150;
    assert!((on[k].legs[0].hip_pitch - off[k].legs[0].hip_pitch + hip_torque).abs() < 1e-12);
    assert!((on[k].legs[3].hip_pitch - off[k].legs[3].hip_pitch + hip_torque).abs() < 1e-12);
}

#[test]
fn stretch_reflex_waits_for_the_stance_and_reaches_only_a_supporting_diagonal_leg() {
    // LF's oscillator swings until 0.3 s; its foot scuffs the ground at 0.1 s and is down again from 0.25 s, before
    // the stance begins. RH, its diagonal, swings until 0.4 s.
    let script = |_k: usize, t: f64| {
        let mut s = Sensors::default();
        stand(&mut s);
        s.legs[0].foot_contact = within(t, 0.1, 0.15) || t >= 0.25 - 1e-9;
        let y_lf = if t < 0.3 - 1e-9 { 0.1 } else { -0.1 };
        let y_rh = if t < 0.4 - 1e-9 { 0.1 } else { -0.1 };
        (s, Attitude::default(), [y_lf, -0.1, -0.1, y_rh])
    };
    let (on, off) = compare_on_off(
        "patrush-trot",
        "stretch_reflex",
        Reflex::StretchReflex,
        &[LegJoint::HipPitch],
        &script,
    );
    // No reflex for the scuff nor for the early landing: it fires when the supporting phase begins.
    assert_eq!(onsets(&on, Leg::LF, Reflex::StretchReflex), vec![0.3]);
    let lf = flagged(&on, Leg::LF, Reflex::StretchReflex);
    assert_eq!(lf.len(), 200, "one active time of 0.2 s");
    // RH gets the transmitted torque only once it supports too.
    let rh = flagged(&on, Leg::RH, Reflex::StretchReflex);
    assert!(rh.iter().all(|&t| within(t, 0.4, 0.5)), "{rh:?}");
    assert_eq!(rh.len(), 100);
    let hip_torque = reflex_params("patrush-trot").0.stretch_reflex.hip_torque;
    let k = 350;
    assert_eq!(on[k].legs[3].hip_pitch, off[k].legs[3].hip_pitch);
    let k = 450;
    assert!((on[k].legs[3].hip_pitch - off[k].legs[3].hip_pitch + hip_torque).abs() < 1e-12);
}

#[test]
fn flexor_reflex_lifts_a_swinging_leg_and_extends_the_supporting_ones() {
    // LF swings throughout until 0.7 s; toe hits at 0.2, 0.35 (refractory) and 0.55; a toe contact in stance
    // (after 0.7 s) does nothing.
    let script = |_k: usize, t: f64| {
        let mut s = Sensors::default();
        stand(&mut s);
        s.legs[0].toe_contact = [0.2, 0.35, 0.55, 0.8]
            .iter()
            .any(|&t0| within(t, t0, t0 + 0.01));
        s.legs[1].foot_contact = true;
        s.legs[2].foot_contact = true;
        let y_lf = if t < 0.7 { 0.2 } else { -0.2 };
        (s, Attitude::default(), [y_lf, -0.2, -0.2, 0.2])
    };
    let on = compare(
        "patrush-trot",
        "flexor_reflex",
        Reflex::FlexorReflex,
        &[LegJoint::HipPitch, LegJoint::Knee],
        &script,
    );
    assert_eq!(onsets(&on, Leg::LF, Reflex::FlexorReflex), vec![0.2, 0.55]);
    assert_eq!(
        flagged(&on, Leg::LF, Reflex::FlexorReflex).len(),
        200,
        "two active times of 0.1 s"
    );
    // Crossed extension on the two legs in contact only.
    assert_eq!(flagged(&on, Leg::LH, Reflex::CrossedExtension).len(), 200);
    assert_eq!(flagged(&on, Leg::RF, Reflex::CrossedExtension).len(), 200);
    assert!(flagged(&on, Leg::RH, Reflex::CrossedExtension).is_empty());
    // A toe switch held closed (an obstacle the swing keeps pushing against) is a sustained stimulus: the reflex
    // fires again once its non-responsive time has passed (seed 000 Fig. 5), not only on the switch's closing.
    let held = move |k: usize, t: f64| {
        let (mut s, a, y) = script(k, t);
        s.legs[0].toe_contact = within(t, 0.2, 0.6);
        (s, a, y)
    };
    let held_on = compare(
        "patrush-trot",
        "flexor_reflex",
        Reflex::FlexorReflex,
        &[LegJoint::HipPitch, LegJoint::Knee],
        &held,
    );
    let again = onsets(&held_on, Leg::LF, Reflex::FlexorReflex);
    assert_eq!(again.len(), 2, "{again:?}");
    // Again once its non-responsive time is over, in that very period (0.5 s), not one later.
    assert!((again[1] - 0.5).abs() < 1e-9, "{again:?}");
    // Crossed extension alone can be switched off.
    compare(
        "patrush-trot",
        "crossed_extension",
        Reflex::CrossedExtension,
        &[LegJoint::HipPitch],
        &script,
    );
}

#[test]
fn stumble_flexor_reflex_flexes_the_knee_in_the_flexor_phase_until_the_leg_escapes() {
    // LF stumbles at 0.1 s (5 ms), at 0.2 s (refractory), at 0.4 s (60 ms), at 0.7 s (held past the active
    // time) and at 0.95 s (stance). Its knee lags its swing target from 0.6 s on.
    let script = |_k: usize, t: f64| {
        let mut s = Sensors::default();
        stand(&mut s);
        s.legs[0].toe_contact = [
            (0.1, 0.105),
            (0.2, 0.205),
            (0.4, 0.46),
            (0.7, 0.88),
            (0.95, 0.96),
        ]
        .iter()
        .any(|&(a, b)| within(t, a, b));
        s.legs[0].knee.angle = if t < 0.6 { 1.4 } else { 0.95 };
        let y_lf = if t < 0.88 { 0.2 } else { -0.2 };
        (s, Attitude::default(), [y_lf, -0.2, -0.2, 0.2])
    };
    let on = compare(
        "tekken2-trot",
        "stumble_flexor_reflex",
        Reflex::StumbleFlexorReflex,
        &[LegJoint::Knee],
        &script,
    );
    // Non-responsive 0.25 s: 0.1 fires, 0.2 is refractory, 0.4 and 0.7 fire, 0.95 is in stance.
    let ms: Vec<i64> = onsets(&on, Leg::LF, Reflex::StumbleFlexorReflex)
        .iter()
        .map(|t| (t * 1000.0).round() as i64)
        .collect();
    assert_eq!(ms, vec![100, 400, 700]);
    // Released when the toe leaves the face, at the latest after the active time of 0.15 s.
    let active = flagged(&on, Leg::LF, Reflex::StumbleFlexorReflex);
    let lasting = |a: f64, b: f64| active.iter().filter(|&&t| within(t, a, b)).count();
    assert_eq!(
        (lasting(0.1, 0.2), lasting(0.4, 0.5), lasting(0.7, 1.0)),
        (5, 60, 150)
    );
    // φ̂ = φ_stmbl + 0.7: the knee torque is the PD toward 2.1 rad.
    let (p, _) = reflex_params("tekken2-trot");
    let sd = p.spring_damper.unwrap();
    let g6 = sd.fore.knee_ab_gain;
    let expected = (g6 * 0.7).min(p.torque_limits.knee);
    assert!(
        (on[450].legs[0].knee - expected).abs() < 1e-9,
        "{}",
        on[450].legs[0].knee
    );
    // A knee still below its swing target at the stumble: 0.7 rad beyond the target, not beyond the knee.
    let swing_knee = p.geometry.knee_for_height(-0.5, sd.swing_height);
    assert!(swing_knee > 0.95 + 0.05, "{swing_knee}");
    let expected = (g6 * (swing_knee + 0.7 - 0.95)).min(p.torque_limits.knee);
    assert!(
        (on[750].legs[0].knee - expected).abs() < 1e-9,
        "{} vs {expected}",
        on[750].legs[0].knee
    );
}

#[test]
fn sideways_stepping_turns_the_swinging_feet_downhill_above_its_threshold() {
    let script = |_k: usize, t: f64| {
        let mut s = Sensors::default();
        stand(&mut s);
        let roll = if t < 0.5 { 0.005 } else { 0.05 };
        (
            s,
            Attitude {
                roll,
                ..Default::default()
            },
            [0.2, -0.2, -0.2, 0.2],
        )
    };
    let on = compare(
        "tekken2-trot",
        "sideways_stepping",
        Reflex::SidewaysStepping,
        &[LegJoint::HipYaw],
        &script,
    );
    let lf = flagged(&on, Leg::LF, Reflex::SidewaysStepping);
    assert!(
        lf.iter().all(|&t| t >= 0.5 - 1e-9) && lf.len() == 500,
        "only above 0.01 rad of roll"
    );
    assert!(
        flagged(&on, Leg::LH, Reflex::SidewaysStepping).is_empty(),
        "stance legs do not step"
    );
    // Right side down: every swinging foot toward the right (ψ < 0 is clockwise), ψ = −k_stpr·roll under the
    // yaw PD gain G8.
    let (p, _) = reflex_params("tekken2-trot");
    let k = p.sideways_stepping.gain;
    let sd = p.spring_damper.unwrap();
    assert!((on[700].legs[0].hip_yaw - sd.fore.yaw_gain * (-k * 0.05)).abs() < 1e-12);
    assert!((on[700].legs[3].hip_yaw - sd.hind.yaw_gain * (-k * 0.05)).abs() < 1e-12);
}

#[test]
fn corrective_stepping_holds_the_landing_posture_until_contact() {
    // LF swings until 0.1 s, then the CPG enters stance with no ground under the foot until 0.4 s.
    let script = |_k: usize, t: f64| {
        let mut s = Sensors::default();
        stand(&mut s);
        let l = &mut s.legs[0];
        // Short of θ̂_csr until 0.2 s, then past it, with the knee past φ̂_csr: no ground where it should be.
        let cs = reflex_params("tekken2-trot").0.corrective_stepping;
        l.hip_pitch.angle = cs.hip_reference + if t < 0.2 { 0.2 } else { -0.1 };
        l.knee.angle = cs.knee_reference - 0.1;
        l.foot_contact = t >= 0.4 - 1e-9;
        let y_lf = if t < 0.1 { 0.2 } else { -0.2 };
        (s, Attitude::default(), [y_lf, -0.2, -0.2, 0.2])
    };
    let on = compare(
        "tekken2-trot",
        "corrective_stepping",
        Reflex::CorrectiveStepping,
        &[LegJoint::HipPitch, LegJoint::Knee],
        &script,
    );
    let lf = flagged(&on, Leg::LF, Reflex::CorrectiveStepping);
    // Not while the hip is short of θ̂_csr (below threshold), then until the foot lands.
    assert_eq!(lf.first(), Some(&0.2));
    assert_eq!(lf.len(), 200, "released by the contact at 0.4 s");
}

#[test]
fn corrective_stepping_reads_the_pitch_against_the_slope_it_walks_on() {
    // LF enters stance at 0.1 s with no ground under it, its hip 0.1 rad short of the body's own reference and its
    // knee past φ̂_csr. The trunk is pitched 0.25 rad nose down: from the start (a steady descent), or from 0.5 s (the
    // fore legs dropping down a step on level ground).
    let script = |pitch_from: f64| {
        move |_k: usize, t: f64| {
            let mut s = Sensors::default();
            stand(&mut s);
            let cs = reflex_params("tekken2-low-trot").0.corrective_stepping;
            s.legs[0].hip_pitch.angle = cs.hip_reference + 0.1;
            s.legs[0].knee.angle = cs.knee_reference - 0.1;
            let a = Attitude {
                pitch: if t >= pitch_from - 1e-9 { -0.25 } else { 0.0 },
                ..Default::default()
            };
            let y_lf = if t < 0.1 { 0.2 } else { -0.2 };
            (s, a, [y_lf, -0.2, -0.2, 0.2])
        }
    };
    let (slope_aware, upper) = reflex_params("tekken2-low-trot");
    assert!(slope_aware.corrective_stepping.slope_time > 0.0);
    let mut whole_pitch = slope_aware;
    whole_pitch.corrective_stepping.slope_time = 0.0;
    let fired = |p: &ReflexParams, pitch_from: f64| {
        onsets(
            &run(p, &upper, &script(pitch_from)),
            Leg::LF,
            Reflex::CorrectiveStepping,
        )
        .first()
        .copied()
    };
    // Eq. 8 as written takes the whole pitch: the reference moves 0.25 rad forward and the descent's leg is past it.
    assert_eq!(fired(&whole_pitch, 0.0), Some(0.1));
    // Read against the slope, a steady descent's body-frame landing is a normal one.
    assert_eq!(fired(&slope_aware, 0.0), None);
    // A pitch the slope estimate has not yet taken in moves the reference as eq. 8 does.
    assert_eq!(fired(&slope_aware, 0.5), Some(0.5));
}

#[test]
fn crossed_flexor_lowers_the_contralateral_swing_height_after_a_yielding_touchdown() {
    // RF touches down at 0.1 s with a straight leg (no stimulus), lifts, and at 0.5 s with a deeply bent knee.
    let script = |_k: usize, t: f64| {
        let mut s = Sensors::default();
        stand(&mut s);
        s.legs[2].foot_contact = within(t, 0.1, 0.3) || t >= 0.5 - 1e-9;
        s.legs[2].knee.angle = if t < 0.4 { 0.61 } else { 1.6 };
        // Near the usual swing posture, so the knee PD is not saturated either way.
        s.legs[0].knee.angle = 1.7;
        let y_lf = if t < 0.9 { 0.2 } else { -0.2 };
        (s, Attitude::default(), [y_lf, -0.2, -0.2, 0.2])
    };
    let on = compare(
        "tekken2-trot",
        "crossed_flexor",
        Reflex::CrossedFlexor,
        &[LegJoint::Knee],
        &script,
    );
    let lf = flagged(&on, Leg::LF, Reflex::CrossedFlexor);
    assert_eq!(lf.first(), Some(&0.5), "only the yielding touchdown");
    // Active 0.3 s.
    assert_eq!(lf.len(), 300);
    assert!(flagged(&on, Leg::RH, Reflex::CrossedFlexor).is_empty());
}

#[test]
fn crossed_flexor_raises_the_next_swing_of_a_leg_still_in_stance_and_ends_with_it() {
    // In a trot the contralateral leg lands just before this one lifts off: RF lands yielding at 0.3 s while LF
    // is still in stance; LF swings 0.35–0.5 s.
    let script = |_k: usize, t: f64| {
        let mut s = Sensors::default();
        stand(&mut s);
        s.legs[2].foot_contact = t >= 0.3 - 1e-9;
        s.legs[2].knee.angle = 1.6;
        s.legs[0].knee.angle = 1.7;
        let y_lf = if within(t, 0.35, 0.5) { 0.2 } else { -0.2 };
        (s, Attitude::default(), [y_lf, -0.2, -0.2, 0.2])
    };
    let (on, off) = compare_on_off(
        "tekken2-trot",
        "crossed_flexor",
        Reflex::CrossedFlexor,
        &[LegJoint::Knee],
        &script,
    );
    let lf = flagged(&on, Leg::LF, Reflex::CrossedFlexor);
    assert_eq!(lf.first(), Some(&0.3));
    assert_eq!(
        lf.len(),
        200,
        "held through the swing, released as it ends at 0.5 s"
    );
    // The raised swing is what it is for: LF's knee is driven differently in its swing than without the reflex.
    assert_ne!(on[400].legs[0].knee, off[400].legs[0].knee);
}

#[test]
fn stepping_reflex_stiffens_the_forward_swing_with_speed() {
    // Stance legs sweep back at 2 rad/s: the body moves forward at ≈ 0.5 m/s.
    let script = |_k: usize, t: f64| {
        let mut s = Sensors::default();
        stand(&mut s);
        for i in [1, 2] {
            s.legs[i].foot_contact = true;
            s.legs[i].hip_pitch.rate = -2.0;
        }
        // LF lifts off at −0.5 and is in B once the hip has passed its A target, hip_a_factor·θ_{C→A}: put it
        // as far beyond the target as the lift-off was short of it.
        let a_target = reflex_params("tekken2-trot")
            .0
            .spring_damper
            .unwrap()
            .fore
            .hip_a_factor
            * -0.5;
        s.legs[0].hip_pitch.angle = if t < 0.05 { -0.5 } else { 2.0 * a_target + 0.5 };
        let y_lf = if t < 0.02 { -0.2 } else { 0.2 };
        (s, Attitude::default(), [y_lf, -0.2, -0.2, 0.2])
    };
    let on = compare(
        "tekken2-trot",
        "stepping_reflex",
        Reflex::SteppingReflex,
        &[LegJoint::HipPitch],
        &script,
    );
    assert!(!flagged(&on, Leg::LF, Reflex::SteppingReflex).is_empty());
    assert_eq!(on[500].legs[0].state, spinal_msgs::SpringDamperState::B);
}

#[test]
fn muscle_stiffness_softens_a_bent_stance_knee() {
    let x_star = preset("patrush-trot")
        .unwrap()
        .reflex
        .unwrap()
        .muscle_stiffness
        .full_until;
    let script = move |_k: usize, t: f64| {
        let mut s = Sensors::default();
        stand(&mut s);
        // Landing on flat ground the knee is at patrush-trot's x*, where the curve starts; up a slope it is bent
        // further. The vestibulospinal reflex (nose up 0.2 rad) raises the fore knee's stance target by 0.6 rad, so
        // that the knee PD stays inside its torque limit and the softer gain shows in the torque.
        s.legs[0].knee.angle = if t < 0.5 { x_star } else { 0.8 };
        let a = Attitude {
            pitch: 0.2,
            vestibulospinal_active: true,
            ..Default::default()
        };
        (s, a, [-0.2, 0.2, 0.2, -0.2])
    };
    let on = compare(
        "patrush-trot",
        "muscle_stiffness",
        Reflex::MuscleStiffness,
        &[LegJoint::Knee],
        &script,
    );
    let lf = flagged(&on, Leg::LF, Reflex::MuscleStiffness);
    assert!(lf.iter().all(|&t| t >= 0.5 - 1e-9) && lf.len() == 500);
}

#[test]
fn vestibulospinal_reflex_follows_pitch_and_waits_for_the_cerebellum() {
    let script = |_k: usize, t: f64| {
        let mut s = Sensors::default();
        stand(&mut s);
        // Nose up 0.2 rad; the cerebellar coordination engages at 0.3 s.
        let a = Attitude {
            pitch: 0.2,
            vestibulospinal_active: t >= 0.3 - 1e-9,
            ..Default::default()
        };
        (s, a, [-0.2, 0.2, 0.2, -0.2])
    };
    // Patrush: the fore knees in stance bend; hind legs untouched.
    let on = compare(
        "patrush-trot",
        "vestibulospinal_reflex",
        Reflex::VestibulospinalReflex,
        &[LegJoint::Knee],
        &script,
    );
    assert!(on[100].legs[0].knee == on[200].legs[0].knee);
    assert!(
        on[400].legs[0].knee > on[200].legs[0].knee,
        "nose up bends the stance fore knee"
    );
    // Tekken: θ in C = θ_stance + body pitch (nose-down +): nose up pulls the stance hip back.
    let on = compare(
        "tekken-walk",
        "vestibulospinal_reflex",
        Reflex::VestibulospinalReflex,
        &[LegJoint::HipPitch],
        &script,
    );
    assert!(on[400].legs[0].hip_pitch < on[200].legs[0].hip_pitch);
}

#[test]
fn touchdown_stance_ends_the_fore_swing_at_contact_and_waits_for_the_extensor() {
    use spinal_msgs::SpringDamperState::{A, B, C};
    use spinal_reflex::TouchdownStance;
    // LF and LH swing from 0.02 s (in B from 0.05 s, past their A target as in the stepping test), touch down at
    // 0.3 s while their CPGs still swing; the extensors turn on at 0.6 s, the flexors again at 0.8 s. RF swings
    // the same way but its foot leaves the ground again at 0.45 s, with the flexor still on.
    let (params, upper) = reflex_params("tekken-bound");
    let a_target = params.spring_damper.unwrap().fore.hip_a_factor * -0.5;
    let script = move |_k: usize, t: f64| {
        let mut s = Sensors::default();
        stand(&mut s);
        for i in [0, 1, 2] {
            s.legs[i].hip_pitch.angle = if t < 0.05 { -0.5 } else { 2.0 * a_target + 0.5 };
        }
        s.legs[0].foot_contact = t >= 0.3 - 1e-9;
        s.legs[1].foot_contact = t >= 0.3 - 1e-9;
        s.legs[2].foot_contact = within(t, 0.3, 0.45);
        let y = if t < 0.02 || within(t, 0.6, 0.8) {
            -0.2
        } else {
            0.2
        };
        (s, Attitude::default(), [y, y, 0.2, -0.2])
    };
    assert_eq!(
        params.spring_damper.unwrap().touchdown_stance,
        TouchdownStance::Off
    );
    let off = run(&params, &upper, &script);
    let mut fore = params;
    fore.spring_damper.as_mut().unwrap().touchdown_stance = TouchdownStance::Fore;
    let on = run(&fore, &upper, &script);
    let state =
        |r: &[Commands], leg: Leg, t: f64| r[(t / DT).round() as usize].legs[leg.index()].state;
    // The papers' rule: the landed foot keeps swinging forward until the extensor.
    assert_eq!(state(&off, Leg::LF, 0.4), B);
    assert_eq!(state(&off, Leg::LF, 0.7), C);
    // With it the fore leg takes its stance targets at contact and keeps them through the rest of the old
    // flexor burst; the next flexor burst lifts it.
    assert_eq!(state(&on, Leg::LF, 0.299), B);
    assert_eq!(state(&on, Leg::LF, 0.3), C);
    assert_eq!(state(&on, Leg::LF, 0.59), C);
    assert_eq!(state(&on, Leg::LF, 0.7), C);
    assert_eq!(state(&on, Leg::LF, 0.85), A);
    assert_ne!(
        on[400].legs[0].hip_pitch, off[400].legs[0].hip_pitch,
        "the stance target replaces the swing target"
    );
    // A foot that leaves the ground again while the flexor holds swings on (C→A).
    assert_eq!(state(&on, Leg::RF, 0.4), C);
    assert_eq!(state(&on, Leg::RF, 0.5), A);
    // `Fore` leaves the hind legs to the papers' rule.
    for t in [0.4, 0.7, 0.85] {
        assert_eq!(state(&on, Leg::LH, t), state(&off, Leg::LH, t));
    }
    assert_eq!(state(&on, Leg::LH, 0.4), B);
}
