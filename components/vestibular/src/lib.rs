//! The vestibular layer: body pitch and roll from the rate gyros fused with the inclinometers, and the
//! cerebellum's non-responsive area for the vestibulospinal reflex (seed 002 §4.3.3).
//!
//! The gyros are integrated through the Euler-angle kinematics (fast, but they drift with any bias); the
//! inclinometers are absolute but noisy and disturbed by accelerations. A complementary filter with crossover time
//! `crossover` takes the gyros above 1/crossover and the inclinometers below it, and a slow integral term learns
//! the gyro bias so that the estimate does not drift even with a biased gyro.

use serde::{Deserialize, Serialize};
use spinal_msgs::{Attitude, Sensors, elapsed};
use spinal_params::{Key, KeyError};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttitudeFilter {
    /// Crossover time constant between gyro and inclinometer, s.
    pub crossover: f64,
    /// Time constant of the gyro bias estimate, s (0 disables it).
    pub bias_time: f64,
}

/// Vestibulospinal reflex coordination: engaged when |pitch| exceeds `threshold` for longer than
/// `min_duration`, released as soon as |pitch| falls below `release_threshold`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VestibulospinalCoordination {
    pub enabled: bool,
    pub threshold: f64,
    pub min_duration: f64,
    pub release_threshold: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VestibularParams {
    pub filter: AttitudeFilter,
    pub coordination: VestibulospinalCoordination,
}

impl VestibularParams {
    pub fn validate(&self, key: &Key) -> Result<(), KeyError> {
        let k = key.child("filter");
        k.positive("crossover", self.filter.crossover)?;
        k.non_negative("bias_time", self.filter.bias_time)?;
        let k = key.child("coordination");
        k.non_negative("threshold", self.coordination.threshold)?;
        k.non_negative("min_duration", self.coordination.min_duration)?;
        k.non_negative("release_threshold", self.coordination.release_threshold)?;
        k.require(
            "release_threshold",
            self.coordination.release_threshold <= self.coordination.threshold,
            format!(
                "must be <= threshold = {}, got {}",
                self.coordination.threshold, self.coordination.release_threshold
            ),
        )
    }
}

/// The vestibular estimate's memory, serializable by value.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vestibular {
    pub initialized: bool,
    pub pitch: f64,
    pub roll: f64,
    /// Estimated gyro bias (x, y, z), rad/s.
    pub gyro_bias: [f64; 3],
    /// Time the pitch has been beyond the threshold, s.
    pub beyond_threshold_for: f64,
    pub vestibulospinal_active: bool,
    pub latest: Attitude,
}

impl Vestibular {
    /// Computes `Attitude_k` from `Sensors_k`; `dt` is the time since the previous call.
    pub fn step(&mut self, p: &VestibularParams, s: &Sensors, dt: f64) -> Attitude {
        let incl = s.inclinometer;
        if !self.initialized {
            // Start from the inclinometers instead of from level, so there is no start-up transient.
            self.pitch = incl.pitch;
            self.roll = incl.roll;
            self.initialized = true;
        }
        let g: [f64; 3] = std::array::from_fn(|i| s.gyro[i] - self.gyro_bias[i]);
        // Euler ZYX rates with roll φ about +x and the aerospace pitch about +y (nose down), which is −pitch here.
        let (phi, theta) = (self.roll, -self.pitch);
        let (sp, cp) = phi.sin_cos();
        let roll_rate = g[0] + (g[1] * sp + g[2] * cp) * theta.tan();
        let pitch_rate = -(g[1] * cp - g[2] * sp);
        if dt > 0.0 {
            let k = (dt / p.filter.crossover).min(1.0);
            let pitch_pred = self.pitch + dt * pitch_rate;
            let roll_pred = self.roll + dt * roll_rate;
            let (e_pitch, e_roll) = (incl.pitch - pitch_pred, incl.roll - roll_pred);
            self.pitch = pitch_pred + k * e_pitch;
            self.roll = roll_pred + k * e_roll;
            if p.filter.bias_time > 0.0 {
                // A persistent disagreement means a gyro bias: ∂(pitch rate)/∂(bias_y) = +1, ∂(roll rate)/∂(bias_x) = −1.
                let ki = dt / (p.filter.crossover * p.filter.bias_time);
                self.gyro_bias[0] -= ki * e_roll;
                self.gyro_bias[1] += ki * e_pitch;
            }
            self.coordinate(&p.coordination, dt);
        }
        self.latest = Attitude {
            pitch: self.pitch,
            roll: self.roll,
            pitch_rate,
            roll_rate,
            vestibulospinal_active: self.vestibulospinal_active,
        };
        self.latest
    }

    fn coordinate(&mut self, c: &VestibulospinalCoordination, dt: f64) {
        let incline = self.pitch.abs();
        if incline > c.threshold {
            self.beyond_threshold_for += dt;
        } else {
            self.beyond_threshold_for = 0.0;
        }
        if !c.enabled {
            self.vestibulospinal_active = true;
        } else if self.vestibulospinal_active {
            self.vestibulospinal_active = incline >= c.release_threshold;
        } else {
            self.vestibulospinal_active =
                !elapsed::within(self.beyond_threshold_for, c.min_duration);
        }
    }
}
