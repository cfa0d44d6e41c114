//! The responses' signs and sizes, against the papers' equations.

use spinal_cpg::responses::*;
use spinal_cpg::{OscillatorParams, ResponseParams, WsmTauState};
use spinal_msgs::{Attitude, Leg};

fn all_on() -> ResponseParams {
    ResponseParams {
        tonic_stretch: TonicStretch {
            enabled: true,
            gain: 3.0,
            theta0: -0.87,
        },
        vestibulospinal_correction: Switch { enabled: true },
        tonic_labyrinthine_roll: GainResponse {
            enabled: true,
            gain: 3.3,
        },
        tonic_labyrinthine_pitch: GainResponse {
            enabled: true,
            gain: 3.0,
        },
        corrective_stepping_response: CorrectiveSteppingResponse {
            enabled: true,
            extensor_input: 2.0,
        },
        wsm_tau: WsmTau {
            enabled: true,
            gain: 0.12,
            tau_min: 0.03,
            tau_max: 0.12,
            filter_time_constant: 0.0,
            start_from_tau: false,
        },
        cerebellar_tau: CerebellarTauAdjustment {
            enabled: true,
            allowed_lag: 0.03,
            gain: 1.0,
            max_factor: 1.5,
            pairing_window: 0.3,
        },
    }
}

fn only(f: impl Fn(&mut ResponseParams)) -> ResponseParams {
    let mut p = all_on();
    p.tonic_stretch.enabled = false;
    p.vestibulospinal_correction.enabled = false;
    p.tonic_labyrinthine_roll.enabled = false;
    p.tonic_labyrinthine_pitch.enabled = false;
    f(&mut p);
    p
}

#[test]
fn tonic_stretch_response_is_negative_feedback_on_the_hip() {
    let p = only(|p| p.tonic_stretch.enabled = true);
    let level = Attitude::default();
    // Seed 003 eq. 4–5: leg forward of θ0 → extensor (stance) strengthened, flexor weakened.
    let (e, f) = p.feed(Leg::LF, -0.5, &level);
    assert!((e - 3.0 * (-0.5 + 0.87)).abs() < 1e-12 && f == -e);
    let (e, _) = p.feed(Leg::LF, -1.0, &level);
    assert!(e < 0.0, "behind θ0 the flexor wins");
}

#[test]
fn vestibulospinal_correction_measures_the_hip_against_gravity() {
    let p = only(|p| {
        p.tonic_stretch.enabled = true;
        p.vestibulospinal_correction.enabled = true;
    });
    // Nose up 0.1 rad (paper pitch −0.1): θ_vsr = θ − (−0.1) = θ + 0.1, the leg's angle to the vertical.
    let up = Attitude {
        pitch: 0.1,
        ..Default::default()
    };
    let (e_up, _) = p.feed(Leg::LH, -0.5, &up);
    let (e_level, _) = p.feed(Leg::LH, -0.4, &Attitude::default());
    assert!((e_up - e_level).abs() < 1e-12);
}

#[test]
fn tonic_labyrinthine_responses_strengthen_the_extensors_on_the_low_side() {
    let roll = only(|p| p.tonic_labyrinthine_roll.enabled = true);
    let right_down = Attitude {
        roll: 0.1,
        ..Default::default()
    };
    for leg in Leg::ALL {
        let (e, f) = roll.feed(leg, 0.0, &right_down);
        let want = if leg.is_right() { 0.33 } else { -0.33 };
        assert!((e - want).abs() < 1e-12 && f == -e, "{leg:?}");
    }
    let pitch = only(|p| p.tonic_labyrinthine_pitch.enabled = true);
    let nose_down = Attitude {
        pitch: -0.1,
        ..Default::default()
    };
    for leg in Leg::ALL {
        let (e, _) = pitch.feed(leg, 0.0, &nose_down);
        let want = if leg.is_fore() { 0.3 } else { -0.3 };
        assert!(
            (e - want).abs() < 1e-12,
            "nose down: fore extensors stronger ({leg:?})"
        );
    }
    // Switched off, each term is gone and the others stay.
    let mut p = all_on();
    let a = Attitude {
        pitch: -0.1,
        roll: 0.1,
        ..Default::default()
    };
    let (with, _) = p.feed(Leg::RF, -0.5, &a);
    p.tonic_labyrinthine_roll.enabled = false;
    let (without, _) = p.feed(Leg::RF, -0.5, &a);
    assert!((with - without - 0.33).abs() < 1e-12);
}

#[test]
fn corrective_stepping_response_raises_the_extensor_input_by_two() {
    let p = all_on();
    let a = Attitude::default();
    let normal = p.drive(Leg::RF, 1.0, -0.5, &a, false);
    let corrected = p.drive(Leg::RF, 1.0, -0.5, &a, true);
    assert_eq!(corrected.u0_e, 3.0);
    assert_eq!(corrected.u0_f, 1.0);
    assert_eq!(
        (corrected.feed_e, corrected.feed_f),
        (normal.feed_e, normal.feed_f)
    );
    let mut off = p;
    off.corrective_stepping_response.enabled = false;
    assert_eq!(off.drive(Leg::RF, 1.0, -0.5, &a, true), normal);
}

