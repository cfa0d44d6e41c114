//! The reflex layer: from `Sensors_k`, `Attitude_k` and the CPG output to `Commands_k` (DESIGN.md §3).
//!
//! Per leg it runs the virtual spring–damper state machine (or Patrush's oscillator torque) and the discrete
//! reflexes on their [`ReflexTimer`]s, and commands each joint by a [`ServoLaw`]: the spring–damper's target,
//! stiffness and damping, the reflexes' torques as its feedforward, the torque limit. Its torques are those laws on
//! this period's sensors.

use serde::{Deserialize, Serialize};
use spinal_msgs::{
    Attitude, Commands, CpgState, Events, Leg, LegCommand, LegJoint, LegSensors, OscillatorState,
    Reflex, ReflexFlags, Sensors, ServoLaw, SpringDamperState, UpperLevel,
};

use crate::params::{
    CorrectiveStepping, GirdleSpringDamper, OscillatorTorqueParams, ReflexParams, SpeedCommand,
    SpringDamperParams,
};
use crate::timing::ReflexTimer;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LegReflexState {
    pub state: SpringDamperState,
    /// θ_{C→A}, the hip angle when the leg last left C.
    pub theta_lift_off: f64,
    /// The foot has touched the ground since the leg entered C.
    pub contact_since_stance: bool,
    /// The leg entered C at foot contact while its CPG still swings (`touchdown_stance`) and the extensor has
    /// not yet turned on: the flexor's y > 0 is the old swing's, not a new one.
    #[serde(default)]
    pub touchdown_stance: bool,
    pub was_contact: bool,
    pub stretch: ReflexTimer,
    pub flexor: ReflexTimer,
    pub stumble: ReflexTimer,
    /// φ_stmbl, the knee angle when the stumble was detected.
    pub stumble_knee: f64,
    pub sideways: ReflexTimer,
    pub corrective: ReflexTimer,
    pub crossed_flexor: ReflexTimer,
    /// ĥ_s of seed 001 eq. 10 while the crossed flexor reflex is active.
    pub crossed_flexor_height: f64,
}

impl Default for LegReflexState {
    /// A leg at rest in C: it has not landed from a swing, so it has nothing to miss. (The corrective stepping
    /// reflex looks for a landing without contact, seed 001 §3.4.3; at t = 0 a standing foot may not have closed
    /// its switch yet, and that is no lost ground.)
    fn default() -> Self {
        Self {
            state: SpringDamperState::default(),
            theta_lift_off: 0.0,
            contact_since_stance: true,
            touchdown_stance: false,
            was_contact: false,
            stretch: ReflexTimer::default(),
            flexor: ReflexTimer::default(),
            stumble: ReflexTimer::default(),
            stumble_knee: 0.0,
            sideways: ReflexTimer::default(),
            corrective: ReflexTimer::default(),
            crossed_flexor: ReflexTimer::default(),
            crossed_flexor_height: 0.0,
        }
    }
}

/// The reflex layer's whole state, serializable by value.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReflexLayer {
    pub legs: [LegReflexState; 4],
    /// Estimated forward speed v, m/s.
    pub speed: f64,
    /// The ground's slope as the corrective stepping reflex reads it: the body's pitch (papers' sign) low-passed
    /// over `corrective_stepping.slope_time`, from the first period's pitch; `None` while that time is 0.
    #[serde(default)]
    pub slope_pitch: Option<f64>,
}

/// Which discrete reflexes are active on a leg, for this period's torques.
#[derive(Clone, Copy, Debug, Default)]
struct Active {
    stretch: bool,
    flexor: bool,
    stumble: bool,
    sideways: bool,
    corrective: bool,
    crossed_flexor: bool,
}

/// One period's inputs, and what every stage of [`ReflexLayer::step`] reads of them.
struct Period<'a> {
    p: &'a ReflexParams,
    s: &'a Sensors,
    a: &'a Attitude,
    /// The estimated forward speed v, not below 0.
    v: f64,
    /// The leg's CPG swings: y > 0.
    swing: [bool; 4],
    vestibulospinal: bool,
    /// θ̂_csr, the hip angle of a normal landing that the corrective stepping reflex tests and holds (seed 001 eq. 8).
    theta_csr: f64,
}

