//! The upper level's command schedule: a scenario's timed `[[event]]`s, applied by [`ClosedLoop::step`] at
//! communication points, never between them, so that a run with events stays as deterministic as one without.
//!
//! ```toml
//! [[event]]
//! at = 2.0
//! speed = -0.8                                      # θ_stance, G5 or the ω factor, by preset
//! [[event]]
//! at = 3.0
//! load = { mass = 0.5, position = [0.1, 0.0, 0.03] } # kg, trunk frame, m; stays on
//! [[event]]
//! at = 4.0
//! load = { link = "body_hind", mass = 0.3, position = [-0.12, 0.0, 0.02] } # on a link of the robot, its frame
//! push = { force = [0.0, 20.0, 0.0], duration = 0.1 } # N, world frame, on the trunk's centre of mass
//! switch = { key = "reflex.stretch_reflex.enabled", value = false }
//! ```
//!
//! An event at `at` acts from the first communication point t_k ≥ `at` on: its upper-level inputs and switched
//! parameters are what the controller uses at t_k, its load and push what the plant carries over [t_k, t_k + h].
//! A push lasts the control periods that cover `duration` (at least one); a later push replaces a running one.
//!
//! A scenario's `late_commands` ([`LateCommands`]) belongs here too: which periods' commands miss their deadline,
//! the in-process model of the real-time deployment's jitter.
//!
//! [`ClosedLoop::step`]: crate::ClosedLoop::step

use serde::{Deserialize, Serialize};

use crate::overrides::{self, Override};
use spinal_controller::{Controller, ControllerParams, KeyError};
use spinal_msgs::{Commands, Sensors, UpperLevel};
use spinal_plant::{Load, Plant};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    /// When, s.
    pub at: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u0: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load: Option<Load>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub push: Option<Push>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switch: Option<Switch>,
}

/// An external force on the trunk's centre of mass, world frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Push {
    /// N.
    pub force: [f64; 3],
    /// s.
    pub duration: f64,
}

/// One controller parameter changed by its dotted key (a reflex switched off, a gain changed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Switch {
    pub key: String,
    pub value: serde_json::Value,
}

/// The control period index of the first communication point at or after `t`.
pub fn period_index(t: f64, period: f64) -> u64 {
    spinal_msgs::elapsed::steps_to_cover(t, period)
}

impl Event {
    /// Checks the event against the run it is in: the duration and the controller parameters in force (with the
    /// earlier switches applied, which this returns updated).
    /// The error's key is inside the event (`push.duration`), `-` for the event as a whole.
    pub fn check(&self, duration: f64, params: &mut ControllerParams) -> Result<(), KeyError> {
        let bad = |key: &str, reason: String| Err(KeyError::new(key, reason));
        if !(self.at.is_finite() && self.at >= 0.0 && self.at < duration) {
            return bad(
                "at",
                format!("must be in [0, duration = {duration}) s, got {}", self.at),
            );
        }
        if self.u0.is_none()
            && self.speed.is_none()
            && self.turn.is_none()
            && self.load.is_none()
            && self.push.is_none()
            && self.switch.is_none()
        {
            return bad(
                "-",
                "does nothing: give u0, speed, turn, load, push or switch".into(),
            );
        }
        // The upper-level inputs obey the controller's own ranges for them.
        let mut upper = params.clone();
        upper.upper.u0 = self.u0.unwrap_or(upper.upper.u0);
        upper.upper.speed = self.speed.unwrap_or(upper.upper.speed);
        upper.upper.turn = self.turn.unwrap_or(upper.upper.turn);
        if let Err(e) = upper.validate() {
            return bad(e.key.trim_start_matches("upper."), e.reason);
        }
        // The link is the robot's business, checked when the closed loop is built.
        if let Some(load) = &self.load {
            load.check()?;
        }
        if let Some(push) = &self.push {
            if push.force.iter().any(|f| !f.is_finite()) {
                return bad("push.force", "must be finite".into());
            }
            if !(push.duration.is_finite() && push.duration > 0.0) {
                return bad(
                    "push.duration",
                    format!("must be > 0 s, got {}", push.duration),
                );
            }
        }
        if let Some(switch) = &self.switch {
            if switch.key.starts_with("upper.") {
                return bad(
                    "switch.key",
                    "the upper-level inputs change with the event's u0, speed and turn".into(),
                );
            }
            *params = overrides::apply(params, &[switch.as_override()])
                .map_err(|e| KeyError::new("switch.key", e.to_string()))?;
        }
        Ok(())
    }
}

