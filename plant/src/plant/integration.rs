//! Integration: the state moves on by one internal step, by semi-implicit Euler from the stages' acceleration, or by
//! RK4, which runs the contact, actuation and acceleration stages itself at each of its four trial states.

use nalgebra::{UnitQuaternion, Vector3, Vector4};

use super::Plant;
use super::contacts::Slip;
use crate::dynamics::{Acceleration, State};
use crate::error::Divergence;
use crate::spatial::{Motion, angular, linear, spatial};

impl Plant {
    /// Velocities first, then positions with the new velocities; the base orientation by the exact exponential of
    /// the body-frame rate.
    ///
    /// The base's linear velocity is stepped in the world, where a body moving free keeps it. Stepped in body
    /// coordinates, its derivative −ω × v turns it by an explicit Euler step, which lengthens it by a factor
    /// √(1 + (ω h)²) each step: a ball spinning at 10 rad/s on its way sped up 1 % per second at h = 0.2 ms.
    pub(super) fn integrate_semi_implicit(&mut self, h: f64) {
        let s = &mut self.now.state;
        for j in 0..s.q.len() {
            s.qd[j] += self.acc.qdd[j] * h;
            s.q[j] += s.qd[j] * h;
        }
        if !self.robot.model.is_floating() {
            s.twist += self.acc.base * h;
            return;
        }
        let (rate, velocity) = (angular(&s.twist), linear(&s.twist));
        // The origin's own acceleration, world: the twist's derivative plus the turning of the frame it is in.
        let origin_acceleration = s.orientation * (linear(&self.acc.base) + rate.cross(&velocity));
        let velocity = s.orientation * velocity + origin_acceleration * h;
        let rate = rate + angular(&self.acc.base) * h;
        s.position += velocity * h;
        s.orientation *= UnitQuaternion::from_scaled_axis(rate * h);
        s.twist = spatial(rate, s.orientation.inverse() * velocity);
    }

    /// Classical fourth order; each trial state's rates come from its kinematics and contacts and the `forward`
    /// stage. The contacts' elastic slips are part of the state: each trial's from the slip kept at the start
    /// moved on by the previous stage's contact velocity, as its position is, and the step's end from the weighted
    /// four (left in `now.slips` for the step's last contact evaluation). A divergence in a trial keeps the start.
    pub(super) fn integrate_rk4(&mut self, h: f64) -> Result<(), Divergence> {
        let start = self.now.state.clone();
        let start_slips = self.now.slips.clone();
        let kept = self.slips.clone();
        let floating = self.robot.model.is_floating();
        // The trial's slips, from the kept ones moved on by `velocity` over `at`; a sphere not touching at the start
        // begins unstretched wherever it touches.
        let trial_slips = |plant: &mut Plant, velocity: &[Vector3<f64>], at: f64| {
            for (slip, (kept, v)) in plant.now.slips.iter_mut().zip(kept.iter().zip(velocity)) {
                *slip = kept.map(|e| e + v * at);
            }
        };
        let rates = |plant: &mut Plant,
                     state: &State|
         -> Result<(Derivative, Vec<Vector3<f64>>), Divergence> {
            plant.now.state = state.clone();
            plant.kin.update(&plant.robot.model, &plant.now.state);
            plant.contact_forces(Slip::Trial);
            plant.forward()?;
            let derivative = Derivative::of(state, &plant.acc, floating);
            Ok((derivative, plant.contact_velocity.clone()))
        };
        let still = vec![Vector3::zeros(); kept.len()];
        let stages = (|| {
            trial_slips(self, &still, 0.0);
            let (k1, v1) = rates(self, &start)?;
            trial_slips(self, &v1, h / 2.0);
            let (k2, v2) = rates(self, &k1.apply(&start, h / 2.0))?;
            trial_slips(self, &v2, h / 2.0);
            let (k3, v3) = rates(self, &k2.apply(&start, h / 2.0))?;
            trial_slips(self, &v3, h);
            let (k4, v4) = rates(self, &k3.apply(&start, h))?;
            Ok::<_, Divergence>([(k1, v1), (k2, v2), (k3, v3), (k4, v4)])
        })();
        let [(k1, v1), (k2, v2), (k3, v3), (k4, v4)] = match stages {
            Ok(k) => k,
            Err(d) => {
                self.now.state = start;
                self.now.slips = start_slips;
                // The start's evaluation again, on its own inputs.
                self.entries.clone_from(&self.now.entries);
                self.sense_contacts(Slip::Given);
                return Err(d);
            }
        };
        let sum = Derivative::weighted(&[
            (&k1, 1.0 / 6.0),
            (&k2, 1.0 / 3.0),
            (&k3, 1.0 / 3.0),
            (&k4, 1.0 / 6.0),
        ]);
        self.now.state = sum.apply(&start, h);
        let weighted: Vec<Vector3<f64>> = (0..kept.len())
            .map(|k| (v1[k] + (v2[k] + v3[k]) * 2.0 + v4[k]) / 6.0)
            .collect();
        trial_slips(self, &weighted, h);
        Ok(())
    }
}

/// The time derivative of a state, for RK4.
struct Derivative {
    position: Vector3<f64>,
    orientation: Vector4<f64>,
    twist: Motion,
    q: Vec<f64>,
    qd: Vec<f64>,
}

impl Derivative {
    fn of(state: &State, acc: &Acceleration, floating: bool) -> Derivative {
        let (position, orientation) = if floating {
            let w = angular(&state.twist);
            let omega = nalgebra::Quaternion::new(0.0, w.x, w.y, w.z);
            (
                state.orientation * linear(&state.twist),
                (state.orientation.into_inner() * omega).coords * 0.5,
            )
        } else {
            (Vector3::zeros(), Vector4::zeros())
        };
        Derivative {
            position,
            orientation,
            twist: acc.base,
            q: state.qd.clone(),
            qd: acc.qdd.clone(),
        }
    }

    fn weighted(parts: &[(&Derivative, f64)]) -> Derivative {
        let first = parts[0].0;
        let mut sum = Derivative {
            position: Vector3::zeros(),
            orientation: Vector4::zeros(),
            twist: Motion::zeros(),
            q: vec![0.0; first.q.len()],
            qd: vec![0.0; first.qd.len()],
        };
        for (d, w) in parts {
            sum.position += d.position * *w;
            sum.orientation += d.orientation * *w;
            sum.twist += d.twist * *w;
            for j in 0..sum.q.len() {
                sum.q[j] += d.q[j] * w;
                sum.qd[j] += d.qd[j] * w;
            }
        }
        sum
    }

    fn apply(&self, state: &State, h: f64) -> State {
        let coords = state.orientation.into_inner().coords + self.orientation * h;
        State {
            position: state.position + self.position * h,
            orientation: UnitQuaternion::from_quaternion(nalgebra::Quaternion::from(coords)),
            twist: state.twist + self.twist * h,
            q: state
                .q
                .iter()
                .zip(&self.q)
                .map(|(q, d)| q + d * h)
                .collect(),
            qd: state
                .qd
                .iter()
                .zip(&self.qd)
                .map(|(q, d)| q + d * h)
                .collect(),
        }
    }
}