/// One leg's share of a period, for its servo laws.
struct LegPeriod<'a> {
    leg: Leg,
    ls: &'a LegSensors,
    st: &'a LegReflexState,
    act: Active,
    swing: bool,
    /// The vestibulospinal reflex's change to the stance knee target.
    stance_knee_offset: f64,
    /// The muscle stiffness model's factor on the stance knee stiffness.
    knee_stiffness: f64,
}

impl ReflexLayer {
    /// True while the corrective stepping reflex holds a leg: the CPG's corrective stepping response reads it.
    pub fn corrective_stepping_active(&self, leg: Leg) -> bool {
        self.legs[leg.index()].corrective.active
    }

    fn estimate_speed(&mut self, p: &ReflexParams, s: &Sensors, a: &Attitude, dt: f64) {
        let mut sum = 0.0;
        let mut n = 0;
        for l in &s.legs {
            if l.foot_contact {
                let h = p.geometry.hip_toe_height(l.hip_pitch.angle, l.knee.angle);
                // A planted foot: the leg's angle to the vertical (θ + pitch) falls at v / h.
                sum += -h * (l.hip_pitch.rate + a.pitch_rate);
                n += 1;
            }
        }
        if n > 0 && dt > 0.0 {
            low_pass(
                &mut self.speed,
                sum / n as f64,
                p.speed_estimate.time_constant,
                dt,
            );
        }
    }

    fn estimate_slope(&mut self, cs: &CorrectiveStepping, a: &Attitude, dt: f64) {
        if cs.slope_time <= 0.0 {
            // Switched off (or never on): no estimate, not a stale one.
            self.slope_pitch = None;
            return;
        }
        let pitch = a.paper_pitch();
        low_pass(
            self.slope_pitch.get_or_insert(pitch),
            pitch,
            cs.slope_time,
            dt,
        );
    }

    pub fn step(
        &mut self,
        p: &ReflexParams,
        s: &Sensors,
        a: &Attitude,
        cpg: &CpgState,
        upper: &UpperLevel,
        dt: f64,
    ) -> Commands {
        self.estimate_speed(p, s, a, dt);
        self.estimate_slope(&p.corrective_stepping, a, dt);
        let k = Period {
            p,
            s,
            a,
            v: self.speed.max(0.0),
            swing: std::array::from_fn(|i| cpg.legs[i].y > 0.0),
            vestibulospinal: p.vestibulospinal_reflex.enabled && a.vestibulospinal_active,
            theta_csr: theta_csr(&p.corrective_stepping, a, self.slope_pitch),
        };
        let touchdown = self.touchdowns(s);
        let swing_ended = self.advance_states(&k);
        let active = self.fire_reflexes(&k, &touchdown, &swing_ended);
        let (mut legs, mut events) = self.servo_laws(&k, cpg, upper, &active);
        add_torque_reflexes(&k, &active, &mut legs, &mut events);
        for (cmd, ls) in legs.iter_mut().zip(&s.legs) {
            cmd.evaluate(ls);
        }
        Commands {
            time: s.time,
            legs,
            events,
        }
    }

    /// The feet that touch the ground this period and did not the last.
    fn touchdowns(&mut self, s: &Sensors) -> [bool; 4] {
        std::array::from_fn(|i| {
            let st = &mut self.legs[i];
            let touchdown = s.legs[i].foot_contact && !st.was_contact;
            st.was_contact = s.legs[i].foot_contact;
            touchdown
        })
    }

