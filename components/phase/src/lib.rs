//! Four decoupled phase oscillators with local load feedback (seed 004 eq. 2.1, appendix B):
//!
//! dφ_i/dt = ω − σ N_i cos φ_i, no coupling between legs;
//! foot target (appendix B): sagittal X_i = −B cos φ_i, lateral Y_i = A sin φ_i in swing (sin φ_i ≥ 0) and
//! A' sin φ_i in stance, Y positive away from the body; inverse kinematics of the rigid leg to its hip pitch and
//! hip roll angles, a PD servo on each.
//!
//! The paper's leg is rigid (0.16 m, no knee); servo 1 swings it along the body axis, servo 2 across it (App. A.2).
//! So the swing abducts the leg, lifting the foot by L − sqrt(L² − A²) and carrying it 0.09 m outward (L the reach
//! from the hip axes to the foot pad's centre, 0.15 m: 0.030 m; the paper's point foot 0.16 m down would lift 0.028 m),
//! and the stance draws the foot 0.03 m in under the body: a leg that presses its foot inward pushes the trunk
//! toward its own side, which is how a leg's stance shifts load between the others (the physical interlimb
//! communication the paper is about).
//!
//! Scaling: the paper's table gives ω = 0.04 and σ = 0.0052 /N "per s", its text ω = 0.4 rad/s; neither is a
//! period in seconds that fits its Fig. 3 (157 s and 16 s unloaded). What shapes the gait is the ratio ω/σ, the
//! load at which a leg late in stance stalls: Table 1's 7.7 N, about half the 1.6 kg robot's weight, is consistent
//! with the paper's own duty factors (0.64 at ω, 0.56 at 1.5 ω; components/NOTEBOOK.md, "Reading Table 1"), the
//! text's 0.4 with Table 1's σ is not. We choose the time scale so that the unloaded period is 1 s, ω = 2π rad/s,
//! and set σ for the stall load (see `PhaseParams::owaki`). The upper-level speed command multiplies ω (1 =
//! nominal; 1.5 = the paper's 0.4 → 0.6 rad/s experiment; 0 = stand).
//!
//! The paper's X axis points backward (the foot must advance while swinging, φ from 0 to π), so the forward
//! target is −B cos φ.

use serde::{Deserialize, Serialize};
use spinal_msgs::{
    Commands, CpgState, Leg, LegCommand, LegJoint, Sensors, ServoLaw, SpringDamperState,
};
use spinal_params::{Key, KeyError};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseParams {
    /// ω at speed command 1, rad/s.
    pub omega: f64,
    /// σ, rad/(s N).
    pub sigma: f64,
    /// The local load feedback −σ N cos φ; off, every leg runs at ω.
    pub load_feedback: bool,
    /// A: the foot's lateral excursion away from the body in swing, m.
    pub swing_amplitude: f64,
    /// A': the foot's lateral excursion toward the body in stance, m.
    pub stance_amplitude: f64,
    /// B: fore–aft amplitude, m.
    pub stride_amplitude: f64,
    /// The rigid leg's reach from the hip axes to the centre of its round foot pad, m. The point of the pad on the
    /// ground lies straight below that centre whatever the leg's tilt, so this, not the hip-to-sole length, puts
    /// the foot at App. B's (X, Y).
    pub leg_length: f64,
    pub initial_phase: [f64; 4],
    /// Hip pitch servo (servo 1), N m/rad and N m s/rad.
    pub hip_gain: f64,
    pub hip_d_gain: f64,
    /// Hip roll servo (servo 2), N m/rad and N m s/rad.
    pub roll_gain: f64,
    pub roll_d_gain: f64,
    /// Both servos' torque limit, N m.
    pub hip_torque_limit: f64,
    /// Longest integration sub-step, s.
    pub max_substep: f64,
}