#[test]
fn tau_follows_the_wide_stability_margin_and_the_cerebellum() {
    let p = all_on();
    let osc = OscillatorParams {
        tau: 0.06,
        tau_prime: 0.6,
        beta: 3.0,
        w_fe: -2.0,
        max_substep: 0.0005,
    };
    // Seed 001 eq. 3 and footnote 6: WSM 0.5 → τ = 0.06; τ' unchanged.
    let tc = p.time_constants(&osc, Some(0.5), 1.0);
    assert!((tc.tau - 0.06).abs() < 1e-12 && tc.tau_prime == 0.6);
    assert!((p.time_constants(&osc, Some(0.3), 1.0).tau - 0.036).abs() < 1e-12);
    assert_eq!(
        p.time_constants(&osc, Some(0.0), 1.0).tau,
        0.03,
        "clamped when the margin collapses"
    );
    assert_eq!(
        p.time_constants(&osc, None, 1.0).tau,
        0.06,
        "no WSM given: the table's τ"
    );
    let tc = p.time_constants(&osc, None, 1.2);
    assert!((tc.tau - 0.072).abs() < 1e-12 && (tc.tau_prime - 0.72).abs() < 1e-12);
}

#[test]
fn unfiltered_the_margin_that_sets_tau_is_this_periods() {
    let p = all_on().wsm_tau;
    let mut s = WsmTauState::default();
    for wsm in [0.65, 0.2, 0.5] {
        assert_eq!(s.update(&p, 0.04, Some(wsm), 0.01), Some(wsm));
    }
    assert_eq!(s.update(&p, 0.04, None, 0.01), Some(0.5), "no margin: held");
    assert_eq!(s.update(&p, 0.04, Some(f64::NAN), 0.01), Some(0.5));
}

#[test]
fn the_filtered_margin_lags_the_swings_within_a_step() {
    let p = WsmTau {
        filter_time_constant: 0.4,
        ..all_on().wsm_tau
    };
    let dt = 0.001;
    let mut s = WsmTauState::default();
    assert_eq!(
        s.update(&p, 0.04, Some(0.65), dt),
        Some(0.65),
        "starts at the first margin"
    );
    // One time constant of a held margin 0.3: 1 − 1/e of the way from 0.65.
    let mut m = None;
    for _ in 0..400 {
        m = s.update(&p, 0.04, Some(0.3), dt);
    }
    let expected = 0.3 + 0.35 * (-1.0f64).exp();
    assert!((m.unwrap() - expected).abs() < 1e-9, "{m:?} vs {expected}");
    // A margin swinging 0.2–0.8 every 0.15 s (a step): the filter settles near the mean, within ±0.05.
    let mut s = WsmTauState { margin: Some(0.5) };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..3000 {
        let wsm = if (k / 75) % 2 == 0 { 0.2 } else { 0.8 };
        let m = s.update(&p, 0.04, Some(wsm), dt).unwrap();
        if k >= 2000 {
            lo = lo.min(m);
            hi = hi.max(m);
        }
    }
    assert!(lo > 0.45 && hi < 0.55, "filtered margin in [{lo}, {hi}]");
}

#[test]
fn started_from_tau_the_standing_margin_does_not_set_tau() {
    let p = WsmTau {
        filter_time_constant: 0.4,
        start_from_tau: true,
        ..all_on().wsm_tau
    };
    let mut s = WsmTauState::default();
    // τ 0.04 is the margin 0.04/0.12 = 1/3; one period of 1 ms toward the standing 0.65 barely moves it.
    let m = s.update(&p, 0.04, Some(0.65), 0.001).unwrap();
    let expected = 1.0 / 3.0 + (0.65 - 1.0 / 3.0) * (1.0 - (-0.0025f64).exp());
    assert!((m - expected).abs() < 1e-12, "{m} vs {expected}");
    let osc = OscillatorParams {
        tau: 0.04,
        tau_prime: 0.4,
        beta: 3.0,
        w_fe: -2.0,
        max_substep: 0.0005,
    };
    let tau = all_on().time_constants(&osc, Some(m), 1.0).tau;
    assert!(
        (tau - 0.04).abs() < 1e-4,
        "τ {tau} starts at the oscillator's own"
    );
}

#[test]
fn the_cerebellum_lengthens_the_period_when_contact_lags_the_cpg_stance() {
    let p = all_on().cerebellar_tau;
    let mut c = CerebellumState::default();
    let dt = 0.001;
    // Each cycle of 0.5 s: CPG stance from 0.0 to 0.25, contact from `lag` after that.
    let cycle = |c: &mut CerebellumState, start: f64, lag: f64| {
        for k in 0..500 {
            let t = start + k as f64 * dt;
            let local = k as f64 * dt;
            let stance = local < 0.25;
            let contact = local >= lag && local < 0.25 + lag;
            c.observe(&p, t, [stance; 4], [contact; 4]);
        }
    };
    cycle(&mut c, 0.0, 0.0);
    assert_eq!(c.factor, 1.0);
    // Contacts 0.1 s late on a slope: the factor grows by 4 legs × (0.1 − 0.03).
    cycle(&mut c, 0.5, 0.1);
    assert!((c.factor - 1.28).abs() < 1e-9, "{}", c.factor);
    assert!((c.last_lag[0].unwrap() - 0.1).abs() < 1e-9);
    for k in 0..5 {
        cycle(&mut c, 1.0 + 0.5 * k as f64, 0.1);
    }
    assert_eq!(c.factor, 1.5, "bounded");
    // Back on flat ground, contact slightly ahead of the CPG: it relaxes to 1.
    for k in 0..10 {
        cycle(&mut c, 4.0 + 0.5 * k as f64, 0.0);
    }
    assert_eq!(c.factor, 1.0);
    // Switched off, it measures but never adjusts.
    let mut q = CerebellumState::default();
    let off = CerebellarTauAdjustment {
        enabled: false,
        ..p
    };
    for k in 0..500 {
        let local = k as f64 * dt;
        q.observe(&off, local, [local < 0.25; 4], [local >= 0.1; 4]);
    }
    assert_eq!(q.factor, 1.0);
    assert!(q.last_lag[0].is_some());
}
