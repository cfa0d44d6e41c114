//! Every gait network, run open-loop (Feed = 0) from several initial states, locks to its phase pattern.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spinal_cpg::analysis::{mean_period, phase_distance, relative_phase, upward_crossings};
use spinal_cpg::{Gait, LegDrive, MatsuokaNetwork, NeuronState, OscillatorParams, Weights};

const DT: f64 = 0.001;

/// The Patrush trot oscillator (components/PROVENANCE.md).
fn patrush() -> OscillatorParams {
    OscillatorParams {
        tau: 0.044,
        tau_prime: 0.132,
        beta: 2.5,
        w_fe: -2.0,
        max_substep: 0.0005,
    }
}

/// Upward zero crossings of y per leg between `from` and `to`.
fn crossings(
    net: &mut MatsuokaNetwork,
    osc: &OscillatorParams,
    w: &Weights,
    from: f64,
    to: f64,
) -> Vec<Vec<f64>> {
    let drive = [LegDrive::tonic(1.0); 4];
    let mut samples = vec![Vec::new(); 4];
    while net.time < to {
        net.advance(osc, osc.time_constants(), w, &drive, DT);
        if net.time >= from {
            for (i, s) in samples.iter_mut().enumerate() {
                s.push((net.time, net.legs[i].y()));
            }
        }
    }
    samples.iter().map(|s| upward_crossings(s)).collect()
}

/// Phase of LH, RF, RH relative to LF in cycles, over the window, and the period.
fn phases(c: &[Vec<f64>]) -> ([f64; 3], f64) {
    let period = mean_period(&c[0], 5).expect("the network oscillates");
    let ph = std::array::from_fn(|k| relative_phase(&c[0], &c[k + 1]).unwrap());
    (ph, period)
}

fn random_state(rng: &mut ChaCha8Rng) -> [NeuronState; 4] {
    std::array::from_fn(|_| NeuronState {
        u_e: rng.random_range(-0.5..0.5),
        u_f: rng.random_range(-0.5..0.5),
        v_e: rng.random_range(0.0..0.5),
        v_f: rng.random_range(0.0..0.5),
    })
}

fn expected(gait: Gait) -> [f64; 3] {
    // LH, RF, RH relative to LF.
    match gait {
        Gait::Trot => [0.5, 0.5, 0.0],
        Gait::Pace => [0.0, 0.5, 0.5],
        Gait::Bound => [0.5, 0.0, 0.5],
        Gait::Pronk => [0.0, 0.0, 0.0],
        // Lateral sequence: LH, LF, RH, RF a quarter cycle apart.
        Gait::Walk => [0.75, 0.5, 0.25],
    }
}

#[test]
fn every_gait_network_locks_to_its_pattern_from_several_initial_states() {
    let osc = patrush();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for gait in [Gait::Trot, Gait::Pace, Gait::Walk, Gait::Pronk, Gait::Bound] {
        let w = Weights::patrush(gait);
        for trial in 0..4 {
            let mut net = MatsuokaNetwork::new(random_state(&mut rng));
            let c = crossings(&mut net, &osc, &w, 30.0, 34.0);
            assert!(
                c[0].len() > 5,
                "{gait:?} trial {trial}: no oscillation, y = {:?}",
                net.legs.map(|l| l.y())
            );
            let (ph, period) = phases(&c);
            let want = expected(gait);
            for k in 0..3 {
                let err = phase_distance(ph[k], want[k]);
                assert!(
                    err < 0.02,
                    "{gait:?} trial {trial}: phases {ph:?}, expected {want:?} (period {period})"
                );
            }
            if trial == 0 {
                eprintln!("{gait:?}: period {period:.3} s, phases (LH, RF, RH) {ph:.3?}");
            }
        }
    }
}

#[test]
fn the_patrush_trot_network_has_the_papers_period() {
    let osc = patrush();
    let mut net = MatsuokaNetwork::new(random_state(&mut ChaCha8Rng::seed_from_u64(9)));
    let c = crossings(&mut net, &osc, &Weights::patrush(Gait::Trot), 20.0, 26.0);
    let (_, period) = phases(&c);
    assert!(
        (period - 0.6).abs() < 0.03,
        "seed 000 §2.1.2: ≈0.6 s, got {period}"
    );
}

