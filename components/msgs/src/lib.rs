//! The signals of the one schedule (DESIGN.md §3), shared by the plant, the neural components and every adapter.
//!
//! Conventions, fixed here once for the whole project:
//! - SI units, angles in rad. World frame: x forward, y left, z up. Body frame: same axes on the trunk.
//! - Legs are indexed LF, LH, RF, RH (the papers' legs 1..4); [`Leg::ALL`] gives that order.
//! - Hip pitch θ, knee φ and ankle ζ are positive when they move the toe **forward** (rotation about the body's −y
//!   axis). θ = 0 puts the thigh vertical, φ = 0 a straight knee, ζ = 0 a foot aligned with the shank. So the
//!   papers' stance target θ_stance = −0.7 rad is a leg pulled back, and a positive knee angle points the knee
//!   backward (all Tekken legs bend this way).
//! - Hip yaw ψ is positive counter-clockwise seen from above (rotation about +z): the toe moves left.
//! - Hip roll (Owaki's lateral servo) is positive about the body's +x axis: the toe moves **left**, on either side
//!   (so it abducts a left leg and adducts a right one, as body roll positive puts the right side down).
//! - Leg extension (the passive prismatic leg spring of `patrush_running`) is positive when the leg lengthens, in m.
//! - Body pitch is positive **nose up**, body roll positive **right side down** (the sense in which seed 003 eq. 6
//!   makes the right legs' extensors stronger).
//!
//! Every message carries [`SCHEMA_VERSION`] implicitly through its envelope in the adapters; the structs are plain
//! data with no behaviour beyond small accessors, and one law: a joint's command is a [`ServoLaw`], whose
//! [`ServoLaw::torque`] on a joint reading is the torque held over the period, wherever it is evaluated.

use serde::{Deserialize, Serialize};

/// Version of the message layout. Bump when a field changes meaning or position.
/// 2: the hip roll joint slot (`hip_roll` in every leg's sensors and commands).
/// 3: every leg command carries its joints' servo laws (`laws`, [`ServoLaw`]) beside their torques.
pub const SCHEMA_VERSION: u32 = 3;

/// Durations measured on the schedule's clock. Time stamps are multiples of the control period h and held times are
/// sums of it, so both carry float round-off (0.3 − 0.1 ≠ 0.2, and 300 periods of 1 ms add up to 0.3000000000000002):
/// a comparison of an elapsed time with a duration made exactly would let an event due at exactly that duration fall
/// one period early or late by chance. Every such comparison in the components goes through these, which allow
/// [`TIME_EPS`].
pub mod elapsed {
    /// Round-off allowed in a time comparison, s: far below any control period, far above a sum's error.
    pub const TIME_EPS: f64 = 1e-9;

    /// `elapsed` has reached `duration` (elapsed ≥ duration, up to round-off).
    pub fn reached(elapsed: f64, duration: f64) -> bool {
        elapsed >= duration - TIME_EPS
    }

    /// `elapsed` is still within `window` (elapsed ≤ window, up to round-off); its negation is "longer than".
    pub fn within(elapsed: f64, window: f64) -> bool {
        elapsed <= window + TIME_EPS
    }

    /// How many steps of `step` cover `duration`: the index of the first step boundary at or after it. Within a
    /// part in 10⁹ of a step of a boundary counts as on it: 0.3 s of 1 ms steps is 300, not 301, whatever the
    /// rounding of 0.3 / 0.001. The one rule for the schedule's periods, the plant's internal steps and an FMU's
    /// communication step.
    pub fn steps_to_cover(duration: f64, step: f64) -> u64 {
        (duration / step - 1e-9).ceil().max(0.0) as u64
    }
}

/// A leg, in the papers' order 1..4.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Leg {
    LF,
    LH,
    RF,
    RH,
}

impl Leg {
    pub const ALL: [Leg; 4] = [Leg::LF, Leg::LH, Leg::RF, Leg::RH];

    /// Index 0..3 into per-leg arrays.
    pub const fn index(self) -> usize {
        self as usize
    }

    pub const fn is_fore(self) -> bool {
        matches!(self, Leg::LF | Leg::RF)
    }

