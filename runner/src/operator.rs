//! The operator: a person who steers the robot by its turn command to keep it on its course, as seed 001's
//! outdoor walk was steered ("Tekken2 changed its walking speed and direction by receiving operational commands
//! from the radio controller", §4, Fig. 16). E17 runs with one, in both of its runs.
//!
//! ```toml
//! [operator]
//! heading_gain = 0.1    # turn command per rad of heading off the aim, rad/rad
//! lookahead = 1.0       # the aim: the point of the course this far ahead, m (1 m if not given)
//! ```
//!
//! The course is the line y = 0, walked along +x. At every communication point, in the upper level's stage of
//! [`ClosedLoop::step`](crate::ClosedLoop::step) and after the events due there, the operator looks at the trunk: its
//! heading ψ (its yaw from +x, left positive) and its distance y to the left of the course. It aims at the point of
//! the course `lookahead` ahead, the heading ψ* = −atan(y / lookahead), and commands
//! `turn = −heading_gain · (ψ − ψ*)`, within the controller's turn range. So a robot that has turned is turned back,
//! and one that has drifted aside is brought back onto the line. It reads the trunk's true pose, as a person
//! watching the robot does, not the robot's sensors: the operator is outside the neural system, and the reflexes a
//! row compares do not see it.
//!
//! A scenario with an operator sets the turn through it alone: neither its events nor its `[controller]` may give
//! one.

use serde::{Deserialize, Serialize};

use crate::metrics::wrapped;
use spinal_controller::{KeyError, TURN_LIMIT};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Operator {
    /// The turn command per rad of heading off the aim, rad/rad (> 0). On Tekken2's trot a turn command of
    /// 0.1 rad turns the trunk at about 0.3 rad/s, so a gain g brings the heading back with a time constant of about
    /// 1 / (3 g) s.
    pub heading_gain: f64,
    /// How far ahead on the course the operator aims, m (> 0; 1 m if not given): the shorter, the harder a sideways
    /// drift is steered back.
    #[serde(default = "one_metre")]
    pub lookahead: f64,
}

fn one_metre() -> f64 {
    1.0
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
        if !(self.lookahead.is_finite() && self.lookahead > 0.0) {
            return Err(KeyError::new(
                "lookahead",
                format!("must be > 0 m, got {}", self.lookahead),
            ));
        }
        Ok(())
    }

    /// The turn command for a trunk at heading `heading` (rad from +x, left positive, in (−π, π]) and `lateral` m to
    /// the left of the course.
    pub fn turn(&self, heading: f64, lateral: f64) -> f64 {
        let aim = -(lateral / self.lookahead).atan();
        (-self.heading_gain * wrapped(heading - aim)).clamp(-TURN_LIMIT, TURN_LIMIT)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn operator(heading_gain: f64) -> Operator {
        Operator {
            heading_gain,
            lookahead: 1.0,
        }
    }

    #[test]
    fn the_turn_opposes_the_heading_and_the_drift_within_the_controllers_range() {
        let o = operator(0.5);
        assert_eq!(o.turn(0.0, 0.0), 0.0);
        assert!(
            (o.turn(0.2, 0.0) + 0.1).abs() < 1e-12,
            "turned left: steer right"
        );
        assert!((o.turn(-0.2, 0.0) - 0.1).abs() < 1e-12);
        // 1 m left of the course the aim is 45° to the right: steer right, and not at all once heading there.
        assert!((o.turn(0.0, 1.0) + 0.5 * std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        assert!(o.turn(-std::f64::consts::FRAC_PI_4, 1.0).abs() < 1e-12);
        // A robot turned round is steered as hard as the controller takes, not past it, and the short way round.
        let firm = operator(1.0);
        assert_eq!(firm.turn(3.1, 0.0), -TURN_LIMIT);
        assert_eq!(firm.turn(-3.1, 0.0), TURN_LIMIT);
        assert!(
            firm.turn(-3.1, 0.5) > 0.0,
            "aim right of a robot facing back: turn left"
        );
    }

    #[test]
    fn an_operator_that_cannot_steer_is_refused_by_key() {
        for gain in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            let e = operator(gain).check().unwrap_err();
            assert_eq!(e.key, "heading_gain", "{e}");
            assert!(e.reason.contains("must be > 0"), "{e}");
        }
        for lookahead in [0.0, -1.0, f64::NAN] {
            let e = Operator {
                heading_gain: 0.1,
                lookahead,
            }
            .check()
            .unwrap_err();
            assert_eq!(e.key, "lookahead", "{e}");
        }
        assert!(operator(0.1).check().is_ok());
    }
}