impl Switch {
    fn as_override(&self) -> Override {
        Override {
            key: self.key.clone(),
            value: self.value.clone(),
        }
    }
}

/// The events of a run as it goes: which are due, which push is on. The plant's half (loads, pushes) and the
/// controller's half (upper-level inputs, switched parameters) keep separate cursors, so a deployment that runs the
/// two apart (a plant FMU or node, controller nodes) applies each half where it runs, at the same periods.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Schedule {
    /// (first period, event), in time order (file order among equal times).
    events: Vec<(u64, Event)>,
    /// The first event whose plant half is not applied yet.
    next_for_plant: usize,
    /// The first event whose controller half is not applied yet.
    next_for_controller: usize,
    /// The period index at which the running push ends.
    push_ends: Option<u64>,
}

impl Schedule {
    pub fn new(events: &[Event], period: f64) -> Schedule {
        let mut events: Vec<(u64, Event)> = events
            .iter()
            .map(|e| (period_index(e.at, period), e.clone()))
            .collect();
        events.sort_by_key(|(k, _)| *k);
        Schedule {
            events,
            ..Schedule::default()
        }
    }

    /// Applies what is due at communication point `k` (t_k = k h) to both; called once per period, before
    /// anything reads t_k.
    pub fn apply_due(
        &mut self,
        k: u64,
        period: f64,
        plant: &mut Plant,
        controller: &mut Controller,
    ) -> Result<(), String> {
        self.apply_to_plant(k, period, plant)?;
        self.apply_to_controller(k, controller)
    }

    /// The plant's half of what is due at `k`: a push ends or starts, a load is fixed to the trunk.
    pub fn apply_to_plant(&mut self, k: u64, period: f64, plant: &mut Plant) -> Result<(), String> {
        if self.push_ends.is_some_and(|end| k >= end) {
            plant
                .hold_trunk_force([0.0; 3])
                .map_err(|e| e.to_string())?;
            self.push_ends = None;
        }
        while let Some((_, event)) = due(&self.events, self.next_for_plant, k) {
            if let Some(load) = &event.load {
                plant
                    .add_load(load.clone())
                    .map_err(|e| failed(event, "load", &e))?;
            }
            if let Some(push) = &event.push {
                plant
                    .hold_trunk_force(push.force)
                    .map_err(|e| failed(event, "push", &e))?;
                // As many periods as cover the push, the rule every event time follows (`period_index`).
                let periods = period_index(push.duration, period).max(1);
                self.push_ends = Some(k + periods);
            }
            self.next_for_plant += 1;
        }
        Ok(())
    }

    /// The controller's half of what is due at `k`: the upper-level inputs and the switched parameters.
    pub fn apply_to_controller(
        &mut self,
        k: u64,
        controller: &mut Controller,
    ) -> Result<(), String> {
        while let Some((_, event)) = due(&self.events, self.next_for_controller, k) {
            if event.u0.is_some() || event.speed.is_some() || event.turn.is_some() {
                let now = controller.upper_level();
                controller.set_upper_level(UpperLevel {
                    u0: event.u0.unwrap_or(now.u0),
                    speed: event.speed.unwrap_or(now.speed),
                    turn: event.turn.unwrap_or(now.turn),
                });
            }
            if let Some(switch) = &event.switch {
                let params = overrides::apply(controller.params(), &[switch.as_override()])
                    .map_err(|e| failed(event, "switch", &e))?;
                controller
                    .set_params(params)
                    .map_err(|e| failed(event, "switch", &e))?;
            }
            self.next_for_controller += 1;
        }
        Ok(())
    }