    pub const fn is_right(self) -> bool {
        matches!(self, Leg::RF | Leg::RH)
    }

    /// The lower-case prefix used for this leg's joints and links in the robot descriptions (`lf_knee`, …).
    pub const fn prefix(self) -> &'static str {
        match self {
            Leg::LF => "lf",
            Leg::LH => "lh",
            Leg::RF => "rf",
            Leg::RH => "rh",
        }
    }

    /// The leg on the other side of the body at the same girdle (LF ↔ RF, LH ↔ RH).
    pub const fn contralateral(self) -> Leg {
        match self {
            Leg::LF => Leg::RF,
            Leg::LH => Leg::RH,
            Leg::RF => Leg::LF,
            Leg::RH => Leg::LH,
        }
    }

    /// The leg on the same side at the other girdle (LF ↔ LH, RF ↔ RH).
    pub const fn ipsilateral(self) -> Leg {
        match self {
            Leg::LF => Leg::LH,
            Leg::LH => Leg::LF,
            Leg::RF => Leg::RH,
            Leg::RH => Leg::RF,
        }
    }

    /// The diagonal partner (LF ↔ RH, LH ↔ RF).
    pub const fn diagonal(self) -> Leg {
        match self {
            Leg::LF => Leg::RH,
            Leg::LH => Leg::RF,
            Leg::RF => Leg::LH,
            Leg::RH => Leg::LF,
        }
    }
}

/// The joints a leg may have. A robot without one of them reports zeros for it and ignores its command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LegJoint {
    HipYaw,
    HipPitch,
    Knee,
    Ankle,
    Extension,
    /// Appended after the older slots so that their indices (FMU value references, trace paths) stay put.
    HipRoll,
}

impl LegJoint {
    pub const ALL: [LegJoint; 6] = [
        LegJoint::HipYaw,
        LegJoint::HipPitch,
        LegJoint::Knee,
        LegJoint::Ankle,
        LegJoint::Extension,
        LegJoint::HipRoll,
    ];

    /// A slot's position in [`LegJoint::ALL`] (and in per-leg joint arrays).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The prismatic slot: its reading is in m and m/s, its command a force in N.
    pub const fn is_linear(self) -> bool {
        matches!(self, LegJoint::Extension)
    }

    /// The suffix used in the robot descriptions: joint `<leg prefix>_<suffix>`, e.g. `rh_hip_pitch`.
    pub const fn suffix(self) -> &'static str {
        match self {
            LegJoint::HipYaw => "hip_yaw",
            LegJoint::HipPitch => "hip_pitch",
            LegJoint::Knee => "knee",
            LegJoint::Ankle => "ankle",
            LegJoint::Extension => "extension",
            LegJoint::HipRoll => "hip_roll",
        }
    }
}

/// Position and rate of one joint (rad and rad/s; m and m/s for the extension).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointReading {
    pub angle: f64,
    pub rate: f64,
}

/// What one leg's sensors report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LegSensors {
    pub hip_yaw: JointReading,
    pub hip_pitch: JointReading,
    pub knee: JointReading,
    pub ankle: JointReading,
    pub extension: JointReading,
    pub hip_roll: JointReading,
    /// Foot contact switch: the sole presses on the ground.
    pub foot_contact: bool,
    /// The stumble sensor: the toe switch on the front of the foot touches an obstacle (Patrush), or the passive
    /// ankle is bent toe-back past its threshold (Tekken2, seed 001 §2: the plant's `stumble_ankle`).
    pub toe_contact: bool,
    /// Normal load on the foot in N (Owaki's load sensor; zero in the air).
    pub foot_load: f64,
}

impl LegSensors {
    pub fn joint(&self, joint: LegJoint) -> &JointReading {
        match joint {
            LegJoint::HipYaw => &self.hip_yaw,
            LegJoint::HipPitch => &self.hip_pitch,
            LegJoint::Knee => &self.knee,
            LegJoint::Ankle => &self.ankle,
            LegJoint::Extension => &self.extension,
            LegJoint::HipRoll => &self.hip_roll,
        }
    }

