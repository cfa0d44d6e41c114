//! Contact springs: a Hunt–Crossley normal force that never pulls, and a tangential spring–damper on the contact's
//! elastic slip, limited by the Coulomb cone (the slip beyond the cone is plastic: the spring keeps only what the cone
//! allows).
//!
//! The tangential spring's stretch is a state of its own, integrated from the velocity of the material point at the
//! contact ([`stretched`]), not the distance from where the contact began. A sphere that rolls without slipping
//! moves its deepest point but not its material point there, and a turning normal moves the deepest point around a
//! sphere that has not moved: neither is slip, and neither stretches the spring.

use nalgebra::{Matrix3, Vector3};

use crate::terrain::{Material, Touch};

/// The force one contact sphere receives in one evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ContactForce {
    /// Whether the sphere overlaps the terrain.
    pub active: bool,
    /// Application point (the sphere's deepest point), world.
    pub point: Vector3<f64>,
    /// Terrain normal, world.
    pub normal: Vector3<f64>,
    pub depth: f64,
    /// Magnitude of the normal force, N.
    pub normal_force: f64,
    /// Total force on the robot, world, N.
    pub force: Vector3<f64>,
    /// The tangential force sits on the friction cone.
    pub slipping: bool,
    /// −∂force/∂velocity of the contact point, world (N s/m): what the plant's implicit damping step needs. The
    /// Hunt–Crossley normal part k λ δ n nᵀ and the tangential damper, scaled down with the force on the cone.
    #[serde(skip)]
    pub damping: Matrix3<f64>,
}

/// The elastic slip after `elapsed` more seconds of the contact point moving with `velocity` (its material point,
/// world), from the slip `kept` by the latest evaluation; a contact that begins starts unstretched.
pub fn stretched(
    kept: Option<Vector3<f64>>,
    velocity: &Vector3<f64>,
    elapsed: f64,
) -> Vector3<f64> {
    kept.map_or_else(Vector3::zeros, |slip| slip + velocity * elapsed)
}

