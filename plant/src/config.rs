//! The plant's settings: the internal step and its integrator, gravity, the joint-limit penalty, the switches for
//! energy checks, the foot switch's threshold and the sensor noise, each range-checked before anything runs.

use serde::{Deserialize, Serialize};

use crate::error::KeyError;

/// How the internal step advances the state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Semi-implicit Euler whose dampers (contacts and joints) act at the end of the step, linearized (see
    /// [`crate::dynamics::ImplicitDamping`]): the default, stable for the light feet's contact damping at any
    /// step the contact springs allow.
    ImplicitDamping,
    /// Velocities first, then positions with the new velocities, every force explicit: one dynamics evaluation per
    /// step; energy error O(h), bounded for conservative motion. Kept to show what the implicit dampers fix: a
    /// damper whose h·c/m exceeds 2 makes it diverge.
    SemiImplicitEuler,
    /// Classical fourth order: four evaluations per step, for accuracy checks (the contact slips moved on to each trial state).
    Rk4,
}

/// Standard deviations of the sensor noise (zero = exact sensors).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorNoise {
    pub joint_angle: f64,
    pub joint_rate: f64,
    pub gyro: f64,
    pub inclinometer: f64,
    pub foot_load: f64,
    pub seed: u64,
}

/// Gravity along −z, m/s²: the plant's default, and the one the MJCF and the Pinocchio dynamics contract use.
pub const STANDARD_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// Simulation settings of the plant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// Internal integration step, s. A communication step is split into equal internal steps no longer than this.
    pub internal_step: f64,
    pub integrator: Integrator,
    pub gravity: [f64; 3],
    /// Penalty spring and damper beyond a joint's mechanical limits, N m/rad and N m s/rad.
    pub joint_limit_stiffness: f64,
    pub joint_limit_damping: f64,
    /// Off only for energy checks: contact springs with the terrain.
    pub contacts: bool,
    /// Off only for energy checks: joint viscous damping, the gear trains' Coulomb friction and the joint-limit
    /// damper.
    pub joint_damping: bool,
    /// Normal force above which a foot switch closes, N.
    pub foot_switch_threshold: f64,
    pub noise: SensorNoise,
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            internal_step: 2.0e-4,
            integrator: Integrator::ImplicitDamping,
            gravity: STANDARD_GRAVITY,
            joint_limit_stiffness: 50.0,
            joint_limit_damping: 0.02,
            contacts: true,
            joint_damping: true,
            foot_switch_threshold: 0.2,
            noise: SensorNoise::default(),
        }
    }
}

impl PlantConfig {
    /// Every setting in its range, checked before anything runs; the key is the scenario file's (`plant.noise.gyro`).
    /// Out of range they do not fail loudly later: a negative σ flips the noise sample's sign, a NaN one makes
    /// every reading NaN, a negative limit stiffness pushes joints out past their limits, a negative foot-switch
    /// threshold closes the switch on any contact.
    pub fn check(&self) -> Result<(), KeyError> {
        let h = self.internal_step;
        if !(h > 0.0 && h <= 1e-2) {
            return Err(KeyError::new(
                "plant.internal_step",
                format!("must be in (0, 0.01] s, got {h}"),
            ));
        }
        if self.gravity.iter().any(|g| !g.is_finite()) {
            return Err(KeyError::new(
                "plant.gravity",
                format!("must be finite, got {:?}", self.gravity),
            ));
        }
        let n = &self.noise;
        for (key, v) in [
            ("plant.joint_limit_stiffness", self.joint_limit_stiffness),
            ("plant.joint_limit_damping", self.joint_limit_damping),
            ("plant.foot_switch_threshold", self.foot_switch_threshold),
            ("plant.noise.joint_angle", n.joint_angle),
            ("plant.noise.joint_rate", n.joint_rate),
            ("plant.noise.gyro", n.gyro),
            ("plant.noise.inclinometer", n.inclinometer),
            ("plant.noise.foot_load", n.foot_load),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(KeyError::new(
                    key,
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        Ok(())
    }
}
