//! The one timing mechanism every discrete reflex shares (seed 000 Fig. 5): a stimulus above the threshold
//! triggers the reflex; it stays active for the active time; after that it cannot be triggered again until the
//! delay has also passed. Active time + delay is the non-responsive time, counted from the onset.

use serde::{Deserialize, Serialize};
use spinal_msgs::elapsed;
use spinal_params::{Key, KeyError};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReflexTiming {
    /// The reflex fires when the stimulus exceeds this.
    pub threshold: f64,
    /// How long the output lasts after the onset, s (0: only the period in which it fired).
    pub active_time: f64,
    /// Refractory time after the active time, s.
    pub delay: f64,
    /// Fire on the stimulus crossing the threshold rather than on its level, so a sustained stimulus (a foot that
    /// stays on the ground) triggers once.
    pub edge_triggered: bool,
}

impl ReflexTiming {
    pub fn validate(&self, key: &Key) -> Result<(), KeyError> {
        key.finite("threshold", self.threshold)?;
        key.non_negative("active_time", self.active_time)?;
        key.non_negative("delay", self.delay)
    }

    pub fn non_responsive_time(&self) -> f64 {
        self.active_time + self.delay
    }
}

/// The state of one reflex on one leg.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReflexTimer {
    pub onset: Option<f64>,
    pub active: bool,
    /// The stimulus has been at or below the threshold since the last onset (for edge triggering).
    armed: bool,
}

impl ReflexTimer {
    /// Feeds the stimulus at `time`; returns whether the reflex is active in this period.
    pub fn update(&mut self, t: &ReflexTiming, time: f64, stimulus: f64) -> bool {
        if let Some(onset) = self.onset
            && self.active
            && elapsed::reached(time - onset, t.active_time)
        {
            self.active = false;
        }
        let above = stimulus > t.threshold;
        let responsive = self
            .onset
            .is_none_or(|onset| elapsed::reached(time - onset, t.non_responsive_time()));
        if !self.active && responsive && above && (!t.edge_triggered || self.armed) {
            self.onset = Some(time);
            self.active = true;
            self.armed = false;
        }
        if !above {
            self.armed = true;
        }
        self.active
    }

    /// Ends the active time early (the condition that called for the reflex is gone); the delay still counts from
    /// the onset.
    pub fn release(&mut self) {
        self.active = false;
    }

    /// True in the period in which the reflex fired.
    pub fn fired_at(&self, time: f64) -> bool {
        self.active && self.onset == Some(time)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(t: &ReflexTiming, stimulus: impl Fn(f64) -> f64, until: f64) -> Vec<(f64, bool)> {
        let mut timer = ReflexTimer::default();
        let mut out = Vec::new();
        let mut k = 0;
        loop {
            let time = k as f64 * 0.001;
            if time > until {
                return out;
            }
            out.push((time, timer.update(t, time, stimulus(time))));
            k += 1;
        }
    }

    fn onsets(trace: &[(f64, bool)]) -> Vec<f64> {
        trace
            .windows(2)
            .filter(|w| !w[0].1 && w[1].1)
            .map(|w| w[1].0)
            .collect()
    }

    #[test]
    fn fires_above_threshold_only_for_its_active_time_and_not_within_its_delay() {
        let t = ReflexTiming {
            threshold: 0.5,
            active_time: 0.1,
            delay: 0.2,
            edge_triggered: false,
        };
        // Below (and at) the threshold: never.
        assert!(run(&t, |_| 0.5, 1.0).iter().all(|x| !x.1));
        // A short pulse above it at 0.1 s: active for exactly 0.1 s.
        let pulse = run(
            &t,
            |time| {
                if (0.1..0.12).contains(&time) {
                    0.8
                } else {
                    0.0
                }
            },
            1.0,
        );
        let active: Vec<f64> = pulse.iter().filter(|x| x.1).map(|x| x.0).collect();
        assert!((active[0] - 0.1).abs() < 1e-9);
        assert!(
            (active.last().unwrap() - 0.199).abs() < 1e-9,
            "{:?}",
            active.last()
        );
        // A second pulse inside the non-responsive time (0.3 s after the onset) is ignored, one after it is not.
        let two = run(
            &t,
            |time| {
                if (0.1..0.12).contains(&time) || (0.35..0.37).contains(&time) {
                    1.0
                } else {
                    0.0
                }
            },
            1.0,
        );
        assert_eq!(onsets(&two).len(), 1);
        let late = run(
            &t,
            |time| {
                if (0.1..0.12).contains(&time) || (0.41..0.43).contains(&time) {
                    1.0
                } else {
                    0.0
                }
            },
            1.0,
        );
        let o = onsets(&late);
        assert_eq!(o.len(), 2);
        assert!((o[1] - 0.41).abs() < 1e-9);
        // A sustained stimulus re-fires every non-responsive time when level-triggered…
        let sustained = run(&t, |time| if time >= 0.2 { 1.0 } else { 0.0 }, 1.0);
        // 0.2, 0.5, 0.8, each in the period the non-responsive time ends in, not one later because round-off puts
        // the time stamp k·h − onset just short of it (0.5 − 0.2 < 0.1 + 0.2 in floating point).
        let refires = onsets(&sustained);
        assert_eq!(refires.len(), 3, "{refires:?}");
        for (got, want) in refires.iter().zip([0.2, 0.5, 0.8]) {
            assert!((got - want).abs() < 1e-9, "{refires:?}");
        }
        // …and once when edge-triggered.
        let edge = ReflexTiming {
            edge_triggered: true,
            ..t
        };
        assert_eq!(
            onsets(&run(&edge, |time| if time >= 0.1 { 1.0 } else { 0.0 }, 1.0)).len(),
            1
        );
    }

    #[test]
    fn release_ends_the_active_time_but_keeps_the_delay() {
        let t = ReflexTiming {
            threshold: 0.0,
            active_time: 1.0,
            delay: 0.5,
            edge_triggered: false,
        };
        let mut timer = ReflexTimer::default();
        assert!(timer.update(&t, 0.0, 1.0));
        timer.release();
        assert!(
            !timer.update(&t, 0.1, 1.0),
            "released and within the non-responsive time"
        );
        assert!(timer.update(&t, 1.5, 1.0));
    }
}
