//! The whole schedule against a toy leg: each driven joint an inertia with viscous friction, the foot on the
//! ground while the leg is in stance. Not a plant, just enough to close the tonic stretch loop, which Tekken's
//! networks need to oscillate (Table 2's network is silent with Feed = 0).

use spinal_controller::Controller;
use spinal_cpg::analysis::{mean_period, phase_distance, relative_phase, upward_crossings};
use spinal_msgs::{Commands, Sensors, SpringDamperState};

const DT: f64 = 0.001;

/// Integrates the toy legs over one period under `c`, semi-implicitly.
fn toy_leg(s: &mut Sensors, c: &Commands) {
    const INERTIA: f64 = 0.004;
    const FRICTION: f64 = 0.05;
    for (l, cmd) in s.legs.iter_mut().zip(&c.legs) {
        for (j, tau) in [
            (&mut l.hip_pitch, cmd.hip_pitch),
            (&mut l.knee, cmd.knee),
            (&mut l.hip_yaw, cmd.hip_yaw),
        ] {
            j.rate += DT * (tau - FRICTION * j.rate) / INERTIA;
            j.angle += DT * j.rate;
        }
        l.foot_contact = cmd.state == SpringDamperState::C;
        l.foot_load = if l.foot_contact { 10.0 } else { 0.0 };
    }
    s.time += DT;
}

fn run(c: &mut Controller, seconds: f64) -> Vec<Vec<f64>> {
    let mut s = Sensors::default();
    for l in &mut s.legs {
        l.hip_pitch.angle = -0.6;
        l.knee.angle = 0.6;
    }
    let mut y = vec![Vec::new(); 4];
    let n = (seconds / DT) as usize;
    for k in 0..n {
        let cmd = c.step(&s, DT);
        if k > n / 2 {
            for (i, y) in y.iter_mut().enumerate() {
                y.push((s.time, c.cpg_state().legs[i].y));
            }
        }
        toy_leg(&mut s, &cmd);
    }
    y.iter().map(|y| upward_crossings(y)).collect()
}

#[test]
fn tekken_trot_networks_oscillate_in_trot_once_the_hip_feedback_closes_the_loop() {
    for name in ["tekken-walk", "tekken2-trot"] {
        let mut c = Controller::from_preset(name).unwrap();
        let crossings = run(&mut c, 10.0);
        let period =
            mean_period(&crossings[0], 4).unwrap_or_else(|| panic!("{name} does not oscillate"));
        let ph: Vec<f64> = (1..4)
            .map(|i| relative_phase(&crossings[0], &crossings[i]).unwrap())
            .collect();
        eprintln!("{name}: period {period:.3} s, LH/RF/RH phase {ph:.3?}");
        // The network's one-way fore → hind weights leave the hind oscillator behind its diagonal partner;
        // with tekken2-trot's short τ' (0.43) the toy legs show 0.08 of a cycle of that lag.
        assert!(
            phase_distance(ph[2], 0.0) < 0.1,
            "{name}: diagonal pair LF–RH together: {ph:?}"
        );
        assert!(
            phase_distance(ph[1], 0.5) < 0.1,
            "{name}: LF and RF alternate: {ph:?}"
        );
        assert!(period > 0.1 && period < 2.0);
    }
}

#[test]
fn owaki_phases_run_and_loaded_legs_wait_in_stance() {
    let mut c = Controller::from_preset("owaki-walk").unwrap();
    let mut s = Sensors::default();
    for _ in 0..2000 {
        c.step(&s, DT);
        s.time += DT;
    }
    let unloaded = c.cpg_state().phase;
    // 2 s at ω = 2π: two full turns, back to the start.
    assert!(
        unloaded
            .iter()
            .all(|&p| !(0.01..=std::f64::consts::TAU - 0.01).contains(&p)),
        "{unloaded:?}"
    );
    for l in &mut s.legs {
        l.foot_load = 12.0;
    }
    for _ in 0..2000 {
        c.step(&s, DT);
        s.time += DT;
    }
    let held = c.cpg_state().phase[0];
    assert!(
        held.sin() < 0.0 && held.cos() > 0.0,
        "held late in stance: {held}"
    );
}
