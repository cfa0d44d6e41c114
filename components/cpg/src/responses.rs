//! Responses: sensory feedback that modulates the CPG phase rather than producing torque (seed 001 §2).
//!
//! Sign conventions: the papers' body pitch is positive nose **down** (seed 001 §4: walking up a slope shows a
//! negative pitch), the opposite of `spinal-msgs`. Every formula below is written with [`Attitude::paper_pitch`] so that
//! it reads as in the paper. Roll has the same sense in both (right side down +).

use serde::{Deserialize, Serialize};
use spinal_msgs::{Attitude, Leg, elapsed};
use spinal_params::{Key, KeyError};

use crate::matsuoka::{LegDrive, OscillatorParams, TimeConstants};

/// δ(leg) of seed 003 eq. 6: +1 for a right leg.
pub fn side_sign(leg: Leg) -> f64 {
    if leg.is_right() { 1.0 } else { -1.0 }
}

/// σ(leg) of seed 003 eq. 8: +1 for a fore leg.
pub fn girdle_sign(leg: Leg) -> f64 {
    if leg.is_fore() { 1.0 } else { -1.0 }
}

/// Tonic stretch response (seed 003 eq. 4–5): Feed_e = k_tsr (θ − θ0), Feed_f = −Feed_e.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TonicStretch {
    pub enabled: bool,
    /// k_tsr, 1/rad.
    pub gain: f64,
    /// θ0, the hip angle origin when standing, rad.
    pub theta0: f64,
}

/// An on/off mechanism with one gain.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainResponse {
    pub enabled: bool,
    pub gain: f64,
}

/// A mechanism with no parameter beyond being on or off.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Switch {
    pub enabled: bool,
}

/// Corrective stepping response (seed 001 eq. 9): the extensor's tonic input becomes u0 + `extensor_input`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorrectiveSteppingResponse {
    pub enabled: bool,
    pub extensor_input: f64,
}

/// τ = gain·WSM (seed 001 eq. 3), clamped to [tau_min, tau_max] so that a collapsing WSM cannot stop the
/// integrator; τ' is left as it is, as in the paper.
///
/// The paper changes τ "according to the WSM while walking" to trade stability against energy (seed 001 §3.1,
/// after Fukuoka et al. 2003a): an adaptation over strides, while the margin itself swings within every step. The
/// margin that sets τ may therefore pass through a first-order filter ([`WsmTauState`]); with the defaults
/// (`filter_time_constant` 0, `start_from_tau` false) it is the margin of this period, as the equation reads.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WsmTau {
    pub enabled: bool,
    pub gain: f64,
    pub tau_min: f64,
    pub tau_max: f64,
    /// Time constant of the margin's filter, s; 0: unfiltered. The paper gives none.
    #[serde(default)]
    pub filter_time_constant: f64,
    /// The filter starts at the oscillator's own τ (margin τ/gain) rather than at the first margin, so that the
    /// standing margin, wider than any while walking, does not set the τ of the first strides.
    #[serde(default)]
    pub start_from_tau: bool,
}

/// The margin that sets τ, remembered between control periods for the filter of [`WsmTau`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WsmTauState {
    pub margin: Option<f64>,
}

impl WsmTauState {
    /// Feeds this period's margin (`None` or non-finite: the filter holds) and returns the margin that sets τ.
    /// `tau` is the oscillator's own τ, the filter's start with `start_from_tau`.
    pub fn update(&mut self, p: &WsmTau, tau: f64, wsm: Option<f64>, dt: f64) -> Option<f64> {
        let Some(wsm) = wsm.filter(|w| w.is_finite()) else {
            return self.margin;
        };
        self.margin = Some(match self.margin {
            None if p.start_from_tau => filtered(tau / p.gain, wsm, p.filter_time_constant, dt),
            None => wsm,
            Some(m) => filtered(m, wsm, p.filter_time_constant, dt),
        });
        self.margin
    }
}