    pub fn joint_mut(&mut self, joint: LegJoint) -> &mut JointReading {
        match joint {
            LegJoint::HipYaw => &mut self.hip_yaw,
            LegJoint::HipPitch => &mut self.hip_pitch,
            LegJoint::Knee => &mut self.knee,
            LegJoint::Ankle => &mut self.ankle,
            LegJoint::Extension => &mut self.extension,
            LegJoint::HipRoll => &mut self.hip_roll,
        }
    }
}

/// Everything the plant's sensors report at one communication point. Ground truth is not here: see the plant's
/// `GroundTruth`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sensors {
    /// Simulation time in s.
    pub time: f64,
    /// Per leg, in [`Leg::ALL`] order.
    pub legs: [LegSensors; 4],
    /// Rate gyros: body angular velocity in the body frame (x, y, z), rad/s.
    pub gyro: [f64; 3],
    /// Inclinometers: body pitch (nose up +) and roll (right side down +) from gravity, rad.
    pub inclinometer: Inclination,
}

impl Sensors {
    pub fn leg(&self, leg: Leg) -> &LegSensors {
        &self.legs[leg.index()]
    }
}

/// Body inclination relative to gravity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Inclination {
    pub pitch: f64,
    pub roll: f64,
}

/// The vestibular estimate of body attitude, with the cerebellar coordination flags.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Attitude {
    /// Body pitch, nose up +, rad.
    pub pitch: f64,
    /// Body roll, right side down +, rad.
    pub roll: f64,
    pub pitch_rate: f64,
    pub roll_rate: f64,
    /// The vestibulospinal reflex is engaged (pitch outside the non-responsive area for long enough).
    pub vestibulospinal_active: bool,
}

impl Attitude {
    /// The papers' "body pitch angle" (BPA, nose down +), from ours (nose up +): the one place the sign flips.
    pub fn paper_pitch(&self) -> f64 {
        -self.pitch
    }
}

/// One Matsuoka oscillator: extensor and flexor neuron states.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OscillatorState {
    pub u_e: f64,
    pub u_f: f64,
    pub v_e: f64,
    pub v_f: f64,
    pub y_e: f64,
    pub y_f: f64,
    /// Phase signal y = −y_e + y_f: flexor (swing) active when positive.
    pub y: f64,
}

/// The CPG layer's output: one oscillator per leg, plus the phase of the phase-oscillator model where used.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CpgState {
    pub time: f64,
    pub legs: [OscillatorState; 4],
    /// Phase φ_i of the decoupled phase oscillators (seed 004), rad; zero for Matsuoka networks.
    pub phase: [f64; 4],
}

/// The virtual spring–damper state of a leg (seed 003 Fig. 4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SpringDamperState {
    /// Swinging up.
    A,
    /// Swinging forward.
    B,
    /// Stance: pulling down and back.
    #[default]
    C,
}

/// One joint's command for a period: the servo law the controller closes around the joint,
/// τ = clamp(feedforward + stiffness·(target − angle) − damping·rate, ±limit).
///
/// The law travels with the command so that whoever applies it evaluates it on its own sensors: the reflex layer on
/// the sensors of its period, and a real-time plant whose newest commands are older than the period (a missed
/// deadline) on that period's fresh sensors, as a robot's servo loop local to its motor would, instead of replaying
/// a torque computed from sensors that are periods old (runner/README.md, "Late commands").
///
/// The default is the passive joint: no torque whatever the joint does (limit 0).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ServoLaw {
    /// The open-loop part: the reflexes' torques, Patrush's oscillator hip torque; N m (N).
    pub feedforward: f64,
    /// The position the spring pulls toward, rad (m).
    pub target: f64,
    /// K, N m/rad (N/m); ≥ 0.
    pub stiffness: f64,
    /// D, N m s/rad (N s/m); ≥ 0.
    pub damping: f64,
    /// The torque limit, N m (N); ≥ 0. [`ServoLaw::UNLIMITED`] for none of its own (the plant's motor limits
    /// still apply).
    pub limit: f64,
}