    /// The controller's half of the events, for a deployment whose controller the plant's side cannot reach
    /// (a plant FMU: the importer drives the controller's inputs and parameters).
    pub fn controller_events(&self) -> impl Iterator<Item = &Event> {
        self.events.iter().map(|(_, e)| e).filter(|e| {
            e.u0.is_some() || e.speed.is_some() || e.turn.is_some() || e.switch.is_some()
        })
    }
}

/// The event at `next` if it is due at `k`.
fn due(events: &[(u64, Event)], next: usize, k: u64) -> Option<&(u64, Event)> {
    events.get(next).filter(|(at, _)| *at <= k)
}

fn failed(event: &Event, what: &str, e: &dyn std::fmt::Display) -> String {
    format!("event at {} s: {what}: {e}", event.at)
}

/// Commands that miss their period's deadline, as the real-time deployment meets them (`spinal launch --mode
/// realtime`): the plant takes commands until each period's deadline and otherwise holds the newest older ones.
/// Under this model the in-process loop does the same in a deterministic pseudo-random set of periods, so a run or a
/// search sees that jitter:
///
/// ```toml
/// late_commands = { fraction = 0.45, periods = 1, seed = 7 }
/// ```
///
/// In a late period k the plant holds `Commands_{k−periods}` over [t_k, t_k + h] instead of `Commands_k`, their servo
/// laws evaluated on `Sensors_k` ([`Commands::evaluated_on`]: the plant's servo loop closed on the fresh sensors, as
/// the real-time plant node does), not their torques on `Sensors_{k−periods}`; the controller still computes
/// `Commands_k` from `Sensors_k` (its state goes on as in the deployment, where the late commands arrive after the
/// deadline) and the period's record keeps them. Each period is late with probability
/// `fraction`, independently (a hash of `seed` and k); the first `periods` periods are never late, there being nothing
/// older to hold. Absent (the default), or at fraction 0, every period holds its own commands.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LateCommands {
    /// The share of periods whose commands are late, in [0, 1].
    pub fraction: f64,
    /// How many periods old the commands held in a late period are (≥ 1).
    #[serde(default = "one_period")]
    pub periods: u32,
    /// Draws the late periods.
    #[serde(default)]
    pub seed: u64,
}

fn one_period() -> u32 {
    1
}

impl LateCommands {
    /// The key inside `late_commands` at fault and the reason.
    pub fn check(&self) -> Result<(), KeyError> {
        if !(0.0..=1.0).contains(&self.fraction) {
            return Err(KeyError::new(
                "fraction",
                format!("must be in [0, 1], got {}", self.fraction),
            ));
        }
        if self.periods == 0 {
            return Err(KeyError::new("periods", "must be ≥ 1"));
        }
        Ok(())
    }

    /// Whether period k's commands miss their deadline.
    pub fn late(&self, k: u64) -> bool {
        if k < u64::from(self.periods) || self.fraction <= 0.0 {
            return false;
        }
        // A uniform draw in [0, 1) per period, the same on every run.
        let z = crate::scenario::mix(self.seed, k.wrapping_mul(0xD1B5_4A32_D192_ED03));
        ((z >> 11) as f64 / (1u64 << 53) as f64) < self.fraction
    }
}

/// The plant's side of [`LateCommands`] as a run goes: the last `periods` commands, and which one to hold.
#[derive(Clone, Debug)]
pub struct CommandDelay {
    model: LateCommands,
    /// `Commands_{k−periods}` … `Commands_{k−1}`, oldest first.
    past: std::collections::VecDeque<Commands>,
}

impl CommandDelay {
    pub fn new(model: LateCommands) -> CommandDelay {
        CommandDelay {
            model,
            past: std::collections::VecDeque::with_capacity(model.periods as usize + 1),
        }
    }