    /// The spring–damper's state machine; true for the legs whose swing ended this period.
    fn advance_states(&mut self, k: &Period) -> [bool; 4] {
        let p = k.p;
        // State machine (seed 003 §3.4): C→A on y > 0, A→B when the hip reaches its A target, A/B→C on y ≤ 0;
        // with `touchdown_stance` also B→C at foot contact, and that stance lasts until the extensor has turned
        // on and off again, or until the foot leaves the ground while the flexor still holds.
        let mut swing_ended = [false; 4];
        for leg in Leg::ALL {
            let i = leg.index();
            let ls = &k.s.legs[i];
            let swing = k.swing[i];
            let st = &mut self.legs[i];
            let girdle = p.spring_damper.as_ref().map(|sd| girdle_of(sd, leg));
            let lands = p
                .spring_damper
                .is_some_and(|sd| sd.touchdown_stance.applies(leg.is_fore()))
                && ls.foot_contact;
            if !swing {
                st.touchdown_stance = false;
            }
            match st.state {
                SpringDamperState::C if swing && !(st.touchdown_stance && ls.foot_contact) => {
                    st.state = SpringDamperState::A;
                    st.theta_lift_off = ls.hip_pitch.angle;
                    st.touchdown_stance = false;
                }
                SpringDamperState::A | SpringDamperState::B if !swing => {
                    st.state = SpringDamperState::C;
                    st.contact_since_stance = false;
                    swing_ended[i] = true;
                }
                SpringDamperState::B if lands => {
                    st.state = SpringDamperState::C;
                    st.contact_since_stance = false;
                    st.touchdown_stance = true;
                    swing_ended[i] = true;
                }
                SpringDamperState::A => {
                    let target =
                        girdle.map_or(st.theta_lift_off, |g| g.hip_a_factor * st.theta_lift_off);
                    let tolerance = p.spring_damper.map_or(0.0, |sd| sd.a_reach_tolerance);
                    if (ls.hip_pitch.angle - target) * (st.theta_lift_off - target) <= 0.0
                        || (ls.hip_pitch.angle - target).abs() <= tolerance
                    {
                        st.state = SpringDamperState::B;
                    }
                }
                _ => {}
            }
            if ls.foot_contact && st.state == SpringDamperState::C {
                st.contact_since_stance = true;
            }
        }
        swing_ended
    }

    /// The discrete reflexes, each on its timer.
    fn fire_reflexes(
        &mut self,
        k: &Period,
        touchdown: &[bool; 4],
        swing_ended: &[bool; 4],
    ) -> [Active; 4] {
        let (p, s, a) = (k.p, k.s, k.a);
        let time = s.time;
        let mut active = [Active::default(); 4];
        for leg in Leg::ALL {
            let i = leg.index();
            let ls = &s.legs[i];
            let swing = k.swing[i];
            let stumble_stimulus = if ls.toe_contact && swing { 1.0 } else { 0.0 };
            let contra = leg.contralateral().index();
            let st = &mut self.legs[i];
            let act = &mut active[i];
            if p.stretch_reflex.enabled {
                // Seed 000 §3.2: the reflex supports the body at the start of a supporting phase, the load taken
                // over from a swing. A foot that touches the ground while its oscillator still swings (a scuff, or
                // an early landing) is not that yet; if it stays down, the reflex fires when the stance begins.
                let landing = if ls.foot_contact && !swing { 1.0 } else { 0.0 };
                if swing {
                    st.stretch.release();
                }
                act.stretch = st.stretch.update(&p.stretch_reflex.timing, time, landing);
            }
            if p.flexor_reflex.enabled {
                act.flexor = st
                    .flexor
                    .update(&p.flexor_reflex.timing, time, stumble_stimulus);
            }
            if p.stumble_flexor_reflex.enabled {
                let sf = &p.stumble_flexor_reflex;
                act.stumble = st.stumble.update(&sf.timing, time, stumble_stimulus);
                if st.stumble.fired_at(time) {
                    st.stumble_knee = ls.knee.angle;
                    if sf.from_swing_target
                        && let Some(sd) = &p.spring_damper
                    {
                        let swing_knee = p
                            .geometry
                            .knee_for_height(ls.hip_pitch.angle, sd.swing_height);
                        st.stumble_knee = st.stumble_knee.max(swing_knee);
                    }
                } else if sf.release_on_escape && act.stumble && stumble_stimulus <= 0.0 {
                    // Seed 001: once the leg escapes the stumble, the swing target φ̂_s is used again.
                    st.stumble.release();
                    act.stumble = false;
                }
            }
            if p.sideways_stepping.enabled {
                act.sideways = st
                    .sideways
                    .update(&p.sideways_stepping.timing, time, a.roll.abs());
            }
            if p.corrective_stepping.enabled {
                if ls.foot_contact {
                    st.corrective.release();
                }
                let lost = st.state == SpringDamperState::C
                    && !st.contact_since_stance
                    && ls.hip_pitch.angle <= k.theta_csr
                    && ls.knee.angle <= p.corrective_stepping.knee_reference;
                act.corrective = st.corrective.update(
                    &p.corrective_stepping.timing,
                    time,
                    if lost { 1.0 } else { 0.0 },
                );
            }
            if p.crossed_flexor.enabled {
                // The raised swing is for this leg's next swing: the contralateral leg lands while this one is
                // still in stance (in a trot it lifts off just after), so the reflex ends only when that swing
                // does, not while the leg waits in C.
                if swing_ended[i] {
                    st.crossed_flexor.release();
                }
                let usual = p.spring_damper.map_or(0.0, |sd| sd.swing_height);
                let (stimulus, height) = if touchdown[contra] {
                    let o = &s.legs[contra];
                    let h_st = p.geometry.hip_toe_height(o.hip_pitch.angle, o.knee.angle);
                    let h = h_st - p.crossed_flexor.clearance;
                    (usual - h, h)
                } else {
                    (f64::NEG_INFINITY, 0.0)
                };
                act.crossed_flexor =
                    st.crossed_flexor
                        .update(&p.crossed_flexor.timing, time, stimulus);
                if st.crossed_flexor.fired_at(time) {
                    st.crossed_flexor_height = height;
                }
            }
        }
        active
    }

