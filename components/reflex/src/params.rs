//! Parameter tables of the reflex layer: the motor scheme (virtual spring–damper or oscillator torque), the
//! reflexes, and the torque limits.

use serde::{Deserialize, Serialize};
use spinal_params::{Key, KeyError};

use crate::kinematics::{BodySchema, LegGeometry};
use crate::timing::ReflexTiming;

/// A P-gain that rises with the measured walking speed v: constant + per_speed·v (seed 003 Table 1, seed 001
/// Table 1's G2 v + G3 and G4 v + G5).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedGain {
    /// N m/rad.
    pub constant: f64,
    /// N m s/(rad m).
    pub per_speed: f64,
}

impl SpeedGain {
    pub const fn fixed(constant: f64) -> Self {
        Self {
            constant,
            per_speed: 0.0,
        }
    }
}

/// Desired angles and P-gains of one girdle's legs in the states A, B, C (seed 003 Table 1, seed 001 Table 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GirdleSpringDamper {
    /// θ in A = hip_a_factor · θ_{C→A}.
    pub hip_a_factor: f64,
    pub hip_a_gain: f64,
    /// θ in B, rad.
    pub hip_b_target: f64,
    /// The per-speed part is the stepping reflex (it sets the touchdown angle by the forward speed).
    pub hip_b_gain: SpeedGain,
    /// θ in C before the vestibulospinal term (θ_stance); replaced by the speed command when that is θ_stance.
    pub hip_c_target: f64,
    pub hip_c_gain: SpeedGain,
    /// φ in A and B comes from the inverse kinematics for the swing height.
    pub knee_ab_gain: f64,
    pub knee_c_target: f64,
    pub knee_c_gain: f64,
    /// ψ in all states, before the turn command and the sideways stepping reflex.
    pub yaw_target: f64,
    pub yaw_gain: f64,
}

/// What `UpperLevel::speed` sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeedCommand {
    /// θ_stance, the hip target in C (seed 003).
    ThetaStance,
    /// G5, the constant part of the hip P-gain in C (seed 001).
    StanceGain,
    /// Not used by this motor scheme.
    None,
}

impl SpeedCommand {
    /// The girdle parameter (as its key under `spring_damper.fore`/`.hind`) that `UpperLevel::speed` replaces
    /// every control period, so a value given there has no effect.
    pub const fn replaced_key(self) -> Option<&'static str> {
        match self {
            SpeedCommand::ThetaStance => Some("hip_c_target"),
            SpeedCommand::StanceGain => Some("hip_c_gain.constant"),
            SpeedCommand::None => None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringDamperParams {
    pub fore: GirdleSpringDamper,
    pub hind: GirdleSpringDamper,
    /// D-gain of every PD joint, N m s/rad.
    pub d_gain: f64,
    /// Hip-to-toe height held by the knee in A and B, m (seed 001: 155 mm).
    pub swing_height: f64,
    pub speed_command: SpeedCommand,
    /// A→B once the hip is within this of its A target, rad (a damped PD reaches its target only
    /// asymptotically; 0 = only when it crosses the target).
    #[serde(default)]
    pub a_reach_tolerance: f64,
    /// Which legs also end their swing at foot contact (B→C while the CPG still swings). Seeds 001/003 switch
    /// B→C only on the extensor (y ≤ 0), so a foot that lands early keeps swinging forward against the ground.
    #[serde(default)]
    pub touchdown_stance: TouchdownStance,
}

/// Legs whose swing forward (B) ends at foot contact as well as on the CPG's extensor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TouchdownStance {
    /// The papers' rule: B→C on y ≤ 0 only.
    #[default]
    Off,
    Fore,
    All,
}

impl TouchdownStance {
    pub fn applies(self, fore: bool) -> bool {
        match self {
            Self::Off => false,
            Self::Fore => fore,
            Self::All => true,
        }
    }
}

/// Patrush's motor scheme (seed 000 §2.1–2.3): hip torque proportional to the oscillator's inner states, knee
/// PD to one angle in swing and another in stance, switched by the CPG phase.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OscillatorTorqueParams {
    /// Hip torque = hip_gain · (u_f − u_e), N m.
    pub hip_gain: f64,
    pub knee_swing_target: f64,
    pub knee_stance_target: f64,
    pub knee_swing_gain: f64,
    pub knee_stance_gain: f64,
    pub knee_d_gain: f64,
}

