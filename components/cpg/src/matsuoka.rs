//! Matsuoka's mutually inhibiting neuron pair, one per leg, coupled into a network (seed 003 eq. 1–2):
//!
//! τ u̇_{e,f} = −u_{e,f} + w_fe y_{f,e} − β v_{e,f} + u0 + Feed_{e,f} + Σ_j w_ij y_{e,f,j}
//! τ' v̇_{e,f} = −v_{e,f} + y_{e,f},   y_{e,f} = max(u_{e,f}, 0),   y = −y_e + y_f.
//!
//! The inputs (u0, Feed) are sampled once per control period and held over it, as the schedule of DESIGN.md §3
//! prescribes; the coupling Σ w_ij y_j is part of the ODE and is evaluated at every RK4 stage.

use serde::{Deserialize, Serialize};
use spinal_msgs::{CpgState, OscillatorState};
use spinal_params::{Key, KeyError};

use crate::gait::Weights;

/// Parameters of one oscillator, shared by the four legs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OscillatorParams {
    /// τ, time constant of the inner state u, s.
    pub tau: f64,
    /// τ', time constant of the self-inhibition v, s.
    pub tau_prime: f64,
    /// β, strength of self-inhibition.
    pub beta: f64,
    /// w_fe, weight between the extensor and flexor of one leg (negative: mutual inhibition).
    pub w_fe: f64,
    /// Longest RK4 sub-step, s. A control period longer than this is split into equal sub-steps.
    pub max_substep: f64,
}

impl OscillatorParams {
    pub fn validate(&self, key: &Key) -> Result<(), KeyError> {
        key.positive("tau", self.tau)?;
        key.positive("tau_prime", self.tau_prime)?;
        key.non_negative("beta", self.beta)?;
        key.finite("w_fe", self.w_fe)?;
        key.positive("max_substep", self.max_substep)?;
        key.require(
            "max_substep",
            self.max_substep <= 0.25 * self.tau,
            format!(
                "must be <= tau/4 = {} for RK4 accuracy, got {}",
                0.25 * self.tau,
                self.max_substep
            ),
        )
    }

    pub fn time_constants(&self) -> TimeConstants {
        TimeConstants {
            tau: self.tau,
            tau_prime: self.tau_prime,
        }
    }
}

/// τ and τ' in effect for one control period (after τ = 0.12·WSM and the cerebellar adjustment).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeConstants {
    pub tau: f64,
    pub tau_prime: f64,
}

/// The external inputs of one leg's oscillator, held over a control period.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LegDrive {
    /// Tonic input to the extensor: u0, or u0 + 2.0 under the corrective stepping response (seed 001 eq. 9).
    pub u0_e: f64,
    /// Tonic input to the flexor.
    pub u0_f: f64,
    pub feed_e: f64,
    pub feed_f: f64,
}

impl LegDrive {
    pub fn tonic(u0: f64) -> Self {
        Self {
            u0_e: u0,
            u0_f: u0,
            feed_e: 0.0,
            feed_f: 0.0,
        }
    }
}

/// Inner states of one leg's neuron pair.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NeuronState {
    pub u_e: f64,
    pub u_f: f64,
    pub v_e: f64,
    pub v_f: f64,
}

impl NeuronState {
    pub fn y_e(&self) -> f64 {
        self.u_e.max(0.0)
    }
    pub fn y_f(&self) -> f64 {
        self.u_f.max(0.0)
    }
    /// The phase signal y = −y_e + y_f: positive while the flexor (swing) is active.
    pub fn y(&self) -> f64 {
        self.y_f() - self.y_e()
    }

    pub fn report(&self) -> OscillatorState {
        OscillatorState {
            u_e: self.u_e,
            u_f: self.u_f,
            v_e: self.v_e,
            v_f: self.v_f,
            y_e: self.y_e(),
            y_f: self.y_f(),
            y: self.y(),
        }
    }