    /// Each joint's servo law: the torque limit, and the spring–damper's (or the oscillator torque's) target,
    /// stiffness, damping and feedforward; with the flags of the reflexes that shape them.
    fn servo_laws(
        &self,
        k: &Period,
        cpg: &CpgState,
        upper: &UpperLevel,
        active: &[Active; 4],
    ) -> ([LegCommand; 4], Events) {
        let p = k.p;
        let lim = &p.torque_limits;
        // The ankle is passive, and these robots have no prismatic leg and no hip roll: those keep the passive
        // law (no torque).
        let limited = |limit: f64| ServoLaw {
            limit,
            ..ServoLaw::default()
        };
        let mut legs = [LegCommand::default(); 4];
        let mut events = Events::default();
        for leg in Leg::ALL {
            let i = leg.index();
            let ls = &k.s.legs[i];
            let l = LegPeriod {
                leg,
                ls,
                st: &self.legs[i],
                act: active[i],
                swing: k.swing[i],
                stance_knee_offset: if k.vestibulospinal && leg.is_fore() {
                    p.vestibulospinal_reflex.fore_knee_gain * k.a.pitch
                } else {
                    0.0
                },
                knee_stiffness: p.muscle_stiffness.factor(ls.knee.angle),
            };
            let flags = &mut events.legs[i];
            let mut cmd = LegCommand {
                state: l.st.state,
                ..Default::default()
            };
            cmd.laws[LegJoint::HipYaw.index()] = limited(lim.hip_yaw);
            cmd.laws[LegJoint::HipPitch.index()] = limited(lim.hip_pitch);
            cmd.laws[LegJoint::Knee.index()] = limited(lim.knee);
            if k.vestibulospinal {
                flags.insert(Reflex::VestibulospinalReflex);
            }
            if let Some(sd) = &p.spring_damper {
                spring_damper_laws(k, sd, upper, &l, &mut cmd, flags);
            } else if let Some(ot) = &p.oscillator_torque {
                oscillator_torque_laws(ot, &cpg.legs[i], &l, &mut cmd);
            }
            if p.muscle_stiffness.enabled && !l.swing && l.knee_stiffness < 1.0 {
                flags.insert(Reflex::MuscleStiffness);
            }
            legs[i] = cmd;
        }
        (legs, events)
    }
}