impl ServoLaw {
    /// No limit of the law's own. Finite, so that the JSON of the wire and the traces carries it.
    pub const UNLIMITED: f64 = f64::MAX;

    /// A bare torque, the same whatever the joint does (a command that was given as a torque: an FMI master's).
    pub const fn open_loop(torque: f64) -> ServoLaw {
        ServoLaw {
            feedforward: torque,
            target: 0.0,
            stiffness: 0.0,
            damping: 0.0,
            limit: Self::UNLIMITED,
        }
    }

    /// The torque on a joint at `at`, after the limit. The spring–damper's terms come first and the feedforward
    /// after them, the order in which the reflex layer has always summed its servo and its (single) reflex torque.
    /// A term whose gain is zero is left out, not multiplied: a passive joint or a bare torque gives its torque
    /// whatever the reading, a NaN one included (a bad sensor on a joint the law does not close on).
    pub fn torque(&self, at: &JointReading) -> f64 {
        let mut tau = 0.0;
        if self.stiffness != 0.0 {
            tau = self.stiffness * (self.target - at.angle);
        }
        if self.damping != 0.0 {
            tau -= self.damping * at.rate;
        }
        let tau = tau + self.feedforward;
        // `f64::clamp`'s comparisons, without its panic on a NaN or negative limit (a received law may carry one;
        // `check` names it).
        if tau < -self.limit {
            -self.limit
        } else if tau > self.limit {
            self.limit
        } else {
            tau
        }
    }

    /// The law is one a servo can run: finite terms, a non-negative stiffness, damping and limit.
    pub fn check(&self) -> Result<(), String> {
        for (name, value) in [
            ("feedforward", self.feedforward),
            ("target", self.target),
            ("stiffness", self.stiffness),
            ("damping", self.damping),
            ("limit", self.limit),
        ] {
            if !value.is_finite() {
                return Err(format!("{name} is {value}"));
            }
        }
        for (name, value) in [
            ("stiffness", self.stiffness),
            ("damping", self.damping),
            ("limit", self.limit),
        ] {
            if value < 0.0 {
                return Err(format!("{name} must be ≥ 0, got {value}"));
            }
        }
        Ok(())
    }
}

/// One leg's command: per joint slot the servo law and its torque (N m; N for the extension) on the sensors of the
/// period the command answers, after the torque limits. The laws are in the frame of those sensors (the reflex
/// layer works in the papers' hip angle and converts its hip targets back, so its torques equal its laws' on the
/// sensors to rounding).
///
/// The torques are what a plant holds over that period (and what the traces, the FMU outputs and the work metric
/// read); a plant holding the command in a later period evaluates the laws again on that period's sensors
/// ([`Commands::evaluated_on`]). Set a joint with [`LegCommand::set`] or [`LegCommand::set_torque`], which keep
/// the two together: a torque field written alone leaves the passive law behind it, and a plant holding such a
/// command late would apply none.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LegCommand {
    pub hip_yaw: f64,
    pub hip_pitch: f64,
    pub knee: f64,
    pub ankle: f64,
    pub extension: f64,
    pub hip_roll: f64,
    pub state: SpringDamperState,
    /// The servo laws, in [`LegJoint::ALL`] order.
    pub laws: [ServoLaw; 6],
}

impl LegCommand {
    pub fn torque(&self, joint: LegJoint) -> f64 {
        match joint {
            LegJoint::HipYaw => self.hip_yaw,
            LegJoint::HipPitch => self.hip_pitch,
            LegJoint::Knee => self.knee,
            LegJoint::Ankle => self.ankle,
            LegJoint::Extension => self.extension,
            LegJoint::HipRoll => self.hip_roll,
        }
    }

    fn torque_mut(&mut self, joint: LegJoint) -> &mut f64 {
        match joint {
            LegJoint::HipYaw => &mut self.hip_yaw,
            LegJoint::HipPitch => &mut self.hip_pitch,
            LegJoint::Knee => &mut self.knee,
            LegJoint::Ankle => &mut self.ankle,
            LegJoint::Extension => &mut self.extension,
            LegJoint::HipRoll => &mut self.hip_roll,
        }
    }