/// Stretch reflex with transmission to the diagonal leg (seed 000 §3.2): a constant extensor hip torque at
/// touchdown in the oscillator's stance, on the leg and on its diagonal if that is in stance too.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StretchReflex {
    pub enabled: bool,
    pub timing: ReflexTiming,
    /// Magnitude of the extensor (backward) hip torque, N m.
    pub hip_torque: f64,
    /// Share transmitted to the diagonal leg (seed 000 Fig. 6a).
    pub transmission: f64,
}

/// Flexor reflex on a toe contact during swing (seed 000 §3.3): constant flexing torques at hip and knee.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlexorReflex {
    pub enabled: bool,
    pub timing: ReflexTiming,
    pub hip_torque: f64,
    pub knee_torque: f64,
}

/// Crossed extension (seed 000 §3.3): the flexor reflex's hip torque, negated and weighted, to the legs in
/// contact.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrossedExtension {
    pub enabled: bool,
    pub weight: f64,
}

/// Flexor reflex on stumbling (seed 001 §3.4.1, eq. 6): φ̂ = φ_stmbl + knee_lift in the CPG's flexor phase.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StumbleFlexorReflex {
    pub enabled: bool,
    pub timing: ReflexTiming,
    pub knee_lift: f64,
    /// φ_stmbl is at least the swing knee the inverse kinematics asks for at the stumble. On Tekken2 the knee
    /// tracks that target, so the measured angle is the swing posture eq. 6 adds to; where the knee lags it (a
    /// stumble just after lift-off), the literal φ_stmbl + 0.7 would be below the normal swing and lower the toe.
    #[serde(default)]
    pub from_swing_target: bool,
    /// Ends the reflex when the leg escapes the stumble (the stumble sensor opens: on Tekken2 the ankle springs
    /// back), as seed 001 returns to φ̂_s then; the timing's active time is only its longest. Off, it lasts the
    /// active time (seed 000 Fig. 5).
    #[serde(default)]
    pub release_on_escape: bool,
}

/// Muscle stiffness model (seed 002 §4.2, Fig. 5): the stance knee stiffness falls from full at the knee angle
/// `full_until` to `min_factor` of it at `min_from` (the extensor muscle more stretched).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleStiffness {
    pub enabled: bool,
    pub full_until: f64,
    pub min_from: f64,
    pub min_factor: f64,
}

impl MuscleStiffness {
    pub fn factor(&self, knee: f64) -> f64 {
        if !self.enabled || knee <= self.full_until {
            1.0
        } else if knee >= self.min_from {
            self.min_factor
        } else {
            let s = (knee - self.full_until) / (self.min_from - self.full_until);
            1.0 + s * (self.min_factor - 1.0)
        }
    }
}

/// Vestibulospinal reflex: the stance hip target follows the body pitch (Tekken, seed 003 Table 1 "+ BPA",
/// `hip_gain` = 1) and the fore knees bend as the nose rises (Patrush, seed 002 §4.3.1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VestibulospinalReflex {
    pub enabled: bool,
    /// Weight of the papers' body pitch angle (nose down +) added to θ in C.
    pub hip_gain: f64,
    /// Extra fore-knee flexion in stance per rad of nose-up pitch.
    pub fore_knee_gain: f64,
}

/// Sideways stepping reflex (seed 001 eq. 7): in swing, each foot steps outward by δ(leg)·k_stpr·roll.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SidewaysStepping {
    pub enabled: bool,
    /// Stimulus: |body roll|, rad.
    pub timing: ReflexTiming,
    pub gain: f64,
}