/// One step of a first-order lag from `m` toward `wsm`, exact for an input held over `dt`.
fn filtered(m: f64, wsm: f64, time_constant: f64, dt: f64) -> f64 {
    if time_constant > 0.0 {
        m + (wsm - m) * (-(-dt / time_constant).exp_m1())
    } else {
        wsm
    }
}

/// The cerebellum lengthens the CPG period when the actual stance lags the CPG stance (seed 002 §4.3.2).
///
/// At each pairing of a CPG stance onset (y falls to ≤ 0) with a foot-contact onset of the same leg within
/// `pairing_window`, lag = t_contact − t_stance; the factor on τ and τ' moves by `gain`·(lag − allowed_lag) and
/// stays in [1, max_factor], so that it grows on a slope and relaxes back on flat ground. τ and τ' are scaled
/// together, which lengthens the period in proportion while keeping the waveform.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CerebellarTauAdjustment {
    pub enabled: bool,
    /// Lag tolerated without adjustment, s.
    pub allowed_lag: f64,
    /// Change of the factor per second of excess lag, 1/s.
    pub gain: f64,
    pub max_factor: f64,
    /// Longest time between a stance onset and a contact onset that still pairs them, s.
    pub pairing_window: f64,
}

/// Every response's parameters; one table per preset.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResponseParams {
    pub tonic_stretch: TonicStretch,
    /// θ_vsr = θ − body pitch (seed 003 eq. 3): the hip feedback measured against gravity.
    pub vestibulospinal_correction: Switch,
    /// k_tlrr, seed 003 eq. 6.
    pub tonic_labyrinthine_roll: GainResponse,
    /// k_tlrp, seed 003 eq. 8.
    pub tonic_labyrinthine_pitch: GainResponse,
    pub corrective_stepping_response: CorrectiveSteppingResponse,
    pub wsm_tau: WsmTau,
    pub cerebellar_tau: CerebellarTauAdjustment,
}

impl ResponseParams {
    pub fn validate(&self, key: &Key) -> Result<(), KeyError> {
        let k = key.child("tonic_stretch");
        k.finite("gain", self.tonic_stretch.gain)?;
        k.in_range("theta0", self.tonic_stretch.theta0, -3.2, 3.2)?;
        key.child("tonic_labyrinthine_roll")
            .finite("gain", self.tonic_labyrinthine_roll.gain)?;
        key.child("tonic_labyrinthine_pitch")
            .finite("gain", self.tonic_labyrinthine_pitch.gain)?;
        key.child("corrective_stepping_response").finite(
            "extensor_input",
            self.corrective_stepping_response.extensor_input,
        )?;
        let k = key.child("wsm_tau");
        k.positive("gain", self.wsm_tau.gain)?;
        k.positive("tau_min", self.wsm_tau.tau_min)?;
        k.positive("tau_max", self.wsm_tau.tau_max)?;
        k.non_negative("filter_time_constant", self.wsm_tau.filter_time_constant)?;
        k.require(
            "tau_max",
            self.wsm_tau.tau_max >= self.wsm_tau.tau_min,
            format!(
                "must be >= tau_min = {}, got {}",
                self.wsm_tau.tau_min, self.wsm_tau.tau_max
            ),
        )?;
        let k = key.child("cerebellar_tau");
        k.non_negative("allowed_lag", self.cerebellar_tau.allowed_lag)?;
        k.non_negative("gain", self.cerebellar_tau.gain)?;
        k.in_range("max_factor", self.cerebellar_tau.max_factor, 1.0, 10.0)?;
        k.positive("pairing_window", self.cerebellar_tau.pairing_window)
    }

    /// Feed_e and Feed_f of one leg (seed 003 eq. 7 and 9); Feed_f = −Feed_e for every term.
    pub fn feed(&self, leg: Leg, hip_pitch: f64, attitude: &Attitude) -> (f64, f64) {
        let mut feed_e = 0.0;
        if self.tonic_stretch.enabled {
            let theta_vsr = if self.vestibulospinal_correction.enabled {
                hip_pitch - attitude.paper_pitch()
            } else {
                hip_pitch
            };
            feed_e += self.tonic_stretch.gain * (theta_vsr - self.tonic_stretch.theta0);
        }
        if self.tonic_labyrinthine_roll.enabled {
            feed_e += side_sign(leg) * self.tonic_labyrinthine_roll.gain * attitude.roll;
        }
        if self.tonic_labyrinthine_pitch.enabled {
            feed_e +=
                girdle_sign(leg) * self.tonic_labyrinthine_pitch.gain * attitude.paper_pitch();
        }
        (feed_e, -feed_e)
    }