    pub fn law(&self, joint: LegJoint) -> &ServoLaw {
        &self.laws[joint.index()]
    }

    /// A joint's law, and its torque on `at`.
    pub fn set(&mut self, joint: LegJoint, law: ServoLaw, at: &JointReading) {
        self.laws[joint.index()] = law;
        *self.torque_mut(joint) = law.torque(at);
    }

    /// A joint commanded by a bare torque ([`ServoLaw::open_loop`]).
    pub fn set_torque(&mut self, joint: LegJoint, torque: f64) {
        self.laws[joint.index()] = ServoLaw::open_loop(torque);
        *self.torque_mut(joint) = torque;
    }

    /// Every joint's torque from its law on `sensors`.
    pub fn evaluate(&mut self, sensors: &LegSensors) {
        for joint in LegJoint::ALL {
            *self.torque_mut(joint) = self.laws[joint.index()].torque(sensors.joint(joint));
        }
    }
}

/// What the reflex layer sends to the plant at one communication point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Commands {
    pub time: f64,
    pub legs: [LegCommand; 4],
    /// Reflex and response activity in this period.
    pub events: Events,
}

impl Commands {
    pub fn leg(&self, leg: Leg) -> &LegCommand {
        &self.legs[leg.index()]
    }

    /// These commands applied on `sensors`: the same laws, their torques on those sensors. A real-time plant
    /// whose own period's commands are late holds the newest older ones this way, its servo loop closed on the
    /// fresh sensors (the time, the states and the events stay those of the period the commands answer).
    pub fn evaluated_on(&self, sensors: &Sensors) -> Commands {
        let mut c = *self;
        for (cmd, s) in c.legs.iter_mut().zip(&sensors.legs) {
            cmd.evaluate(s);
        }
        c
    }

    /// Every law is one a servo can run ([`ServoLaw::check`]); the error names the joint (`lf.knee: …`).
    pub fn check(&self) -> Result<(), String> {
        for leg in Leg::ALL {
            for joint in LegJoint::ALL {
                self.leg(leg)
                    .law(joint)
                    .check()
                    .map_err(|e| format!("{}.{}: {e}", leg.prefix(), joint.suffix()))?;
            }
        }
        Ok(())
    }
}

/// Which reflexes and responses are active, per leg (bit set per leg; see [`Reflex`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Events {
    pub legs: [ReflexFlags; 4],
}

/// A set of [`Reflex`] flags.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ReflexFlags(pub u32);

impl ReflexFlags {
    pub fn contains(self, reflex: Reflex) -> bool {
        self.0 & reflex.bit() != 0
    }

    pub fn insert(&mut self, reflex: Reflex) {
        self.0 |= reflex.bit();
    }

    pub fn iter(self) -> impl Iterator<Item = Reflex> {
        Reflex::ALL.into_iter().filter(move |r| self.contains(*r))
    }
}

/// The reflexes and responses of the neural system (DESIGN.md §5.2–5.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reflex {
    StretchReflex,
    FlexorReflex,
    CrossedExtension,
    StumbleFlexorReflex,
    VestibulospinalReflex,
    SidewaysStepping,
    CorrectiveStepping,
    CrossedFlexor,
    SteppingReflex,
    CorrectiveSteppingResponse,
    /// The stance knee stiffness is lowered by the muscle stiffness model (seed 002 §4.2).
    MuscleStiffness,
}

impl Reflex {
    pub const ALL: [Reflex; 11] = [
        Reflex::StretchReflex,
        Reflex::FlexorReflex,
        Reflex::CrossedExtension,
        Reflex::StumbleFlexorReflex,
        Reflex::VestibulospinalReflex,
        Reflex::SidewaysStepping,
        Reflex::CorrectiveStepping,
        Reflex::CrossedFlexor,
        Reflex::SteppingReflex,
        Reflex::CorrectiveSteppingResponse,
        Reflex::MuscleStiffness,
    ];

    pub const fn bit(self) -> u32 {
        1 << (self as u32)
    }
}