    /// What the plant holds over period k, given the controller's `Commands_k` and the `Sensors_k` they answer.
    pub fn held(&mut self, k: u64, commands: &Commands, sensors: &Sensors) -> Commands {
        self.past.push_back(*commands);
        let kept = self.model.periods as usize + 1;
        if self.past.len() > kept {
            self.past.pop_front();
        }
        if self.model.late(k) && self.past.len() == kept {
            self.past[0].evaluated_on(sensors)
        } else {
            *commands
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A push of 2.4 ms at 1 ms periods is held for the 3 periods that cover it, as an event at 2.4 ms is due at
    /// the third: one rule for every time the schedule counts in periods.
    #[test]
    fn a_push_is_held_for_the_periods_that_cover_its_duration() {
        let robot = spinal_plant::robot::Robot::builtin("tekken2").unwrap();
        let mut plant =
            Plant::new(robot, Default::default(), Default::default()).expect("the default plant");
        let push = Event {
            at: 0.0,
            u0: None,
            speed: None,
            turn: None,
            load: None,
            push: Some(Push {
                force: [0.0, 20.0, 0.0],
                duration: 0.0024,
            }),
            switch: None,
        };
        let mut schedule = Schedule::new(&[push], 1e-3);
        let held: Vec<bool> = (0..5)
            .map(|k| {
                schedule.apply_to_plant(k, 1e-3, &mut plant).unwrap();
                plant.trunk_force() != [0.0; 3]
            })
            .collect();
        assert_eq!(held, [true, true, true, false, false]);
        assert_eq!(period_index(0.0024, 1e-3), 3);
    }

    #[test]
    fn late_periods_are_a_seeded_fraction() {
        let model = |fraction, seed| LateCommands {
            fraction,
            periods: 1,
            seed,
        };
        let count = |m: LateCommands| (0..100_000).filter(|&k| m.late(k)).count();
        assert_eq!(count(model(0.0, 7)), 0);
        assert_eq!(count(model(1.0, 7)), 99_999, "all but period 0");
        let share = count(model(0.45, 7)) as f64 / 1e5;
        assert!((share - 0.45).abs() < 0.01, "{share}");
        let a: Vec<bool> = (0..64).map(|k| model(0.5, 7).late(k)).collect();
        let b: Vec<bool> = (0..64).map(|k| model(0.5, 8).late(k)).collect();
        assert_ne!(a, b, "the seed re-draws the late periods");
        assert!(model(1.5, 7).check().is_err());
        assert!(
            LateCommands {
                periods: 0,
                ..model(0.5, 7)
            }
            .check()
            .is_err()
        );
    }

    /// Period k's commands are a knee spring toward k (K = 1, feedforward k/100) evaluated at the knee angle
    /// −k; a late period holds the law of k − periods evaluated at its own −k: the knee's torque is
    /// (k − periods) + k + (k − periods)/100, where replaying the old torque would give 2 (k − periods) + ….
    #[test]
    fn a_late_period_holds_the_laws_of_periods_before_on_its_own_sensors() {
        let sensors = |k: u64| {
            let mut s = Sensors::default();
            s.legs[0].knee.angle = -(k as f64);
            s
        };
        let numbered = |k: u64| {
            let law = spinal_msgs::ServoLaw {
                feedforward: k as f64 / 100.0,
                target: k as f64,
                stiffness: 1.0,
                damping: 0.0,
                limit: 100.0,
            };
            let mut c = Commands::default();
            c.legs[0].set(spinal_msgs::LegJoint::Knee, law, &sensors(k).legs[0].knee);
            c
        };
        for periods in [1, 3] {
            let mut delay = CommandDelay::new(LateCommands {
                fraction: 1.0,
                periods,
                seed: 0,
            });
            let held: Vec<f64> = (0..8)
                .map(|k| delay.held(k, &numbered(k), &sensors(k)).legs[0].knee)
                .collect();
            let want: Vec<f64> = (0..8u64)
                .map(|k| {
                    let from = if k < u64::from(periods) {
                        k
                    } else {
                        k - u64::from(periods)
                    };
                    let (from, k) = (from as f64, k as f64);
                    from + k + from / 100.0
                })
                .collect();
            for (got, want) in held.iter().zip(&want) {
                assert!(
                    (got - want).abs() < 1e-12,
                    "{periods} periods late: {held:?} vs {want:?}"
                );
            }
        }
    }
}