    fn add_scaled(&self, d: &NeuronState, h: f64) -> NeuronState {
        NeuronState {
            u_e: self.u_e + h * d.u_e,
            u_f: self.u_f + h * d.u_f,
            v_e: self.v_e + h * d.v_e,
            v_f: self.v_f + h * d.v_f,
        }
    }
}

/// Four coupled oscillators; its whole state is `time` and `legs`, serializable by value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MatsuokaNetwork {
    pub time: f64,
    pub legs: [NeuronState; 4],
}

impl MatsuokaNetwork {
    pub fn new(initial: [NeuronState; 4]) -> Self {
        Self {
            time: 0.0,
            legs: initial,
        }
    }

    pub fn state(&self) -> CpgState {
        CpgState {
            time: self.time,
            legs: self.legs.map(|l| l.report()),
            phase: [0.0; 4],
        }
    }

    fn derivative(
        x: &[NeuronState; 4],
        osc: &OscillatorParams,
        tc: TimeConstants,
        weights: &Weights,
        drive: &[LegDrive; 4],
    ) -> [NeuronState; 4] {
        let ye: [f64; 4] = std::array::from_fn(|i| x[i].y_e());
        let yf: [f64; 4] = std::array::from_fn(|i| x[i].y_f());
        std::array::from_fn(|i| {
            let (mut net_e, mut net_f) = (0.0, 0.0);
            for j in 0..4 {
                net_e += weights.0[i][j] * ye[j];
                net_f += weights.0[i][j] * yf[j];
            }
            let s = &x[i];
            let d = &drive[i];
            NeuronState {
                u_e: (-s.u_e + osc.w_fe * yf[i] - osc.beta * s.v_e + d.u0_e + d.feed_e + net_e)
                    / tc.tau,
                u_f: (-s.u_f + osc.w_fe * ye[i] - osc.beta * s.v_f + d.u0_f + d.feed_f + net_f)
                    / tc.tau,
                v_e: (-s.v_e + ye[i]) / tc.tau_prime,
                v_f: (-s.v_f + yf[i]) / tc.tau_prime,
            }
        })
    }

    /// Advances the network over one control period `dt` with its inputs held, in ⌈dt / max_substep⌉ equal
    /// classical RK4 sub-steps.
    pub fn advance(
        &mut self,
        osc: &OscillatorParams,
        tc: TimeConstants,
        weights: &Weights,
        drive: &[LegDrive; 4],
        dt: f64,
    ) {
        if dt <= 0.0 {
            return;
        }
        let n = (dt / osc.max_substep).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        let f = |x: &[NeuronState; 4]| Self::derivative(x, osc, tc, weights, drive);
        let step = |x: &[NeuronState; 4], k: &[NeuronState; 4], s: f64| -> [NeuronState; 4] {
            std::array::from_fn(|i| x[i].add_scaled(&k[i], s))
        };
        for _ in 0..n {
            let x = self.legs;
            let k1 = f(&x);
            let k2 = f(&step(&x, &k1, 0.5 * h));
            let k3 = f(&step(&x, &k2, 0.5 * h));
            let k4 = f(&step(&x, &k3, h));
            self.legs = std::array::from_fn(|i| NeuronState {
                u_e: x[i].u_e
                    + h / 6.0 * (k1[i].u_e + 2.0 * k2[i].u_e + 2.0 * k3[i].u_e + k4[i].u_e),
                u_f: x[i].u_f
                    + h / 6.0 * (k1[i].u_f + 2.0 * k2[i].u_f + 2.0 * k3[i].u_f + k4[i].u_f),
                v_e: x[i].v_e
                    + h / 6.0 * (k1[i].v_e + 2.0 * k2[i].v_e + 2.0 * k3[i].v_e + k4[i].v_e),
                v_f: x[i].v_f
                    + h / 6.0 * (k1[i].v_f + 2.0 * k2[i].v_f + 2.0 * k3[i].v_f + k4[i].v_f),
            });
        }
        self.time += dt;
    }
}