impl PhaseParams {
    /// Owaki's robot, scaled as stated in the crate docs.
    pub fn owaki() -> Self {
        let omega = 2.0 * std::f64::consts::PI;
        Self {
            omega,
            // The paper's ratio ω/σ = 7.7 N stalls a leg only under about half the weight, which predicts the
            // paper's duty factors; on this plant, whose feet land early and carry weight in the swing, it gives
            // oscillator duties of 0.45–0.60 and loses E20's fore-load order. σ = 1.25 (ω/σ = 5.0 N, a third of
            // the weight) came from the search that tuned the servo gains below (components/PROVENANCE.md).
            sigma: 1.25, // tuned (paper ratio: ω·0.0052/0.04 = 0.817)
            load_feedback: true,
            swing_amplitude: 0.09,
            stance_amplitude: 0.03,
            stride_amplitude: 0.04,
            // The paper's leg is 0.16 m (§2), hip to sole; robots/owaki puts the 0.01 m foot sphere's centre 0.15 m
            // from the hip axes. With 0.16 here the feet reached only 15/16 of App. B's target (Y 0.084 m at A =
            // 0.09 m, X 0.0375 m at B = 0.04 m) and the swing lifted the foot 25.9 mm, not the 30.0 mm of Y = A.
            leg_length: 0.15,
            initial_phase: [0.0; 4],
            // KRS-HV position servos, stiff: a leg must carry its foot out and in against the load on it. At the
            // 4.5 N m/rad of the prismatic-leg model the rolled legs lagged their targets by 0.1 rad; the two
            // stiffnesses came from runner/examples/tune.rs (components/PROVENANCE.md, "Owaki phase oscillators").
            hip_gain: 13.0,  // tuned
            roll_gain: 25.8, // tuned
            // Critical damping of the swinging leg, D = 2 sqrt(K I), with the URDF's inertias about the hip axes
            // (pitch: bracket and leg, 2.9e-4 kg m²; roll: leg, 2.25e-4 kg m²). The PD runs at the 1 ms control
            // period, so D·h/I must stay well below 1: the searched 0.38 / 0.21 (1.3 / 0.93) made an unloaded
            // swing leg's pitch servo chatter between ±1.4 N m every step (issue 7).
            hip_d_gain: 0.12,
            roll_d_gain: 0.15,
            hip_torque_limit: 1.4,
            max_substep: 0.001,
        }
    }

    pub fn validate(&self, key: &Key) -> Result<(), KeyError> {
        key.non_negative("omega", self.omega)?;
        key.non_negative("sigma", self.sigma)?;
        key.positive("swing_amplitude", self.swing_amplitude)?;
        key.non_negative("stance_amplitude", self.stance_amplitude)?;
        key.require(
            "stance_amplitude",
            self.stance_amplitude < self.swing_amplitude,
            format!(
                "must be < swing_amplitude (A' < A), got {}",
                self.stance_amplitude
            ),
        )?;
        key.non_negative("stride_amplitude", self.stride_amplitude)?;
        key.positive("leg_length", self.leg_length)?;
        key.require(
            "swing_amplitude",
            self.swing_amplitude < self.leg_length,
            format!(
                "must be < leg_length = {}, got {}",
                self.leg_length, self.swing_amplitude
            ),
        )?;
        for (i, phi) in self.initial_phase.iter().enumerate() {
            key.finite(&format!("initial_phase[{i}]"), *phi)?;
        }
        key.non_negative("hip_gain", self.hip_gain)?;
        key.non_negative("hip_d_gain", self.hip_d_gain)?;
        key.non_negative("roll_gain", self.roll_gain)?;
        key.non_negative("roll_d_gain", self.roll_d_gain)?;
        key.positive("hip_torque_limit", self.hip_torque_limit)?;
        key.positive("max_substep", self.max_substep)
    }

    /// Foot target (forward, lateral away from the body) relative to the hip, m (appendix B).
    pub fn foot_target(&self, phi: f64) -> (f64, f64) {
        let s = phi.sin();
        let lateral = if s >= 0.0 {
            self.swing_amplitude * s
        } else {
            self.stance_amplitude * s
        };
        (-self.stride_amplitude * phi.cos(), lateral)
    }

    /// Hip pitch (toe forward +) and hip roll (toe left +) that put the foot of the rigid leg of `leg_length` at
    /// `forward` ahead of the hip and `outward` away from the body, on the `leg`'s side. The roll axis rides on the
    /// pitch joint and both pass through the hip, so the foot sits at
    /// (L cos α sin θ, L sin α, −L cos α cos θ): α from the lateral reach, then θ in the leg's tilted plane, whose
    /// sagittal projection is L cos α = sqrt(L² − Y²) long.
    pub fn inverse_kinematics(&self, leg: Leg, forward: f64, outward: f64) -> (f64, f64) {
        let l = self.leg_length;
        let left = if leg.is_right() { -outward } else { outward };
        let roll = (left / l).clamp(-1.0, 1.0).asin();
        let sagittal = l * roll.cos();
        let pitch = (forward / sagittal).clamp(-1.0, 1.0).asin();
        (pitch, roll)
    }
}