/// Corrective stepping reflex (seed 001 eq. 8): no contact when the leg has reached the normal landing posture
/// in C → hold hip and knee at θ̂_csr = hip_reference + body pitch (paper sign) and φ̂_csr until contact. With a
/// `slope_time` the pitch is taken against the slope the body walks on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorrectiveStepping {
    pub enabled: bool,
    pub timing: ReflexTiming,
    pub hip_reference: f64,
    pub knee_reference: f64,
    /// Time constant, s, of the slope estimate (the body's pitch low-passed) that θ̂_csr's pitch is taken against;
    /// 0 takes the whole pitch, as eq. 8 is written. Eq. 8 keeps the landing angle to the vertical, which is right
    /// for a trunk pitched on level ground (a step's drop) and wrong on a steady slope: there the trunk pitches with
    /// the ground, and a normal landing is where it is on the level, in the body's frame.
    #[serde(default)]
    pub slope_time: f64,
}

/// Crossed flexor reflex (seed 001 eq. 10): at a leg's touchdown, its hip–toe height less `clearance` becomes the
/// swing height of the contralateral leg when that is lower than the usual one.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrossedFlexor {
    pub enabled: bool,
    /// Stimulus: usual swing height − (h_st − clearance), m.
    pub timing: ReflexTiming,
    pub clearance: f64,
}

/// Stepping reflex: the speed-dependent part of the hip P-gain in B (forward speed → touchdown angle).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteppingReflex {
    pub enabled: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueLimits {
    pub hip_yaw: f64,
    pub hip_pitch: f64,
    pub knee: f64,
}

/// Forward speed estimated from the stance legs' hip rates, low-pass filtered with `time_constant`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedEstimate {
    pub time_constant: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReflexParams {
    pub geometry: LegGeometry,
    /// The rest of the body schema, for the controller's own wide stability margin (τ = 0.12·WSM).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_schema: Option<BodySchema>,
    /// Exactly one motor scheme.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spring_damper: Option<SpringDamperParams>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub oscillator_torque: Option<OscillatorTorqueParams>,
    pub speed_estimate: SpeedEstimate,
    pub torque_limits: TorqueLimits,
    pub stretch_reflex: StretchReflex,
    pub flexor_reflex: FlexorReflex,
    pub crossed_extension: CrossedExtension,
    pub stumble_flexor_reflex: StumbleFlexorReflex,
    pub muscle_stiffness: MuscleStiffness,
    pub vestibulospinal_reflex: VestibulospinalReflex,
    pub sideways_stepping: SidewaysStepping,
    pub corrective_stepping: CorrectiveStepping,
    pub crossed_flexor: CrossedFlexor,
    pub stepping_reflex: SteppingReflex,
}

fn validate_girdle(g: &GirdleSpringDamper, key: &Key) -> Result<(), KeyError> {
    key.in_range("hip_a_factor", g.hip_a_factor, 0.0, 3.0)?;
    key.non_negative("hip_a_gain", g.hip_a_gain)?;
    key.in_range("hip_b_target", g.hip_b_target, -3.2, 3.2)?;
    key.child("hip_b_gain")
        .non_negative("constant", g.hip_b_gain.constant)?;
    key.child("hip_b_gain")
        .non_negative("per_speed", g.hip_b_gain.per_speed)?;
    key.in_range("hip_c_target", g.hip_c_target, -3.2, 3.2)?;
    key.child("hip_c_gain")
        .non_negative("constant", g.hip_c_gain.constant)?;
    key.child("hip_c_gain")
        .non_negative("per_speed", g.hip_c_gain.per_speed)?;
    key.non_negative("knee_ab_gain", g.knee_ab_gain)?;
    key.in_range("knee_c_target", g.knee_c_target, -3.2, 3.2)?;
    key.non_negative("knee_c_gain", g.knee_c_gain)?;
    key.in_range("yaw_target", g.yaw_target, -1.6, 1.6)?;
    key.non_negative("yaw_gain", g.yaw_gain)
}

