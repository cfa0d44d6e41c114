//! tekken2-trot's network on its own (Feed = 0, tonic drive u0): seed 001 §5 (footnote 12) walks Tekken2 with the
//! responses off, "the CPG acts simply as a clock", so the paper's trot network oscillates by itself; ours does so
//! only with its weights scaled far down (components/NOTEBOOK.md, "Why tekken2-trot needs the roll response on flat
//! ground"). When a preset adopts a network that clocks by itself, a test that it trots open-loop belongs here.

use spinal_controller::{CpgParams, preset};
use spinal_cpg::analysis::{mean_period, phase_distance, relative_phase, upward_crossings};
use spinal_cpg::{LegDrive, MatsuokaNetwork, Weights};

/// Runs the network open-loop from the preset's initial state for 10 s and returns the period and the phases of
/// LH, RF, RH after LF (cycles) over the last 5 s, or `None` if it settles into a fixed posture.
fn open_loop(cpg: &CpgParams, weights: &Weights, u0: f64) -> Option<(f64, [f64; 3])> {
    let osc = cpg.oscillator;
    let drive = [LegDrive::tonic(u0); 4];
    let mut net = MatsuokaNetwork::new(cpg.initial);
    let mut samples = vec![Vec::new(); 4];
    while net.time < 10.0 {
        net.advance(&osc, osc.time_constants(), weights, &drive, 0.001);
        if net.time >= 5.0 {
            for (i, s) in samples.iter_mut().enumerate() {
                s.push((net.time, net.legs[i].y()));
            }
        }
    }
    let c: Vec<Vec<f64>> = samples.iter().map(|s| upward_crossings(s)).collect();
    let period = mean_period(&c[0], 5)?;
    let mut ph = [0.0; 3];
    for (p, other) in ph.iter_mut().zip(&c[1..]) {
        *p = relative_phase(&c[0], other)?;
    }
    Some((period, ph))
}

fn is_trot(ph: [f64; 3]) -> bool {
    ph.iter()
        .zip([0.5, 0.5, 0.0])
        .all(|(p, want)| phase_distance(*p, want) < 0.05)
}

#[test]
fn the_trot_structure_oscillates_open_loop_only_far_below_the_two_neuron_bound() {
    // Matsuoka's 1 + β bounds one pair's mutual inhibition; in the four-leg trot the inter-leg weights silence the
    // network long before that: at 0.3 × tekken2-trot's weights (fore extensor inhibited by 2 + 0.8, excited by
    // 0.16, against 1 + β = 4) it still trots, at 0.35 × it holds the diagonal posture.
    // Pinned to tekken2-trot's tuned network and oscillator of the finding, so that a new preset leaves it be.
    let p = preset("tekken2-trot").unwrap();
    let mut cpg = p.cpg.expect("tekken2-trot has a CPG");
    cpg.oscillator.tau = 0.04;
    cpg.oscillator.tau_prime = 0.3415;
    let trot = Weights::girdle(-2.0, -0.57, -0.6726, 0.5491);
    let scaled = |k: f64| Weights(trot.0.map(|row| row.map(|w| k * w)));
    for k in [0.1, 0.2, 0.3] {
        let (period, ph) = open_loop(&cpg, &scaled(k), p.upper.u0)
            .unwrap_or_else(|| panic!("× {k}: silent open-loop"));
        assert!(
            is_trot(ph),
            "× {k}: not a trot {ph:?} (period {period:.3} s)"
        );
    }
    for k in [0.35, 0.5, 1.0] {
        assert!(
            open_loop(&cpg, &scaled(k), p.upper.u0).is_none(),
            "× {k} oscillates open-loop"
        );
    }
}
