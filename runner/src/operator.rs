//! The operator: a person who steers the robot by its turn command to keep it on its course, as seed 001's
//! outdoor walk was steered ("Tekken2 changed its walking speed and direction by receiving operational commands
//! from the radio controller", §4, Fig. 16). E17 runs with one, in both of its runs.
//!
//! ```toml
//! [operator]
//! heading_gain = 0.1    # turn command per rad of heading off the course, rad/rad
//! ```
//!
//! The course runs along +x. At every communication point, in the upper level's stage of
//! [`ClosedLoop::step`](crate::ClosedLoop::step) and after the events due there, the operator reads the trunk's
//! heading ψ (its yaw from +x, left positive) and commands `turn = −heading_gain · ψ`, within the controller's turn
//! range. It reads the true heading, as a person watching the robot does, not the robot's sensors: the operator is
//! outside the neural system, and the reflexes a row compares do not see it.
//!
//! A scenario with an operator sets the turn through it alone: none of its events may give a `turn`.

use serde::{Deserialize, Serialize};

use spinal_controller::{KeyError, TURN_LIMIT};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Operator {
    /// The turn command per rad of heading off the course, rad/rad (> 0). On Tekken2's trot a turn command of
    /// 0.1 rad turns the trunk at about 0.3 rad/s, so a gain g brings the heading back with a time constant of about
    /// 1 / (3 g) s.
    pub heading_gain: f64,
}

impl Operator {
    /// The key inside `operator` at fault and the reason.
    pub fn check(&self) -> Result<(), KeyError> {
        if !(self.heading_gain.is_finite() && self.heading_gain > 0.0) {
            return Err(KeyError::new(
                "heading_gain",
                format!(
                    "must be > 0 rad/rad (a scenario without an operator leaves [operator] out), got {}",
                    self.heading_gain
                ),
            ));
        }
        Ok(())
    }

    /// The turn command for a trunk heading `heading` (rad from +x, left positive, in (−π, π]).
    pub fn turn(&self, heading: f64) -> f64 {
        (-self.heading_gain * heading).clamp(-TURN_LIMIT, TURN_LIMIT)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_turn_opposes_the_heading_within_the_controllers_range() {
        let operator = Operator { heading_gain: 0.5 };
        assert_eq!(operator.turn(0.0), 0.0);
        assert!((operator.turn(0.2) + 0.1).abs() < 1e-12);
        assert!((operator.turn(-0.2) - 0.1).abs() < 1e-12);
        // A robot turned round is steered as hard as the controller takes, not past it.
        let firm = Operator { heading_gain: 1.0 };
        assert_eq!(firm.turn(3.1), -TURN_LIMIT);
        assert_eq!(firm.turn(-3.1), TURN_LIMIT);
    }

    #[test]
    fn a_gain_that_steers_nothing_is_refused_by_key() {
        for gain in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            let e = Operator { heading_gain: gain }.check().unwrap_err();
            assert_eq!(e.key, "heading_gain", "{e}");
            assert!(e.reason.contains("must be > 0"), "{e}");
        }
        assert!(Operator { heading_gain: 0.05 }.check().is_ok());
    }
}