impl ReflexParams {
    pub fn validate(&self, key: &Key) -> Result<(), KeyError> {
        self.geometry.validate(&key.child("geometry"))?;
        if let Some(b) = &self.body_schema {
            b.validate(&key.child("body_schema"))?;
        }
        key.require(
            "spring_damper",
            self.spring_damper.is_some() != self.oscillator_torque.is_some(),
            "exactly one of spring_damper and oscillator_torque must be given",
        )?;
        if let Some(sd) = &self.spring_damper {
            let k = key.child("spring_damper");
            validate_girdle(&sd.fore, &k.child("fore"))?;
            validate_girdle(&sd.hind, &k.child("hind"))?;
            k.non_negative("d_gain", sd.d_gain)?;
            k.positive("swing_height", sd.swing_height)?;
            k.in_range("a_reach_tolerance", sd.a_reach_tolerance, 0.0, 0.5)?;
            k.require(
                "swing_height",
                sd.swing_height < self.geometry.thigh + self.geometry.shank,
                format!(
                    "must be below the leg length {}, got {}",
                    self.geometry.thigh + self.geometry.shank,
                    sd.swing_height
                ),
            )?;
        }
        if let Some(ot) = &self.oscillator_torque {
            let k = key.child("oscillator_torque");
            k.finite("hip_gain", ot.hip_gain)?;
            k.in_range("knee_swing_target", ot.knee_swing_target, -3.2, 3.2)?;
            k.in_range("knee_stance_target", ot.knee_stance_target, -3.2, 3.2)?;
            k.non_negative("knee_swing_gain", ot.knee_swing_gain)?;
            k.non_negative("knee_stance_gain", ot.knee_stance_gain)?;
            k.non_negative("knee_d_gain", ot.knee_d_gain)?;
        }
        key.child("speed_estimate")
            .positive("time_constant", self.speed_estimate.time_constant)?;
        let k = key.child("torque_limits");
        k.positive("hip_yaw", self.torque_limits.hip_yaw)?;
        k.positive("hip_pitch", self.torque_limits.hip_pitch)?;
        k.positive("knee", self.torque_limits.knee)?;
        let k = key.child("stretch_reflex");
        self.stretch_reflex.timing.validate(&k.child("timing"))?;
        k.non_negative("hip_torque", self.stretch_reflex.hip_torque)?;
        k.in_range("transmission", self.stretch_reflex.transmission, 0.0, 2.0)?;
        let k = key.child("flexor_reflex");
        self.flexor_reflex.timing.validate(&k.child("timing"))?;
        k.non_negative("hip_torque", self.flexor_reflex.hip_torque)?;
        k.non_negative("knee_torque", self.flexor_reflex.knee_torque)?;
        key.child("crossed_extension").in_range(
            "weight",
            self.crossed_extension.weight,
            0.0,
            2.0,
        )?;
        let k = key.child("stumble_flexor_reflex");
        self.stumble_flexor_reflex
            .timing
            .validate(&k.child("timing"))?;
        k.in_range("knee_lift", self.stumble_flexor_reflex.knee_lift, 0.0, 2.0)?;
        let k = key.child("muscle_stiffness");
        k.finite("full_until", self.muscle_stiffness.full_until)?;
        k.require(
            "min_from",
            self.muscle_stiffness.min_from > self.muscle_stiffness.full_until,
            format!(
                "must be > full_until = {}, got {}",
                self.muscle_stiffness.full_until, self.muscle_stiffness.min_from
            ),
        )?;
        k.in_range("min_factor", self.muscle_stiffness.min_factor, 0.0, 1.0)?;
        let k = key.child("vestibulospinal_reflex");
        k.finite("hip_gain", self.vestibulospinal_reflex.hip_gain)?;
        k.finite("fore_knee_gain", self.vestibulospinal_reflex.fore_knee_gain)?;
        let k = key.child("sideways_stepping");
        self.sideways_stepping.timing.validate(&k.child("timing"))?;
        k.finite("gain", self.sideways_stepping.gain)?;
        let k = key.child("corrective_stepping");
        self.corrective_stepping
            .timing
            .validate(&k.child("timing"))?;
        k.in_range(
            "hip_reference",
            self.corrective_stepping.hip_reference,
            -3.2,
            3.2,
        )?;
        k.in_range(
            "knee_reference",
            self.corrective_stepping.knee_reference,
            -3.2,
            3.2,
        )?;
        k.non_negative("slope_time", self.corrective_stepping.slope_time)?;
        let k = key.child("crossed_flexor");
        self.crossed_flexor.timing.validate(&k.child("timing"))?;
        k.non_negative("clearance", self.crossed_flexor.clearance)
    }
}
