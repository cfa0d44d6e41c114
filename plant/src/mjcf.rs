//! An MJCF rendering of a robot, so MuJoCo can run the same bodies, joints and contact spheres side by side.
//!
//! The base is always a free joint (Patrush's planar constraint is the plant's, not the description's), inertias
//! are explicit (geoms carry no mass) and only the contact spheres collide, with a ground plane named `floor`.
//! Like the URDF it is the rigid bodies alone: rotor inertias (`armature` in the extras) are left out, so the
//! mass matrix equals Pinocchio's on the URDF.

use std::fmt::Write;

use crate::config::STANDARD_GRAVITY;
use crate::model::JointKind;
use crate::robot::Robot;
use crate::spatial::Transform;

/// The MJCF document for `robot`, with the given simulation timestep.
pub fn to_mjcf(robot: &Robot, timestep: f64) -> String {
    let model = &robot.model;
    let mut out = String::new();
    let _ = writeln!(out, "<mujoco model=\"{}\">", robot.name);
    let _ = writeln!(
        out,
        "  <compiler angle=\"radian\" inertiafromgeom=\"false\" autolimits=\"true\"/>"
    );
    let _ = writeln!(
        out,
        "  <option timestep=\"{timestep}\" gravity=\"{} {} {}\" integrator=\"Euler\"/>",
        STANDARD_GRAVITY[0], STANDARD_GRAVITY[1], STANDARD_GRAVITY[2]
    );
    let _ = writeln!(out, "  <worldbody>");
    let _ = writeln!(
        out,
        "    <geom name=\"floor\" type=\"plane\" size=\"0 0 1\" contype=\"0\" conaffinity=\"1\"/>"
    );
    let root = model.root_body();
    write_body(
        robot,
        root,
        &Transform::from_pose(
            nalgebra::Matrix3::identity(),
            nalgebra::Vector3::new(0.0, 0.0, robot.standing_height),
        ),
        true,
        2,
        &mut out,
    );
    let _ = writeln!(out, "  </worldbody>");
    let _ = writeln!(out, "</mujoco>");
    out
}

fn fmt3(v: &nalgebra::Vector3<f64>) -> String {
    format!("{:e} {:e} {:e}", v.x, v.y, v.z)
}

fn write_body(
    robot: &Robot,
    i: usize,
    pose: &Transform,
    free: bool,
    depth: usize,
    out: &mut String,
) {
    let model = &robot.model;
    let body = &model.bodies[i];
    let pad = "  ".repeat(depth);
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(
        &nalgebra::Rotation3::from_matrix_unchecked(pose.orientation()),
    );
    let _ = writeln!(
        out,
        "{pad}<body name=\"{}\" pos=\"{}\" quat=\"{:e} {:e} {:e} {:e}\">",
        body.name,
        fmt3(&pose.trans),
        q.w,
        q.i,
        q.j,
        q.k
    );
    if free {
        let _ = writeln!(out, "{pad}  <freejoint name=\"base\"/>");
    } else if let Some(j) = &body.joint {
        let kind = if j.kind == JointKind::Revolute {
            "hinge"
        } else {
            "slide"
        };
        let mut attrs = format!(
            "name=\"{}\" type=\"{kind}\" axis=\"{}\" damping=\"{:e}\"",
            j.name,
            fmt3(&j.axis),
            j.damping
        );
        if j.lower.is_finite() && j.upper.is_finite() {
            let _ = write!(attrs, " range=\"{:e} {:e}\"", j.lower, j.upper);
        }
        if j.stiffness > 0.0 {
            let _ = write!(
                attrs,
                " stiffness=\"{:e}\" springref=\"{:e}\"",
                j.stiffness, j.rest
            );
        }
        let _ = writeln!(out, "{pad}  <joint {attrs}/>");
    }
    let m = &body.inertia;
    let ic = &m.inertia_com;
    let _ = writeln!(
        out,
        "{pad}  <inertial pos=\"{}\" mass=\"{:e}\" fullinertia=\"{:e} {:e} {:e} {:e} {:e} {:e}\"/>",
        fmt3(&m.com),
        m.mass,
        ic[(0, 0)],
        ic[(1, 1)],
        ic[(2, 2)],
        ic[(0, 1)],
        ic[(0, 2)],
        ic[(1, 2)]
    );
    for c in robot.contacts.iter().filter(|c| c.body == i) {
        let _ = writeln!(
            out,
            "{pad}  <geom name=\"{}\" type=\"sphere\" size=\"{:e}\" pos=\"{}\" contype=\"1\" conaffinity=\"0\"/>",
            c.name,
            c.radius,
            fmt3(&c.position)
        );
    }
    for (child, b) in model
        .bodies
        .iter()
        .enumerate()
        .filter(|(_, b)| b.parent == Some(i))
    {
        write_body(robot, child, &b.tree, false, depth + 1, out);
    }
    let _ = writeln!(out, "{pad}</body>");
}
