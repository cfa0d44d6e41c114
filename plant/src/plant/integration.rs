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

    /// Classical fourth order; each trial state's rates come from its kinematics and contacts (the slips moved on
    /// to the trial's time) and the `forward` stage. A divergence in a trial keeps the step's start.
    pub(super) fn integrate_rk4(&mut self, h: f64) -> Result<(), Divergence> {
        let start = self.now.state.clone();
        let floating = self.robot.model.is_floating();
        let rates = |plant: &mut Plant, state: &State, at: f64| -> Result<Derivative, Divergence> {
            plant.now.state = state.clone();
            plant.kin.update(&plant.robot.model, &plant.now.state);
            plant.contact_forces(Slip::Trial(at));
            plant.forward()?;
            Ok(Derivative::of(state, &plant.acc, floating))
        };
        let stages = (|| {
            let k1 = rates(self, &start, 0.0)?;
            let k2 = rates(self, &k1.apply(&start, h / 2.0), h / 2.0)?;
            let k3 = rates(self, &k2.apply(&start, h / 2.0), h / 2.0)?;
            let k4 = rates(self, &k3.apply(&start, h), h)?;
            Ok::<_, Divergence>([k1, k2, k3, k4])
        })();
        let [k1, k2, k3, k4] = match stages {
            Ok(k) => k,
            Err(d) => {
                self.now.state = start;
                self.sense_contacts(Slip::AsSaved);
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
