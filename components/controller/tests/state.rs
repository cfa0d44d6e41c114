//! Save → restore → continue equals an unbroken run, bit for bit.

use spinal_controller::{Controller, ControllerState, PRESETS};
use spinal_msgs::Commands;

mod common;
use common::sensors;

fn run(
    c: &mut Controller,
    from: usize,
    to: usize,
    mut last: Commands,
    out: &mut Vec<Commands>,
) -> Commands {
    for k in from..to {
        last = c.step(&sensors(k, &last), 0.001);
        out.push(last);
    }
    last
}

#[test]
fn restoring_a_saved_state_resumes_bit_identically() {
    for name in PRESETS {
        let mut unbroken = Controller::from_preset(name).unwrap();
        let mut reference = Vec::new();
        run(&mut unbroken, 0, 3000, Commands::default(), &mut reference);

        let mut first = Controller::from_preset(name).unwrap();
        let mut resumed = Vec::new();
        let last = run(&mut first, 0, 1700, Commands::default(), &mut resumed);
        // Through JSON, by value, into a fresh controller.
        let saved = serde_json::to_string(first.state()).unwrap();
        drop(first);
        let mut second = Controller::from_preset(name).unwrap();
        let state: ControllerState = serde_json::from_str(&saved).unwrap();
        second.restore(state).unwrap();
        run(&mut second, 1700, 3000, last, &mut resumed);

        assert_eq!(reference.len(), resumed.len());
        for (k, (a, b)) in reference.iter().zip(&resumed).enumerate() {
            assert_eq!(a, b, "{name}: diverged at step {k}");
            for (la, lb) in a.legs.iter().zip(&b.legs) {
                assert_eq!(la.hip_pitch.to_bits(), lb.hip_pitch.to_bits());
            }
        }
        // The run did something: torques change and the CPG moved.
        assert!(
            reference.windows(2).any(|w| w[0].legs != w[1].legs),
            "{name}"
        );
        assert_eq!(second.cpg_state(), unbroken.cpg_state());
        assert_eq!(second.attitude(), unbroken.attitude());
    }
}

#[test]
fn the_filtered_wsm_of_tau_is_saved_with_the_state() {
    let filtered = || {
        let mut c = Controller::from_preset("tekken2-trot").unwrap();
        for (key, value) in [
            ("cpg.responses.wsm_tau.enabled", "true"),
            ("cpg.responses.wsm_tau.filter_time_constant", "0.5"),
            ("cpg.responses.wsm_tau.start_from_tau", "true"),
        ] {
            c.set_param(key, value).unwrap();
        }
        c
    };
    let mut unbroken = filtered();
    let mut reference = Vec::new();
    run(&mut unbroken, 0, 3000, Commands::default(), &mut reference);

    let mut first = filtered();
    let mut resumed = Vec::new();
    let last = run(&mut first, 0, 1700, Commands::default(), &mut resumed);
    let margin = first
        .state()
        .wsm_tau
        .margin
        .expect("a body schema gives a margin");
    // The filter lags: after 1.7 s from τ/gain it is neither its start nor this period's margin.
    assert_ne!(Some(margin), first.wsm());
    assert_ne!(margin, 0.04 / 0.12);
    let saved = serde_json::to_string(first.state()).unwrap();
    let mut second = filtered();
    second
        .restore(serde_json::from_str(&saved).unwrap())
        .unwrap();
    assert_eq!(second.state().wsm_tau.margin, Some(margin));
    run(&mut second, 1700, 3000, last, &mut resumed);
    assert_eq!(reference, resumed);
    assert_eq!(second.state(), unbroken.state());
}

#[test]
fn reset_returns_to_the_initial_state() {
    let mut c = Controller::from_preset("patrush-trot").unwrap();
    let initial = c.state().clone();
    run(&mut c, 0, 500, Commands::default(), &mut Vec::new());
    assert_ne!(c.state(), &initial);
    c.reset();
    assert_eq!(c.state(), &initial);
    let mut other = Controller::from_preset("owaki-walk").unwrap();
    assert!(
        other.restore(initial).is_err(),
        "a Matsuoka state does not fit the phase preset"
    );
}

#[test]
fn new_parameters_mid_run_keep_the_state() {
    let mut c = Controller::from_preset("tekken2-trot").unwrap();
    let mut out = Vec::new();
    run(&mut c, 0, 200, Commands::default(), &mut out);
    let before = c.state().clone();
    let mut p = c.params().clone();
    p.reflex.as_mut().unwrap().stretch_reflex.enabled = false;
    c.set_params(p.clone()).unwrap();
    assert_eq!(c.state(), &before, "the state goes on");
    assert_eq!(c.params(), &p);
    // Out of range, or of another kind of preset: refused, the running parameters kept.
    let mut bad = p.clone();
    bad.upper.turn = 9.0;
    assert_eq!(c.set_params(bad).unwrap_err().key, "upper.turn");
    let owaki = spinal_controller::preset("owaki-walk").unwrap();
    assert_eq!(c.set_params(owaki).unwrap_err().key, "cpg");
    assert_eq!(c.params(), &p);
}
