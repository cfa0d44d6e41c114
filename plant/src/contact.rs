//! Contact springs: a Hunt–Crossley normal force that never pulls, and a tangential spring–damper anchored where
//! the contact began, limited by the Coulomb cone (the anchor slides along when the cone is exceeded).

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

/// Contact force of a sphere whose deepest point moves with `velocity`. `anchor` is the stick point, carried
/// from evaluation to evaluation; the returned value is the anchor to keep.
pub fn contact_force(
    material: &Material,
    touch: Option<Touch>,
    center: &Vector3<f64>,
    radius: f64,
    velocity: &Vector3<f64>,
    anchor: Option<Vector3<f64>>,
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
    let anchor = anchor.unwrap_or(point);
    let offset = point - anchor;
    let offset_t = offset - n * offset.dot(&n);
    let velocity_t = velocity - n * normal_speed;
    let mut tangential =
        -offset_t * material.tangential_stiffness - velocity_t * material.tangential_damping;
    let limit = material.friction * normal_force;
    let magnitude = tangential.norm();
    let mut slipping = false;
    let mut new_anchor = anchor;
    let mut cone_scale = 1.0;
    if magnitude > limit {
        slipping = true;
        cone_scale = if magnitude > 0.0 {
            limit / magnitude
        } else {
            0.0
        };
        tangential *= cone_scale;
        // Re-anchor so that the spring alone would give the force on the cone.
        new_anchor = point + tangential / material.tangential_stiffness;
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
        Some(new_anchor),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(depth: f64) -> Option<Touch> {
        Some(Touch {
            depth,
            normal: Vector3::z(),
        })
    }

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
            None,
        );
        assert_eq!(f.normal_force, 0.0, "separating fast: no pulling");
        let (slow, _) = contact_force(&m, touch(0.001), &c, 0.01, &Vector3::zeros(), None);
        assert!((slow.normal_force - m.stiffness * 0.001).abs() < 1e-9);
        let (pressing, _) = contact_force(
            &m,
            touch(1e-12),
            &c,
            0.01,
            &Vector3::new(0.0, 0.0, -1.0),
            None,
        );
        assert!(pressing.normal_force < 1e-6);
    }

    #[test]
    fn sticks_inside_the_cone_and_slides_on_it() {
        let m = Material::default();
        let c = Vector3::new(0.0, 0.0, 0.009);
        let (_, anchor) = contact_force(&m, touch(0.001), &c, 0.01, &Vector3::zeros(), None);
        let small = c + Vector3::new(1e-4, 0.0, 0.0);
        let (f, kept) = contact_force(&m, touch(0.001), &small, 0.01, &Vector3::zeros(), anchor);
        assert!(!f.slipping && kept == anchor);
        assert!((f.force.x + m.tangential_stiffness * 1e-4).abs() < 1e-9);
        let far = c + Vector3::new(0.05, 0.0, 0.0);
        let (f, moved) = contact_force(&m, touch(0.001), &far, 0.01, &Vector3::zeros(), anchor);
        assert!(f.slipping);
        assert!((f.force.x.abs() - m.friction * f.normal_force).abs() < 1e-9);
        // After re-anchoring the spring alone is on the cone.
        let (again, _) = contact_force(&m, touch(0.001), &far, 0.01, &Vector3::zeros(), moved);
        assert!((again.force.x - f.force.x).abs() < 1e-9);
    }

    #[test]
    fn damping_is_minus_the_force_derivative_in_velocity() {
        let m = Material::default();
        let c = Vector3::new(0.0, 0.0, 0.008);
        let v = Vector3::new(0.01, -0.02, -0.05);
        let (f, anchor) = contact_force(&m, touch(0.002), &c, 0.01, &v, None);
        assert!(!f.slipping);
        let dv = 1e-7;
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = dv;
            let (plus, _) = contact_force(&m, touch(0.002), &c, 0.01, &(v + e), anchor);
            let derivative = -(plus.force - f.force) / dv;
            let column = f.damping.column(k);
            assert!(
                (derivative - column).norm() < 1e-4 * f.damping.norm(),
                "column {k}: {derivative} vs {column}"
            );
        }
    }
}
