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
//! push = { force = [0.0, 20.0, 0.0], duration = 0.1 } # N, world frame, on the trunk's centre of mass
//! switch = { key = "reflex.stretch_reflex.enabled", value = false }
//! ```
//!
//! An event at `at` acts from the first communication point t_k ≥ `at` on: its upper-level inputs and switched
//! parameters are what the controller uses at t_k, its load and push what the plant carries over [t_k, t_k + h].
//! A push lasts `duration` rounded to whole control periods (at least one); a later push replaces a running one.
//!
//! [`ClosedLoop::step`]: crate::ClosedLoop::step

use serde::{Deserialize, Serialize};

use crate::overrides::{self, Override};
use spinal_controller::{Controller, ControllerParams};
use spinal_msgs::UpperLevel;
use spinal_plant::Plant;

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

/// A mass fixed to the trunk.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Load {
    /// kg.
    pub mass: f64,
    /// In the trunk frame, m.
    pub position: [f64; 3],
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

/// An event's fault: the key inside the event (`push.duration`) and the reason.
pub type EventError = (String, String);

/// The control period index of the first communication point at or after `t`.
pub fn period_index(t: f64, period: f64) -> u64 {
    // Within a part in 10⁹ of a boundary counts as on it: `at = 0.3` with h = 0.001 is period 300, not 301.
    (t / period - 1e-9).ceil().max(0.0) as u64
}

impl Event {
    /// Checks the event against the run it is in: the duration and the controller parameters in force (with the
    /// earlier switches applied, which this returns updated).
    pub fn check(&self, duration: f64, params: &mut ControllerParams) -> Result<(), EventError> {
        let bad = |key: &str, reason: String| Err((key.to_string(), reason));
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
            return bad(e.key.trim_start_matches("upper."), e.message);
        }
        if let Some(load) = &self.load {
            if !(load.mass.is_finite() && load.mass > 0.0) {
                return bad("load.mass", format!("must be > 0 kg, got {}", load.mass));
            }
            if load.position.iter().any(|p| !p.is_finite()) {
                return bad("load.position", "must be finite".into());
            }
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
                .map_err(|e| ("switch.key".to_string(), e.to_string()))?;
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
                    .add_trunk_load(load.mass, load.position)
                    .map_err(|e| failed(event, "load", &e))?;
            }
            if let Some(push) = &event.push {
                plant
                    .hold_trunk_force(push.force)
                    .map_err(|e| failed(event, "push", &e))?;
                let periods = ((push.duration / period).round() as u64).max(1);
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