/// Inputs from the upper level of the nervous system (DESIGN.md §3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct UpperLevel {
    /// Tonic input u0 to every neuron (the directive of the brainstem).
    pub u0: f64,
    /// Speed command: θ_stance (rad) for the Matsuoka controllers, ω scale for the phase oscillators.
    pub speed: f64,
    /// Turn command: hip yaw offset, rad, counter-clockwise +.
    pub turn: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_cover_a_duration_that_lies_on_a_boundary_by_round_off() {
        use super::elapsed::steps_to_cover;
        // 0.3 / 0.001 is 299.99999999999994 in floats; 300 periods of 1 ms summed are 0.3000000000000002.
        assert_eq!(steps_to_cover(0.3, 0.001), 300);
        assert_eq!(steps_to_cover((0..300).map(|_| 0.001).sum(), 0.001), 300);
        assert_eq!(
            steps_to_cover(0.3005, 0.001),
            301,
            "a real half step more is one step more"
        );
        assert_eq!(steps_to_cover(0.0, 0.001), 0);
    }

    #[test]
    fn durations_summed_from_periods_reach_their_length_exactly_once() {
        // 300 periods of 1 ms sum to just above 0.3 s, 0.7 − 0.4 lies just below 0.3: both are 0.3 s on the clock.
        let summed: f64 = (0..300).map(|_| 0.001).sum();
        assert!(summed != 0.3 && 0.7 - 0.4 != 0.3);
        for held in [summed, 0.7 - 0.4] {
            assert!(elapsed::reached(held, 0.3) && elapsed::within(held, 0.3));
        }
        assert!(!elapsed::reached(0.299, 0.3) && !elapsed::within(0.301, 0.3));
    }

    #[test]
    fn leg_relations_are_involutions() {
        for leg in Leg::ALL {
            assert_eq!(leg.contralateral().contralateral(), leg);
            assert_eq!(leg.ipsilateral().ipsilateral(), leg);
            assert_eq!(leg.diagonal().diagonal(), leg);
            assert_ne!(leg.contralateral(), leg);
            assert_eq!(leg.diagonal(), leg.contralateral().ipsilateral());
            assert_eq!(Leg::ALL[leg.index()], leg);
        }
    }

    #[test]
    fn joint_slots_are_indexed_in_their_listed_order_and_address_distinct_fields() {
        let mut s = LegSensors::default();
        let mut c = LegCommand::default();
        for (k, joint) in LegJoint::ALL.into_iter().enumerate() {
            assert_eq!(joint.index(), k);
            s.joint_mut(joint).angle = k as f64 + 1.0;
            c.set_torque(joint, k as f64 + 1.0);
        }
        for (k, joint) in LegJoint::ALL.into_iter().enumerate() {
            assert_eq!(s.joint(joint).angle, k as f64 + 1.0, "{joint:?}");
            assert_eq!(c.torque(joint), k as f64 + 1.0, "{joint:?}");
            assert_eq!(c.law(joint).feedforward, k as f64 + 1.0, "{joint:?}");
        }
        assert_eq!(s.hip_roll.angle, 6.0);
        assert!(LegJoint::Extension.is_linear() && !LegJoint::HipRoll.is_linear());
    }

    #[test]
    fn a_servo_law_sums_its_spring_damper_and_feedforward_within_its_limit() {
        let law = ServoLaw {
            feedforward: -0.5,
            target: 0.2,
            stiffness: 10.0,
            damping: 0.3,
            limit: 4.0,
        };
        let at = |angle, rate| JointReading { angle, rate };
        // 10·(0.2 − 0.1) − 0.3·2 − 0.5 = −0.1
        assert!((law.torque(&at(0.1, 2.0)) - -0.1).abs() < 1e-12);
        assert_eq!(
            law.torque(&at(0.2, 0.0)),
            -0.5,
            "at its target only the feedforward is left"
        );
        assert_eq!(law.torque(&at(-1.0, 0.0)), 4.0, "limited");
        assert_eq!(law.torque(&at(1.0, 50.0)), -4.0, "limited");
        // The reflex layer's order of terms: the spring–damper first, the feedforward after.
        let (angle, rate) = (0.123_456_789, -1.987_654_321);
        let pd = 10.0 * (0.2 - angle) - 0.3 * rate;
        assert_eq!(
            law.torque(&at(angle, rate)).to_bits(),
            (pd + -0.5f64).to_bits()
        );
        // A bare torque is the same whatever the joint does, a reading gone bad included; the passive default
        // gives none.
        for r in [at(0.0, 0.0), at(2.0, -30.0), at(f64::NAN, f64::INFINITY)] {
            assert_eq!(ServoLaw::open_loop(1.25).torque(&r), 1.25);
            assert_eq!(ServoLaw::open_loop(-7e3).torque(&r), -7e3);
            assert_eq!(ServoLaw::default().torque(&r).to_bits(), 0.0f64.to_bits());
        }
        assert!(law.check().is_ok() && ServoLaw::open_loop(3.0).check().is_ok());
        let bad = ServoLaw { limit: -1.0, ..law };
        assert!(bad.check().unwrap_err().contains("limit"));
        assert!(
            bad.torque(&at(0.0, 0.0)).is_finite(),
            "a bad law does not panic"
        );
        let bad = ServoLaw {
            stiffness: f64::NAN,
            ..law
        };
        assert!(bad.check().unwrap_err().starts_with("stiffness is NaN"));
        let mut c = Commands::default();
        c.legs[Leg::RH.index()].laws[LegJoint::Knee.index()].damping = -2.0;
        assert_eq!(
            c.check().unwrap_err(),
            "rh.knee: damping must be ≥ 0, got -2"
        );
    }

    #[test]
    fn commands_evaluated_on_other_sensors_close_their_laws_on_them() {
        let law = ServoLaw {
            feedforward: 0.1,
            target: -0.7,
            stiffness: 8.0,
            damping: 0.25,
            limit: 4.0,
        };
        let mut s = Sensors::default();
        s.legs[1].hip_pitch = JointReading {
            angle: -0.4,
            rate: 1.0,
        };
        let mut c = Commands::default();
        c.legs[1].set(LegJoint::HipPitch, law, &s.legs[1].hip_pitch);
        c.legs[1].set_torque(LegJoint::Knee, -0.8);
        assert_eq!(c.legs[1].hip_pitch, law.torque(&s.legs[1].hip_pitch));
        assert_eq!(c.evaluated_on(&s), c, "on its own sensors nothing changes");
        let mut later = s;
        later.legs[1].hip_pitch = JointReading {
            angle: -0.6,
            rate: -2.0,
        };
        later.legs[1].knee.angle = 1.0;
        let held = c.evaluated_on(&later);
        // 8·(−0.7 + 0.6) + 0.25·2 + 0.1 = −0.2: the spring–damper on the fresh reading, not the old torque.
        assert!(
            (held.legs[1].hip_pitch - -0.2).abs() < 1e-12,
            "{}",
            held.legs[1].hip_pitch
        );
        assert_ne!(held.legs[1].hip_pitch, c.legs[1].hip_pitch);
        assert_eq!(held.legs[1].knee, -0.8, "a bare torque is held as it was");
        assert_eq!(held.legs[1].laws, c.legs[1].laws);
        assert_eq!(
            held.legs[0].hip_pitch, 0.0,
            "passive joints stay without torque"
        );
    }

    #[test]
    fn reflex_flags_round_trip() {
        let mut flags = ReflexFlags::default();
        flags.insert(Reflex::CrossedFlexor);
        flags.insert(Reflex::StretchReflex);
        let set: Vec<_> = flags.iter().collect();
        assert_eq!(set, vec![Reflex::StretchReflex, Reflex::CrossedFlexor]);
        assert!(!flags.contains(Reflex::FlexorReflex));
    }

    #[test]
    fn sensors_serialize_by_value() {
        let mut s = Sensors {
            time: 0.25,
            ..Default::default()
        };
        s.legs[Leg::RH.index()].knee.angle = 0.61;
        let text = serde_json::to_string(&s).unwrap();
        let back: Sensors = serde_json::from_str(&text).unwrap();
        assert_eq!(back, s);
    }
}
