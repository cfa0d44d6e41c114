//! Matsuoka's analytic results for the two-neuron oscillator, and measurement of cycles from a trace.
//!
//! With a = −w_fe (mutual inhibition), b = β, τ, T = τ' and a constant tonic input, the pair oscillates iff
//! 1 + τ/T < a < 1 + b (Matsuoka 1985): below the lower bound the symmetric equilibrium is stable, above the upper
//! one a state with one neuron on and the other silent is. The describing-function estimate of the angular
//! frequency (Matsuoka 2011) is ω = (1/T)·√(((τ + T)·b − τ·a) / (τ·a)).

/// The range of mutual inhibition a = −w_fe in which the pair oscillates: (1 + τ/τ', 1 + β).
pub fn oscillation_bounds(tau: f64, tau_prime: f64, beta: f64) -> (f64, f64) {
    (1.0 + tau / tau_prime, 1.0 + beta)
}

/// Matsuoka's estimate of the free period of one oscillator, s; `None` outside the oscillating range.
pub fn estimated_period(tau: f64, tau_prime: f64, beta: f64, w_fe: f64) -> Option<f64> {
    let a = -w_fe;
    let (lo, hi) = oscillation_bounds(tau, tau_prime, beta);
    if !(a > lo && a < hi) {
        return None;
    }
    let omega2 = ((tau + tau_prime) * beta - tau * a) / (tau * a);
    (omega2 > 0.0).then(|| 2.0 * std::f64::consts::PI * tau_prime / omega2.sqrt())
}

/// Times at which `y` crosses zero upwards (extensor → flexor, i.e. stance → swing), linearly interpolated.
pub fn upward_crossings(samples: &[(f64, f64)]) -> Vec<f64> {
    samples
        .windows(2)
        .filter_map(|w| {
            let ((t0, y0), (t1, y1)) = (w[0], w[1]);
            (y0 <= 0.0 && y1 > 0.0).then(|| t0 + (t1 - t0) * (-y0) / (y1 - y0))
        })
        .collect()
}

/// Mean spacing of the last `n` crossings.
pub fn mean_period(crossings: &[f64], n: usize) -> Option<f64> {
    if crossings.len() < n + 1 || n == 0 {
        return None;
    }
    let tail = &crossings[crossings.len() - n - 1..];
    Some((tail[n] - tail[0]) / n as f64)
}

/// When, as a share of `reference`'s cycle, `other`'s events come after `reference`'s, in [0, 1): the circular mean
/// over every cycle of `reference` (from one of its events to the next) of the first event of `other` in that
/// cycle. One cycle alone would let a single late or skipped event decide. Each cycle is measured by its own
/// length, not by a mean period: a leg that lands a few milliseconds before the reference (a trot's diagonal
/// partner) lands at the end of the reference's cycle, and a mean period a little shorter than that cycle would
/// miss it. The events are times in order: a CPG's crossings, or a foot's touchdowns; the caller picks the window
/// (a settled tail, a metric's interval).
pub fn relative_phase(reference: &[f64], other: &[f64]) -> Option<f64> {
    phase_lock(reference, other).map(|lock| lock.phase)
}

/// The relative phase of [`relative_phase`] and how consistently the events keep it.
pub fn phase_lock(reference: &[f64], other: &[f64]) -> Option<CircularMean> {
    circular_mean_resultant(
        reference
            .windows(2)
            .filter_map(|cycle| phase_in_cycle(cycle[0], cycle[1], other)),
    )
}

/// The first of `events` in the cycle [start, end), as a share of the cycle after its start.
pub fn phase_in_cycle(start: f64, end: f64, events: &[f64]) -> Option<f64> {
    events
        .iter()
        .find(|&&e| e >= start && e < end)
        .map(|&e| (e - start) / (end - start))
}

/// The mean of phases on the unit circle, cycles in [0, 1); `None` for none.
pub fn circular_mean(phases: impl IntoIterator<Item = f64>) -> Option<f64> {
    circular_mean_resultant(phases).map(|m| m.phase)
}

/// A circular mean and the length of the mean resultant vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CircularMean {
    /// The mean phase, cycles in [0, 1).
    pub phase: f64,
    /// The mean resultant length R in [0, 1]: 1 when every phase is the same, near 0 when they spread evenly around
    /// the circle, where the mean phase says nothing. For phases scattered normally by σ cycles, R = exp(−2π²σ²).
    pub coherence: f64,
}

/// The circular mean of phases (cycles) with its coherence; `None` for none.
pub fn circular_mean_resultant(phases: impl IntoIterator<Item = f64>) -> Option<CircularMean> {
    let (mut sin, mut cos, mut n) = (0.0, 0.0, 0usize);
    for p in phases {
        let angle = std::f64::consts::TAU * p;
        sin += angle.sin();
        cos += angle.cos();
        n += 1;
    }
    (n > 0).then(|| CircularMean {
        phase: (sin.atan2(cos) / std::f64::consts::TAU).rem_euclid(1.0),
        coherence: (sin.hypot(cos) / n as f64).min(1.0),
    })
}

/// Shortest distance between two phases on the unit circle, in cycles (0..0.5).
pub fn phase_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(1.0);
    d.min(1.0 - d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coherence_is_one_for_equal_phases_and_near_zero_for_phases_spread_around_the_cycle() {
        let same = circular_mean_resultant([0.25; 5]).unwrap();
        assert!((same.phase - 0.25).abs() < 1e-12 && (same.coherence - 1.0).abs() < 1e-12);
        let spread = circular_mean_resultant([0.0, 0.25, 0.5, 0.75]).unwrap();
        assert!(spread.coherence < 1e-12, "{spread:?}");
        // Across the wrap: 0.95 and 0.05 average to 0, with the coherence of two phases 36° apart.
        let wrap = circular_mean_resultant([0.95, 0.05]).unwrap();
        assert!(phase_distance(wrap.phase, 0.0) < 1e-12);
        assert!((wrap.coherence - (0.05 * std::f64::consts::TAU).cos()).abs() < 1e-12);
        assert_eq!(circular_mean_resultant(std::iter::empty()), None);
    }

    #[test]
    fn a_phase_lock_reads_the_first_event_in_each_reference_cycle() {
        // `other` lands 0.3 of the cycle after every reference event but one, which it skips.
        let reference = [0.0, 1.0, 2.0, 3.0, 4.0];
        let other = [0.3, 1.3, 3.3];
        let lock = phase_lock(&reference, &other).unwrap();
        assert!((lock.phase - 0.3).abs() < 1e-12 && (lock.coherence - 1.0).abs() < 1e-12);
        assert_eq!(relative_phase(&reference, &other), Some(lock.phase));
        // A partner landing 5 ms before each reference event, on cycles of 0.272–0.276 s: every one of its events
        // is the end of a reference cycle, phase 0.98, whatever the cycles' spread (the mean of four legs' periods,
        // 0.264 s, would have missed them all).
        let reference = [0.0, 0.273, 0.545, 0.821, 1.093];
        let partner: Vec<f64> = reference.iter().map(|t| t - 0.005).collect();
        let lock = phase_lock(&reference, &partner).unwrap();
        assert!(
            phase_distance(lock.phase, 0.0) < 0.02 && lock.coherence > 0.999,
            "{lock:?}"
        );
    }
}