/// The four phases, serializable by value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseOscillators {
    pub time: f64,
    /// φ_i in [0, 2π).
    pub phase: [f64; 4],
}

impl PhaseOscillators {
    pub fn new(p: &PhaseParams) -> Self {
        Self {
            time: 0.0,
            phase: p.initial_phase.map(|x| x.rem_euclid(std::f64::consts::TAU)),
        }
    }

    /// Advances the phases over `dt` with the loads N_i held, by RK4 sub-steps; `speed` scales ω.
    pub fn advance(&mut self, p: &PhaseParams, load: [f64; 4], speed: f64, dt: f64) {
        if dt <= 0.0 {
            return;
        }
        let omega = p.omega * speed.max(0.0);
        let n = (dt / p.max_substep).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        for (phase, load_i) in self.phase.iter_mut().zip(load) {
            let n_i = if p.load_feedback {
                load_i.max(0.0)
            } else {
                0.0
            };
            let f = |phi: f64| omega - p.sigma * n_i * phi.cos();
            let mut phi = *phase;
            for _ in 0..n {
                let k1 = f(phi);
                let k2 = f(phi + 0.5 * h * k1);
                let k3 = f(phi + 0.5 * h * k2);
                let k4 = f(phi + h * k3);
                phi += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            }
            *phase = phi.rem_euclid(std::f64::consts::TAU);
        }
        self.time += dt;
    }

    pub fn state(&self) -> CpgState {
        CpgState {
            time: self.time,
            phase: self.phase,
            ..Default::default()
        }
    }

    /// The two servos' laws toward the current foot targets (the position servos' PD, no feedforward), and their
    /// torques on `s`.
    pub fn commands(&self, p: &PhaseParams, s: &Sensors) -> Commands {
        let legs = std::array::from_fn(|i| {
            let (fwd, out) = p.foot_target(self.phase[i]);
            let (pitch, roll) = p.inverse_kinematics(Leg::ALL[i], fwd, out);
            let l = &s.legs[i];
            let servo = |target: f64, stiffness: f64, damping: f64| ServoLaw {
                feedforward: 0.0,
                target,
                stiffness,
                damping,
                limit: p.hip_torque_limit,
            };
            let mut cmd = LegCommand {
                state: if self.phase[i].sin() >= 0.0 {
                    SpringDamperState::A
                } else {
                    SpringDamperState::C
                },
                ..Default::default()
            };
            cmd.set(
                LegJoint::HipPitch,
                servo(pitch, p.hip_gain, p.hip_d_gain),
                &l.hip_pitch,
            );
            cmd.set(
                LegJoint::HipRoll,
                servo(roll, p.roll_gain, p.roll_d_gain),
                &l.hip_roll,
            );
            cmd
        });
        Commands {
            time: s.time,
            legs,
            events: Default::default(),
        }
    }
}