/// One period of the reflex layer's estimates' first-order lag: `state` moves toward `input` by dt / time_constant
/// of the way (at most all of it).
fn low_pass(state: &mut f64, input: f64, time_constant: f64, dt: f64) {
    *state += (dt / time_constant).min(1.0) * (input - *state);
}

/// θ̂_csr = hip_reference + the body's pitch (seed 001 eq. 8), the pitch taken against the slope estimate when
/// `slope_time` keeps one.
fn theta_csr(cs: &CorrectiveStepping, a: &Attitude, slope_pitch: Option<f64>) -> f64 {
    cs.hip_reference + a.paper_pitch() - slope_pitch.unwrap_or(0.0)
}

/// The virtual spring–damper's springs on the hip pitch, the knee and the hip yaw, by the leg's state.
fn spring_damper_laws(
    k: &Period,
    sd: &SpringDamperParams,
    upper: &UpperLevel,
    l: &LegPeriod,
    cmd: &mut LegCommand,
    flags: &mut ReflexFlags,
) {
    let (p, a, v) = (k.p, k.a, k.v);
    let (leg, st, act) = (l.leg, l.st, l.act);
    let g = speed_commanded(girdle_of(sd, leg), sd.speed_command, upper);
    let spring = |law: &mut ServoLaw, target: f64, stiffness: f64| {
        law.target = target;
        law.stiffness = stiffness;
        law.damping = sd.d_gain;
    };
    let stepping = if p.stepping_reflex.enabled {
        g.hip_b_gain.per_speed * v
    } else {
        0.0
    };
    if p.stepping_reflex.enabled && st.state == SpringDamperState::B && stepping != 0.0 {
        flags.insert(Reflex::SteppingReflex);
    }
    let mut swing_height = sd.swing_height;
    if act.crossed_flexor && st.crossed_flexor_height < swing_height {
        swing_height = st.crossed_flexor_height;
        flags.insert(Reflex::CrossedFlexor);
    }
    let (hip_target, hip_gain, knee_target, knee_gain) = match st.state {
        SpringDamperState::A | SpringDamperState::B => {
            let knee = if act.stumble {
                flags.insert(Reflex::StumbleFlexorReflex);
                st.stumble_knee + p.stumble_flexor_reflex.knee_lift
            } else {
                p.geometry
                    .knee_for_height(l.ls.hip_pitch.angle, swing_height)
            };
            if st.state == SpringDamperState::A {
                (
                    g.hip_a_factor * st.theta_lift_off,
                    g.hip_a_gain,
                    knee,
                    g.knee_ab_gain,
                )
            } else {
                (
                    g.hip_b_target,
                    g.hip_b_gain.constant + stepping,
                    knee,
                    g.knee_ab_gain,
                )
            }
        }
        SpringDamperState::C => {
            let gain = g.hip_c_gain.constant + g.hip_c_gain.per_speed * v;
            let knee_gain = g.knee_c_gain * l.knee_stiffness;
            if act.corrective {
                flags.insert(Reflex::CorrectiveStepping);
                (
                    k.theta_csr,
                    gain,
                    p.corrective_stepping.knee_reference,
                    knee_gain,
                )
            } else {
                let vsr = if k.vestibulospinal {
                    p.vestibulospinal_reflex.hip_gain * a.paper_pitch()
                } else {
                    0.0
                };
                (
                    g.hip_c_target + vsr,
                    gain,
                    g.knee_c_target + l.stance_knee_offset,
                    knee_gain,
                )
            }
        }
    };
    spring(
        &mut cmd.laws[LegJoint::HipPitch.index()],
        hip_target,
        hip_gain,
    );
    spring(
        &mut cmd.laws[LegJoint::Knee.index()],
        knee_target,
        knee_gain,
    );
    let yaw_target = yaw_target(k, &g, upper, l, flags);
    spring(
        &mut cmd.laws[LegJoint::HipYaw.index()],
        yaw_target,
        g.yaw_gain,
    );
}