/// Contact force of a sphere whose material point at the contact moves with `velocity`, its tangential spring
/// stretched by the elastic `slip` (world; only its part in the tangent plane counts). The returned value is the
/// slip to keep: the same, or on the cone the spring's share of the cone's force.
pub fn contact_force(
    material: &Material,
    touch: Option<Touch>,
    center: &Vector3<f64>,
    radius: f64,
    velocity: &Vector3<f64>,
    slip: Vector3<f64>,
) -> (ContactForce, Option<Vector3<f64>>) {
    let Some(touch) = touch else {
        return (ContactForce::default(), None);
    };
    let n = touch.normal;
    let point = center - n * radius;
    let normal_speed = velocity.dot(&n);
    let penetration_rate = -normal_speed;
    let normal_force =
        (material.stiffness * touch.depth * (1.0 + material.damping * penetration_rate)).max(0.0);
    let slip_t = slip - n * slip.dot(&n);
    let velocity_t = velocity - n * normal_speed;
    let mut tangential =
        -slip_t * material.tangential_stiffness - velocity_t * material.tangential_damping;
    let limit = material.friction * normal_force;
    let magnitude = tangential.norm();
    let mut slipping = false;
    let mut kept = slip_t;
    let mut cone_scale = 1.0;
    if magnitude > limit {
        slipping = true;
        cone_scale = if magnitude > 0.0 {
            limit / magnitude
        } else {
            0.0
        };
        tangential *= cone_scale;
        // The slip beyond the cone is plastic: the spring alone keeps the force on the cone.
        kept = -tangential / material.tangential_stiffness;
    }
    let force = n * normal_force + tangential;
    let normal_projection = n * n.transpose();
    let normal_damping = if normal_force > 0.0 {
        material.stiffness * touch.depth * material.damping
    } else {
        0.0
    };
    let damping = normal_projection * normal_damping
        + (Matrix3::identity() - normal_projection) * (material.tangential_damping * cone_scale);
    (
        ContactForce {
            active: true,
            point,
            normal: n,
            depth: touch.depth,
            normal_force,
            force,
            slipping,
            damping,
        },
        Some(kept),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(depth: f64) -> Option<Touch> {
        touch_along(depth, Vector3::z())
    }

    fn touch_along(depth: f64, normal: Vector3<f64>) -> Option<Touch> {
        Some(Touch { depth, normal })
    }

    const UNSTRETCHED: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0);

    #[test]
    fn normal_force_never_pulls_and_damping_vanishes_at_zero_depth() {
        let m = Material::default();
        let c = Vector3::new(0.0, 0.0, 0.009);
        let (f, _) = contact_force(
            &m,
            touch(0.001),
            &c,
            0.01,
            &Vector3::new(0.0, 0.0, 10.0),
            UNSTRETCHED,
        );
        assert_eq!(f.normal_force, 0.0, "separating fast: no pulling");
        let (slow, _) = contact_force(&m, touch(0.001), &c, 0.01, &Vector3::zeros(), UNSTRETCHED);
        assert!((slow.normal_force - m.stiffness * 0.001).abs() < 1e-9);
        let (pressing, _) = contact_force(
            &m,
            touch(1e-12),
            &c,
            0.01,
            &Vector3::new(0.0, 0.0, -1.0),
            UNSTRETCHED,
        );
        assert!(pressing.normal_force < 1e-6);
    }

    #[test]
    fn sticks_inside_the_cone_and_slides_on_it() {
        let m = Material::default();
        let c = Vector3::new(0.0, 0.0, 0.009);
        let still = Vector3::zeros();
        let (_, kept) = contact_force(&m, touch(0.001), &c, 0.01, &still, UNSTRETCHED);
        // 0.1 mm of slip in 1 ms.
        let small = stretched(kept, &Vector3::new(0.1, 0.0, 0.0), 1e-3);
        let (f, kept) = contact_force(&m, touch(0.001), &c, 0.01, &still, small);
        assert!(!f.slipping && kept == Some(small));
        assert!((f.force.x + m.tangential_stiffness * 1e-4).abs() < 1e-9);
        let far = stretched(kept, &Vector3::new(50.0, 0.0, 0.0), 1e-3);
        let (f, moved) = contact_force(&m, touch(0.001), &c, 0.01, &still, far);
        assert!(f.slipping);
        assert!((f.force.x.abs() - m.friction * f.normal_force).abs() < 1e-9);
        // The slip kept makes the spring alone give the force on the cone.
        let (again, _) = contact_force(&m, touch(0.001), &c, 0.01, &still, moved.unwrap());
        assert!((again.force.x - f.force.x).abs() < 1e-9);
    }

    #[test]
    fn a_turning_normal_stretches_nothing() {
        let m = Material::default();
        let c = Vector3::new(0.0, 0.0, 0.009);
        let still = Vector3::zeros();
        let (_, kept) = contact_force(&m, touch(0.001), &c, 0.01, &still, UNSTRETCHED);
        // The same sphere, unmoved, now touching a face turned 30° (a toe sliding into a corner).
        let turned = Vector3::new(-0.5, 0.0, 3f64.sqrt() / 2.0);
        let slip = stretched(kept, &still, 1e-3);
        let (f, _) = contact_force(&m, touch_along(0.001, turned), &c, 0.01, &still, slip);
        let tangential = f.force - turned * f.normal_force;
        assert!(tangential.norm() < 1e-12, "tangential force {tangential}");
    }

    #[test]
    fn only_the_slip_in_the_tangent_plane_pulls() {
        let m = Material::default();
        let c = Vector3::new(0.0, 0.0, 0.009);
        let slip = Vector3::new(1e-5, 0.0, 1e-3);
        let (f, kept) = contact_force(&m, touch(0.001), &c, 0.01, &Vector3::zeros(), slip);
        assert!(!f.slipping);
        assert_eq!(kept, Some(Vector3::new(1e-5, 0.0, 0.0)));
        assert!((f.force.x + m.tangential_stiffness * 1e-5).abs() < 1e-12);
    }

    #[test]
    fn damping_is_minus_the_force_derivative_in_velocity() {
        let m = Material::default();
        let c = Vector3::new(0.0, 0.0, 0.008);
        let v = Vector3::new(0.01, -0.02, -0.05);
        let slip = Vector3::new(2e-5, 1e-5, 0.0);
        let (f, _) = contact_force(&m, touch(0.002), &c, 0.01, &v, slip);
        assert!(!f.slipping);
        let dv = 1e-7;
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = dv;
            let (plus, _) = contact_force(&m, touch(0.002), &c, 0.01, &(v + e), slip);
            let derivative = -(plus.force - f.force) / dv;
            let column = f.damping.column(k);
            assert!(
                (derivative - column).norm() < 1e-4 * f.damping.norm(),
                "column {k}: {derivative} vs {column}"
            );
        }
    }
}
