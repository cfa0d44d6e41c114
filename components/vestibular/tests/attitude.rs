use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spinal_msgs::{Inclination, Sensors};
use spinal_vestibular::{
    AttitudeFilter, Vestibular, VestibularParams, VestibulospinalCoordination,
};

const DT: f64 = 0.001;

fn params() -> VestibularParams {
    VestibularParams {
        filter: AttitudeFilter {
            crossover: 0.5,
            bias_time: 4.0,
        },
        coordination: VestibulospinalCoordination {
            enabled: true,
            threshold: 0.06,
            min_duration: 0.3,
            release_threshold: 0.04,
        },
    }
}

/// Body pitching as `pitch(t)` (nose up), gyro with `bias` on y, inclinometer with white noise of `noise` rad.
fn run(pitch: impl Fn(f64) -> f64, bias: f64, noise: f64, duration: f64) -> Vec<(f64, f64, f64)> {
    let p = params();
    let mut v = Vestibular::default();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut out = Vec::new();
    let mut t = 0.0;
    while t < duration {
        let truth = pitch(t);
        let rate = (pitch(t + 1e-6) - pitch(t - 1e-6)) / 2e-6;
        let s = Sensors {
            time: t,
            // Nose-up pitch is a rotation about −y.
            gyro: [0.0, -rate + bias, 0.0],
            inclinometer: Inclination {
                pitch: truth + noise * rng.random_range(-1.732..1.732),
                roll: 0.0,
            },
            ..Default::default()
        };
        let a = v.step(&p, &s, DT);
        out.push((t, truth, a.pitch));
        t += DT;
    }
    out
}

fn rms_error(trace: &[(f64, f64, f64)], from: f64) -> f64 {
    let e: Vec<f64> = trace
        .iter()
        .filter(|x| x.0 >= from)
        .map(|x| (x.2 - x.1).powi(2))
        .collect();
    (e.iter().sum::<f64>() / e.len() as f64).sqrt()
}

#[test]
fn a_biased_gyro_does_not_make_the_estimate_drift() {
    let trace = run(|_| 0.1, 0.05, 0.0, 60.0);
    let last = trace.last().unwrap();
    assert!(
        (last.2 - 0.1).abs() < 2e-3,
        "estimate {} after 60 s with a 0.05 rad/s gyro bias",
        last.2
    );
    // Pure integration of the same gyro would be 3 rad off by now.
}

#[test]
fn inclinometer_noise_is_filtered() {
    let noise = 0.02;
    let trace = run(
        |t| 0.1 * (2.0 * std::f64::consts::PI * 1.5 * t).sin(),
        0.0,
        noise,
        20.0,
    );
    let rms = rms_error(&trace, 5.0);
    assert!(
        rms < 0.2 * noise,
        "rms {rms} should be well below the inclinometer noise {noise}"
    );
    // And a fast motion is followed, not smoothed away: the gyro carries it.
    assert!(rms < 0.01 * 0.1 * 10.0);
}

#[test]
fn the_vestibulospinal_reflex_engages_after_the_minimum_duration_and_releases_below_threshold() {
    let p = params();
    let mut v = Vestibular::default();
    let at = |pitch: f64, duration: f64, v: &mut Vestibular| {
        let mut active = Vec::new();
        let n = (duration / DT).round() as usize;
        for _ in 0..n {
            let s = Sensors {
                inclinometer: Inclination { pitch, roll: 0.0 },
                ..Default::default()
            };
            active.push(v.step(&p, &s, DT).vestibulospinal_active);
        }
        active
    };
    // A bump: beyond the threshold for less than the minimum duration does nothing.
    assert!(at(0.0, 0.5, &mut v).iter().all(|a| !a));
    assert!(at(0.1, 0.2, &mut v).iter().all(|a| !a));
    assert!(at(0.0, 0.5, &mut v).iter().all(|a| !a));
    // Below the threshold forever: nothing.
    assert!(at(0.055, 2.0, &mut v).iter().all(|a| !a));
    // A slope: engages once beyond it for longer than the minimum duration (plus the filter's settling).
    let slope = at(0.1, 1.0, &mut v);
    let onset = slope.iter().position(|a| *a).expect("engages") as f64 * DT;
    assert!(onset > 0.3 && onset < 0.45, "onset after {onset} s");
    assert!(slope[slope.len() - 1]);
    // Still engaged between the release threshold and the threshold.
    assert!(at(0.05, 1.0, &mut v).iter().skip(800).all(|a| *a));
    // Released below the release threshold.
    assert!(!at(0.0, 1.0, &mut v).last().unwrap());

    // Without coordination the reflex is always engaged.
    let mut q = p;
    q.coordination.enabled = false;
    let mut w = Vestibular::default();
    assert!(w.step(&q, &Sensors::default(), DT).vestibulospinal_active);
}

#[test]
fn the_minimum_duration_is_counted_in_whole_periods_without_round_off() {
    // 300 periods of 1 ms sum to just over 0.3 s: counted exactly, "longer than 0.3 s" is the 301st period beyond
    // the threshold, not the 300th by the sum's round-off.
    let p = params();
    let mut v = Vestibular::default();
    let s = Sensors {
        inclinometer: Inclination {
            pitch: 0.1,
            roll: 0.0,
        },
        ..Default::default()
    };
    let attitudes: Vec<_> = (0..2000).map(|_| v.step(&p, &s, DT)).collect();
    let beyond = attitudes
        .iter()
        .position(|a| a.pitch.abs() > p.coordination.threshold)
        .expect("the estimate crosses the threshold");
    let engaged = attitudes
        .iter()
        .position(|a| a.vestibulospinal_active)
        .expect("engages");
    assert_eq!(engaged - beyond, 300);
}

#[test]
fn validation_names_the_key() {
    let mut p = params();
    p.filter.crossover = -1.0;
    let e = p
        .validate(&spinal_params::Key::root("vestibular"))
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "vestibular.filter.crossover: must be > 0, got -1"
    );
}
