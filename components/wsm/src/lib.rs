//! Kimura's wide stability margin, WSM (seed 001 §2.2, DESIGN.md §7): the shortest distance from the ground
//! projection of the centre of mass to the edges of the polygon of all four feet, swing feet included at their
//! current positions, normalized by the body width; negative when the projection is outside the polygon.
//!
//! Two users read it from different data, and this crate is the geometry both share: the run metrics from the
//! plant's ground truth (world positions of the feet and the centre of mass), and the controller from its own
//! sensors (joint angles through a body schema, levelled by the vestibular attitude, seed 001: "WSM is calculated
//! using measured joint angles"), for τ = 0.12·WSM (eq. 3).

/// The WSM of a centre of mass `com` over the feet (LF, LH, RF, RH) in the ground plane, in body widths. A
/// degenerate polygon (fewer than three distinct corners) has no inside: −∞.
pub fn wide_stability_margin(com: [f64; 2], feet: [[f64; 2]; 4], body_width: f64) -> f64 {
    // The polygon is the feet's convex hull, which is their quadrilateral whenever that is convex (a foot swung
    // inside the others' triangle leaves it out), and whose edges do not depend on the order the feet come in.
    let hull = convex_hull(&feet);
    if hull.len() < 3 {
        return f64::NEG_INFINITY;
    }
    let inside = point_in_convex(&hull, com);
    let d = (0..hull.len())
        .map(|i| segment_distance(com, hull[i], hull[(i + 1) % hull.len()]))
        .fold(f64::INFINITY, f64::min);
    (if inside { d } else { -d }) / body_width
}

/// A point of the trunk frame (x forward, y left, z up) in the level frame that shares the trunk's heading: the
/// trunk turned by its pitch (nose up +) and roll (right side down +), the conventions of `spinal-msgs`. The
/// heading is left out because it turns the whole polygon and leaves every distance in the ground plane as it is.
pub fn level(pitch: f64, roll: f64, p: [f64; 3]) -> [f64; 3] {
    // R = R_y(−pitch) · R_x(roll): the inverse of what the inclinometers read (pitch = asin(x_z), roll =
    // atan2(R_zy, R_zz)).
    let (sp, cp) = pitch.sin_cos();
    let (sr, cr) = roll.sin_cos();
    let y = cr * p[1] - sr * p[2];
    let z = sr * p[1] + cr * p[2];
    [cp * p[0] - sp * z, y, sp * p[0] + cp * z]
}

/// The WSM of points given in the trunk frame (the centre of mass and the feet, LF, LH, RF, RH), projected along
/// gravity for a trunk at `pitch` and `roll`.
pub fn wide_stability_margin_in_trunk(
    com: [f64; 3],
    feet: [[f64; 3]; 4],
    pitch: f64,
    roll: f64,
    body_width: f64,
) -> f64 {
    let ground = |p: [f64; 3]| {
        let l = level(pitch, roll, p);
        [l[0], l[1]]
    };
    wide_stability_margin(ground(com), feet.map(ground), body_width)
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Counter-clockwise convex hull (monotone chain).
fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let mut hull: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], *q) <= 0.0
            {
                hull.pop();
            }
            hull.push(*q);
        }
        hull.pop();
    }
    hull
}

fn point_in_convex(hull: &[[f64; 2]], p: [f64; 2]) -> bool {
    (0..hull.len()).all(|i| cross(hull[i], hull[(i + 1) % hull.len()], p) >= 0.0)
}

fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (ab, ap) = ([b[0] - a[0], b[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (dx, dy) = (ap[0] - t * ab[0], ap[1] - t * ab[1]);
    (dx * dx + dy * dy).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feet at the corners of a 0.4 × 0.2 rectangle (LF, LH, RF, RH), body width 0.2.
    const FEET: [[f64; 2]; 4] = [[0.2, 0.1], [-0.2, 0.1], [0.2, -0.1], [-0.2, -0.1]];

    #[test]
    fn wsm_is_the_distance_to_the_nearest_edge_over_the_body_width() {
        assert!((wide_stability_margin([0.0, 0.0], FEET, 0.2) - 0.5).abs() < 1e-12);
        assert!((wide_stability_margin([0.15, 0.0], FEET, 0.2) - 0.25).abs() < 1e-12);
        assert!(
            (wide_stability_margin([0.0, 0.15], FEET, 0.2) + 0.25).abs() < 1e-12,
            "outside is negative"
        );
        // A swing foot drawn inside the others' triangle still counts as a corner only if it is on the hull.
        let tucked = [[0.2, 0.1], [-0.2, 0.1], [0.0, 0.0], [-0.2, -0.1]];
        assert!(wide_stability_margin([0.05, 0.0], tucked, 0.2) < 0.5);
        let line = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]];
        assert_eq!(
            wide_stability_margin([1.0, 0.0], line, 0.2),
            f64::NEG_INFINITY
        );
    }

    #[test]
    fn levelling_follows_the_inclinometer_signs() {
        // Nose up: a point ahead of the trunk rises; right side down: a point on the left rises.
        let ahead = level(0.3, 0.0, [1.0, 0.0, 0.0]);
        assert!((ahead[2] - 0.3f64.sin()).abs() < 1e-12 && (ahead[0] - 0.3f64.cos()).abs() < 1e-12);
        let left = level(0.0, 0.2, [0.0, 1.0, 0.0]);
        assert!((left[2] - 0.2f64.sin()).abs() < 1e-12);
        // The inclinometer reading of the levelled trunk axes gives the angles back (plant/src/sensors.rs).
        let (pitch, roll) = (-0.25, 0.15);
        let x = level(pitch, roll, [1.0, 0.0, 0.0]);
        let y = level(pitch, roll, [0.0, 1.0, 0.0]);
        let z = level(pitch, roll, [0.0, 0.0, 1.0]);
        assert!((x[2].asin() - pitch).abs() < 1e-12);
        assert!((y[2].atan2(z[2]) - roll).abs() < 1e-12);
    }

    #[test]
    fn a_rolled_trunk_moves_the_projected_centre_toward_the_low_side() {
        // The centre of mass 0.2 m above the feet's plane in the trunk frame; feet below at the rectangle.
        let feet = FEET.map(|f| [f[0], f[1], -0.2]);
        let flat = wide_stability_margin_in_trunk([0.0; 3], feet, 0.0, 0.0, 0.2);
        assert!((flat - 0.5).abs() < 1e-12);
        // Rolled right side down by 0.2 rad, the polygon turns with the trunk: the centre, high above it, projects
        // 0.2·sin 0.2 toward the right edge (relative to the feet, which swing left under it).
        let rolled = wide_stability_margin_in_trunk([0.0; 3], feet, 0.0, 0.2, 0.2);
        assert!(rolled < flat - 0.1, "{rolled}");
    }
}