/// The hip yaw's target: the upper level's turn, and the sideways stepping reflex in swing.
fn yaw_target(
    k: &Period,
    g: &GirdleSpringDamper,
    upper: &UpperLevel,
    l: &LegPeriod,
    flags: &mut ReflexFlags,
) -> f64 {
    let turn = if l.leg.is_fore() {
        upper.turn
    } else {
        -upper.turn
    };
    let mut yaw_target = g.yaw_target + turn;
    if l.act.sideways && l.st.state != SpringDamperState::C {
        // Seed 001 eq. 7 moves each foot outward by δ(leg)·k·roll; outward is −ψ for a right leg and
        // +ψ for a left one, so every foot steps toward the low side: ψ = −k·roll.
        yaw_target += -k.p.sideways_stepping.gain * k.a.roll;
        flags.insert(Reflex::SidewaysStepping);
    }
    yaw_target
}

/// Patrush's laws (seed 000): the oscillator's hip torque, and a knee spring switched by its phase.
fn oscillator_torque_laws(
    ot: &OscillatorTorqueParams,
    o: &OscillatorState,
    l: &LegPeriod,
    cmd: &mut LegCommand,
) {
    cmd.state = if l.swing {
        SpringDamperState::A
    } else {
        SpringDamperState::C
    };
    // Seed 000 §2.1: the hip torque is the oscillator's, open loop (a feedforward without spring).
    cmd.laws[LegJoint::HipPitch.index()].feedforward = ot.hip_gain * (o.u_f - o.u_e);
    let (target, gain) = if l.swing {
        (ot.knee_swing_target, ot.knee_swing_gain)
    } else {
        (
            ot.knee_stance_target + l.stance_knee_offset,
            ot.knee_stance_gain * l.knee_stiffness,
        )
    };
    let knee = &mut cmd.laws[LegJoint::Knee.index()];
    knee.target = target;
    knee.stiffness = gain;
    knee.damping = ot.knee_d_gain;
}

/// The torque reflexes, with their transmission through the reflex network (seed 000 Fig. 6): feedforward.
fn add_torque_reflexes(
    k: &Period,
    active: &[Active; 4],
    legs: &mut [LegCommand; 4],
    events: &mut Events,
) {
    let p = k.p;
    let hip = LegJoint::HipPitch.index();
    let knee = LegJoint::Knee.index();
    for leg in Leg::ALL {
        let i = leg.index();
        let act = active[i];
        if act.stretch {
            legs[i].laws[hip].feedforward -= p.stretch_reflex.hip_torque;
            events.legs[i].insert(Reflex::StretchReflex);
            let d = leg.diagonal().index();
            // Transmitted to the synchronized diagonal leg (Fig. 6a), to support with it: not to a diagonal
            // leg that is swinging, whose swing an extensor torque would only brake.
            if p.stretch_reflex.transmission != 0.0 && !k.swing[d] {
                legs[d].laws[hip].feedforward -=
                    p.stretch_reflex.transmission * p.stretch_reflex.hip_torque;
                events.legs[d].insert(Reflex::StretchReflex);
            }
        }
        if act.flexor {
            legs[i].laws[hip].feedforward += p.flexor_reflex.hip_torque;
            legs[i].laws[knee].feedforward += p.flexor_reflex.knee_torque;
            events.legs[i].insert(Reflex::FlexorReflex);
            if p.crossed_extension.enabled {
                for other in Leg::ALL {
                    if other != leg && k.s.legs[other.index()].foot_contact {
                        legs[other.index()].laws[hip].feedforward -=
                            p.crossed_extension.weight * p.flexor_reflex.hip_torque;
                        events.legs[other.index()].insert(Reflex::CrossedExtension);
                    }
                }
            }
        }
    }
}

fn girdle_of(sd: &SpringDamperParams, leg: Leg) -> GirdleSpringDamper {
    if leg.is_fore() { sd.fore } else { sd.hind }
}

fn speed_commanded(
    mut g: GirdleSpringDamper,
    cmd: SpeedCommand,
    upper: &UpperLevel,
) -> GirdleSpringDamper {
    match cmd {
        SpeedCommand::ThetaStance => g.hip_c_target = upper.speed,
        SpeedCommand::StanceGain => g.hip_c_gain.constant = upper.speed.max(0.0),
        SpeedCommand::None => {}
    }
    g
}