/// The legs' loads N_i from the sensors, in [`Leg::ALL`] order.
pub fn loads(s: &Sensors) -> [f64; 4] {
    Leg::ALL.map(|l| s.leg(l).foot_load)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    #[test]
    fn unloaded_oscillators_run_at_omega_and_loaded_ones_stall_late_in_stance() {
        let p = PhaseParams::owaki();
        let mut o = PhaseOscillators::new(&p);
        for _ in 0..500 {
            o.advance(&p, [0.0; 4], 1.0, 0.001);
        }
        assert!(
            (o.phase[0] - PI).abs() < 1e-9,
            "half a period in 0.5 s: {}",
            o.phase[0]
        );
        // A load above ω/σ = 5.0 N holds a leg at the stable point φ = 2π − acos(ω/σN) late in stance…
        let mut o = PhaseOscillators {
            time: 0.0,
            phase: [1.5 * PI; 4],
        };
        let n = 12.0;
        for _ in 0..5000 {
            o.advance(&p, [n, 0.0, n, 5.0], 1.0, 0.001);
        }
        let stall = TAU - (p.omega / (p.sigma * n)).acos();
        assert!(
            (o.phase[0] - stall).abs() < 1e-6,
            "{} vs {stall}",
            o.phase[0]
        );
        // …an unloaded leg keeps going, a light load only slows it.
        assert!((o.phase[1] - o.phase[0]).abs() > 0.1);
        assert!(o.phase[3] != o.phase[0]);
        // No coupling: leg 1's phase does not depend on the others' loads.
        let mut a = PhaseOscillators {
            time: 0.0,
            phase: [0.3; 4],
        };
        let mut b = a;
        a.advance(&p, [0.0, 3.0, 0.0, 0.0], 1.0, 0.01);
        b.advance(&p, [20.0, 3.0, 20.0, 20.0], 1.0, 0.01);
        assert_eq!(a.phase[1], b.phase[1]);
        // ω → 0 stops an unloaded leg.
        let mut c = PhaseOscillators {
            time: 0.0,
            phase: [1.0; 4],
        };
        c.advance(&p, [0.0; 4], 0.0, 1.0);
        assert_eq!(c.phase[0], 1.0);
    }

    #[test]
    fn foot_trajectory_swings_forward_and_out_and_pushes_back_under_the_body() {
        let p = PhaseParams::owaki();
        let (x0, y0) = p.foot_target(0.0);
        let (xs, ys) = p.foot_target(0.5 * PI);
        let (x1, _) = p.foot_target(PI);
        let (xst, yst) = p.foot_target(1.5 * PI);
        assert!(x0 < 0.0 && x1 > 0.0, "swing moves the foot forward");
        assert!((ys - 0.09).abs() < 1e-12 && y0.abs() < 1e-12);
        assert!((yst + 0.03).abs() < 1e-12 && xst.abs() < 1e-12);
        assert!(xs.abs() < 1e-12);
        // Mid-swing the leg abducts by asin(A / L) (0.64 rad): toe left for a left leg, right for a right one…
        let (pitch, roll) = p.inverse_kinematics(Leg::LF, xs, ys);
        assert!(pitch.abs() < 1e-12);
        let l = p.leg_length;
        assert!((roll - (0.09 / l).asin()).abs() < 1e-12, "{roll}");
        let (_, roll_right) = p.inverse_kinematics(Leg::RH, xs, ys);
        assert_eq!(roll_right, -roll);
        // …and mid-stance it adducts, the foot under the body.
        let (_, roll) = p.inverse_kinematics(Leg::LH, xst, yst);
        assert!((roll + (0.03 / l).asin()).abs() < 1e-12, "{roll}");
        // Fore–aft the leg pitches: the foot 0.04 m ahead is asin(0.04 / L) forward.
        let (pitch, roll) = p.inverse_kinematics(Leg::RF, 0.04, 0.0);
        assert!((pitch - (0.04 / l).asin()).abs() < 1e-12 && roll == 0.0);
        let (pitch, _) = p.inverse_kinematics(Leg::LF, -0.04, 0.09);
        assert!(
            pitch < -(0.04 / l).asin(),
            "an abducted leg pitches further for the same X"
        );
    }

    /// The angles put the foot where App. B asks, by the forward kinematics of the URDF's chain (hip pitch about
    /// −y, then hip roll about +x through the same point, rigid leg along −z).
    #[test]
    fn inverse_kinematics_inverts_the_legs_forward_kinematics() {
        let p = PhaseParams::owaki();
        let l = p.leg_length;
        for leg in Leg::ALL {
            for k in 0..64 {
                let phi = k as f64 * TAU / 64.0;
                let (x, out) = p.foot_target(phi);
                let (pitch, roll) = p.inverse_kinematics(leg, x, out);
                // Rx(roll) (0, 0, −L) = (0, L sin roll, −L cos roll); then about −y by pitch.
                let (y, z0) = (l * roll.sin(), -l * roll.cos());
                let fx = -z0 * pitch.sin();
                let fz = z0 * pitch.cos();
                let side = if leg.is_right() { -1.0 } else { 1.0 };
                assert!((fx - x).abs() < 1e-12, "{leg:?} φ={phi}: x {fx} vs {x}");
                assert!(
                    (side * y - out).abs() < 1e-12,
                    "{leg:?} φ={phi}: y {y} vs {out}"
                );
                assert!(fz < -0.1, "the foot stays below the hip: {fz}");
            }
        }
    }
}