#[test]
fn the_bound_network_started_in_phase_drifts_from_pronk_to_bound() {
    // Seed 000 §4.3: equal initial states (pronk), weak fore–hind inhibition. A robot is never exactly
    // symmetric; the hind legs start 1e-3 off.
    let mut osc = patrush();
    osc.tau = 0.029;
    osc.tau_prime = 0.087;
    let w = Weights::patrush(Gait::Bound);
    let start = NeuronState {
        u_e: 0.3,
        u_f: 0.0,
        v_e: 0.1,
        v_f: 0.0,
    };
    let hind = NeuronState {
        u_e: 0.301,
        ..start
    };
    let mut net = MatsuokaNetwork::new([start, hind, start, hind]);
    let c = crossings(&mut net, &osc, &w, 0.0, 8.5);
    // Per LF cycle: when LH and RF cross, as a fraction of that cycle.
    let lag = |other: &[f64], t0: f64, t1: f64| {
        other
            .iter()
            .find(|&&t| t >= t0 && t < t1)
            .map(|t| (t - t0) / (t1 - t0))
    };
    let mut by_half_second = vec![0.0_f64; 16];
    for w2 in c[0].windows(2) {
        let (t0, t1) = (w2[0], w2[1]);
        let rf = c[2].iter().map(|t| (t - t0).abs()).fold(f64::MAX, f64::min) / (t1 - t0);
        assert!(rf < 0.02, "the fore pair stays in phase");
        if let Some(x) = lag(&c[1], t0, t1) {
            let k = ((t0 / 0.5) as usize).min(15);
            by_half_second[k] = by_half_second[k].max(phase_distance(x, 0.0));
        }
    }
    let fore_hind = by_half_second;
    eprintln!("fore–hind phase distance per half second: {fore_hind:.3?}");
    assert!(
        fore_hind[0] < 0.02 && fore_hind[1] < 0.05,
        "a pronk for the first second: {fore_hind:?}"
    );
    assert!(
        fore_hind[15] > 0.48,
        "a steady bound at the end: {fore_hind:?}"
    );
    let steady = fore_hind.iter().position(|&d| d > 0.45).unwrap();
    assert!(
        steady >= 3,
        "the transition takes more than a second (weak fore–hind weights): {fore_hind:?}"
    );
}

#[test]
fn tekken_table_networks_on_the_tekken_oscillator() {
    // Seed 003 Table 3 bound network oscillates open-loop, fore against hind.
    let osc = OscillatorParams {
        tau: 0.02,
        tau_prime: 0.6,
        beta: 3.0,
        w_fe: -2.0,
        max_substep: 0.0005,
    };
    let mut net = MatsuokaNetwork::new(random_state(&mut ChaCha8Rng::seed_from_u64(5)));
    let c = crossings(&mut net, &osc, &Weights::tekken_bound(), 20.0, 30.0);
    let (ph, _) = phases(&c);
    assert!(
        phase_distance(ph[1], 0.0) < 0.02,
        "fore pair in phase: {ph:?}"
    );
    assert!(
        phase_distance(ph[2], ph[0]) < 0.02,
        "hind pair in phase: {ph:?}"
    );
    assert!(
        phase_distance(ph[0], 0.0) > 0.4,
        "fore against hind: {ph:?}"
    );

    // Table 2's walking network sits exactly on the edge |w_fe| + |w_contra| = 1 + β: with Feed = 0 it
    // settles into a fixed posture, diagonal pairs together; it needs the tonic stretch response to oscillate.
    let osc = OscillatorParams { tau: 0.04, ..osc };
    let mut net = MatsuokaNetwork::new(random_state(&mut ChaCha8Rng::seed_from_u64(6)));
    let c = crossings(&mut net, &osc, &Weights::tekken_walking(), 20.0, 30.0);
    assert!(
        c.iter().all(|c| c.is_empty()),
        "Tekken's walking network is silent open-loop"
    );
    let y: Vec<f64> = net.legs.iter().map(|l| l.y()).collect();
    assert!(
        y[0] * y[3] > 0.0 && y[1] * y[2] > 0.0 && y[0] * y[1] < 0.0,
        "diagonal posture: {y:?}"
    );
}

/// Why Table 2's walking network is silent: each hind extensor takes |w_fe| + |w_contra| + |w_fore→hind| =
/// 2 + 2 + 0.57 of inhibition against 1 + β = 4. With a weaker contralateral weight (−1.4 still oscillates at τ'
/// 0.46, not at 0.6; −1.6 not at either) the same network oscillates by itself, and as a trot: LF against RF,
/// LF's inhibition puts LH against it, hence LH with RF (LH 0.02–0.04 cycle late, from the one-way fore → hind
/// weight). Its period is long (1.2 s at −1.0, 1.7 s at −1.4) against the plant's 0.28 s stride.
#[test]
fn tekken_walking_network_with_weaker_contralateral_inhibition_trots_open_loop() {
    for contra in [-1.0, -1.4] {
        let osc = OscillatorParams {
            tau: 0.04,
            tau_prime: 0.46,
            beta: 3.0,
            w_fe: -2.0,
            max_substep: 0.0005,
        };
        let w = Weights::girdle(contra, -0.57, 0.0, 0.0);
        let mut net = MatsuokaNetwork::new(random_state(&mut ChaCha8Rng::seed_from_u64(6)));
        let c = crossings(&mut net, &osc, &w, 20.0, 30.0);
        let (ph, _) = phases(&c);
        let trot = expected(Gait::Trot);
        for k in 0..3 {
            assert!(
                phase_distance(ph[k], trot[k]) < 0.05,
                "contralateral {contra}: trot, got {ph:?}"
            );
        }
    }
}