    /// The drive of one leg's oscillator: u0 (raised on the extensor by the corrective stepping response) + Feed.
    pub fn drive(
        &self,
        leg: Leg,
        u0: f64,
        hip_pitch: f64,
        attitude: &Attitude,
        corrective_stepping: bool,
    ) -> LegDrive {
        let (feed_e, feed_f) = self.feed(leg, hip_pitch, attitude);
        let extra = if corrective_stepping && self.corrective_stepping_response.enabled {
            self.corrective_stepping_response.extensor_input
        } else {
            0.0
        };
        LegDrive {
            u0_e: u0 + extra,
            u0_f: u0,
            feed_e,
            feed_f,
        }
    }

    /// τ and τ' for this period: τ = 0.12·WSM when WSM (the margin [`WsmTauState::update`] returns) is given and
    /// the response is on, then both scaled by the cerebellar factor.
    pub fn time_constants(
        &self,
        osc: &OscillatorParams,
        wsm: Option<f64>,
        cerebellar_factor: f64,
    ) -> TimeConstants {
        let mut tc = osc.time_constants();
        if let (true, Some(wsm)) = (self.wsm_tau.enabled, wsm.filter(|w| w.is_finite())) {
            tc.tau = (self.wsm_tau.gain * wsm).clamp(self.wsm_tau.tau_min, self.wsm_tau.tau_max);
        }
        if self.cerebellar_tau.enabled {
            tc.tau *= cerebellar_factor;
            tc.tau_prime *= cerebellar_factor;
        }
        tc
    }
}

/// What the cerebellum remembers between control periods.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CerebellumState {
    /// Factor on τ and τ', ≥ 1.
    pub factor: f64,
    pub last_lag: [Option<f64>; 4],
    pending_stance: [Option<f64>; 4],
    pending_contact: [Option<f64>; 4],
    was_stance: [bool; 4],
    was_contact: [bool; 4],
}

impl Default for CerebellumState {
    fn default() -> Self {
        Self {
            factor: 1.0,
            last_lag: [None; 4],
            pending_stance: [None; 4],
            pending_contact: [None; 4],
            was_stance: [false; 4],
            was_contact: [false; 4],
        }
    }
}

impl CerebellumState {
    /// Observes the CPG phase (`stance[i]`: y_i ≤ 0) and the foot contacts at `time`.
    pub fn observe(
        &mut self,
        p: &CerebellarTauAdjustment,
        time: f64,
        stance: [bool; 4],
        contact: [bool; 4],
    ) {
        for i in 0..4 {
            let stance_onset = stance[i] && !self.was_stance[i];
            let contact_onset = contact[i] && !self.was_contact[i];
            self.was_stance[i] = stance[i];
            self.was_contact[i] = contact[i];
            let mut lag = None;
            if stance_onset {
                match self.pending_contact[i].take() {
                    Some(tc) if elapsed::within(time - tc, p.pairing_window) => {
                        lag = Some(tc - time)
                    }
                    _ => self.pending_stance[i] = Some(time),
                }
            }
            if contact_onset {
                match self.pending_stance[i].take() {
                    Some(ts) if elapsed::within(time - ts, p.pairing_window) => {
                        lag = Some(time - ts)
                    }
                    _ => self.pending_contact[i] = Some(time),
                }
            }
            if let Some(lag) = lag {
                self.last_lag[i] = Some(lag);
                if p.enabled {
                    self.factor =
                        (self.factor + p.gain * (lag - p.allowed_lag)).clamp(1.0, p.max_factor);
                }
            }
        }
    }
}
