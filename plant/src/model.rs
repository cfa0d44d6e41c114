//! The kinematic tree the dynamics runs on, built from a URDF.
//!
//! Bodies are stored parent-before-child in Pinocchio's order (depth first, the children of a link ordered by joint
//! name, as urdfdom keeps them), so the joint order of this model is the `model.names[2:]` order Pinocchio gives for
//! the same file. Links joined by `fixed` joints are merged into their parent body, as Pinocchio does.

use nalgebra::{Matrix3, Vector3};
use std::collections::{BTreeMap, HashMap};

use crate::error::DescriptionError;
use crate::spatial::{RigidInertia, Transform, rpy};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Prismatic,
}

/// One single-DoF joint, with its axis in the child body's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub axis: Vector3<f64>,
    /// Mechanical range; infinite for a continuous joint.
    pub lower: f64,
    pub upper: f64,
    /// Motor torque (or force) limit; infinite when the URDF gives none.
    pub effort: f64,
    /// Viscous damping, N m s/rad (N s/m).
    pub damping: f64,
    /// Coulomb friction of the gear train, N m (N): URDF `<dynamics friction>`, zero when absent. The plant
    /// smooths its sign as tanh(q̇ / FRICTION_SMOOTHING_RATE) so the force stays differentiable for the
    /// integrator (see `Joint::friction_torque`).
    pub friction: f64,
    /// Reflected rotor inertia of the motor behind a gear, kg m² (kg for prismatic): it adds to the joint's own
    /// diagonal of the mass matrix (simulation extra; Pinocchio's `model.armature`, MuJoCo's `armature`).
    pub armature: f64,
    /// Passive spring about `rest` (simulation extra), N m/rad (N/m).
    pub stiffness: f64,
    pub rest: f64,
    /// Whether commands reach this joint; passive joints only feel their spring and damper.
    pub actuated: bool,
}

/// Rate, rad/s (m/s), the scale of the tanh by which a joint's Coulomb friction fades to zero at rest: a
/// hundredth of the walking robots' joint rates (≈ 1 rad/s), so the friction is nearly the dry one, and its slope
/// friction / rate (16 N m s/rad for 0.16 N m) stays an easy damper for the implicit step.
pub const FRICTION_SMOOTHING_RATE: f64 = 0.01;

impl Joint {
    /// The gear train's Coulomb friction at rate `qd`, opposing the motion: −friction · tanh(q̇ / v₀).
    pub fn friction_torque(&self, qd: f64) -> f64 {
        if self.friction == 0.0 {
            return 0.0;
        }
        -self.friction * (qd / FRICTION_SMOOTHING_RATE).tanh()
    }

    /// −∂friction_torque/∂q̇ ≥ 0: the friction's slope at `qd`, a viscous damper for the linearly implicit step.
    pub fn friction_slope(&self, qd: f64) -> f64 {
        if self.friction == 0.0 {
            return 0.0;
        }
        let t = (qd / FRICTION_SMOOTHING_RATE).tanh();
        self.friction / FRICTION_SMOOTHING_RATE * (1.0 - t * t)
    }

    /// How far `q` lies beyond the mechanical range (negative below `lower`), zero inside it.
    pub fn beyond_limits(&self, q: f64) -> f64 {
        if q > self.upper {
            q - self.upper
        } else if q < self.lower {
            q - self.lower
        } else {
            0.0
        }
    }
}

/// How the root link is attached to the world.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Base {
    /// Six-DoF free flyer (position, quaternion; body-frame twist), as `pin.JointModelFreeFlyer()`.
    Floating,
    /// Held in the world's x–z plane: translation along x and z and pitch about y, as three joints
    /// `base_x`, `base_z`, `base_pitch` (nose up +) ahead of the URDF's own joints.
    Planar,
}

/// A rigid body of the tree and the joint that connects it to its parent.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    pub name: String,
    /// `None` for bodies attached to the world (the free base, or the first planar joint).
    pub parent: Option<usize>,
    /// From the parent body's frame to this body's frame at zero joint position.
    pub tree: Transform,
    /// `None` only for the free-floating base.
    pub joint: Option<Joint>,
    pub inertia: RigidInertia,
    /// URDF links merged into this body through fixed joints, with their pose in it.
    pub merged_links: Vec<(String, Transform)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub base: Base,
    pub bodies: Vec<Body>,
    /// For each joint index, the body it moves (joint `j` moves `bodies[joint_body[j]]`).
    pub joint_body: Vec<usize>,
    link_index: HashMap<String, (usize, Transform)>,
}

impl Model {
    /// Whether body 0 is a six-DoF free base.
    pub fn is_floating(&self) -> bool {
        self.base == Base::Floating
    }

    /// Number of single-DoF joints (excluding the free base; including the planar base joints).
    pub fn joint_count(&self) -> usize {
        self.joint_body.len()
    }

    pub fn joint(&self, j: usize) -> &Joint {
        self.bodies[self.joint_body[j]]
            .joint
            .as_ref()
            .expect("joint_body points at jointed bodies")
    }

    pub fn joints(&self) -> impl Iterator<Item = &Joint> {
        (0..self.joint_count()).map(|j| self.joint(j))
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        (0..self.joint_count()).find(|&j| self.joint(j).name == name)
    }

    /// The body a URDF link belongs to and the link frame's pose in that body.
    pub fn link(&self, name: &str) -> Option<(usize, Transform)> {
        self.link_index.get(name).copied()
    }

    /// The body whose frame is the trunk (the URDF root link).
    pub fn root_body(&self) -> usize {
        match self.base {
            Base::Floating => 0,
            Base::Planar => 2,
        }
    }

    /// The rigid bodies alone: drops the rotor inertias (which no URDF carries), for comparisons with tools that
    /// load the URDF.
    pub fn without_armature(mut self) -> Model {
        for b in &mut self.bodies {
            if let Some(j) = &mut b.joint {
                j.armature = 0.0;
            }
        }
        self
    }

    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.mass).sum()
    }

    /// Builds the tree of a URDF document. `source` names the file in errors.
    pub fn from_urdf(text: &str, source: &str, base: Base) -> Result<Model, DescriptionError> {
        let urdf = UrdfRobot::parse(text, source)?;
        urdf.build(base, source)
    }
}

#[derive(Debug)]
struct UrdfLink {
    inertia: RigidInertia,
}

#[derive(Debug)]
struct UrdfJoint {
    name: String,
    kind: String,
    parent: String,
    child: String,
    origin: Transform,
    axis: Vector3<f64>,
    lower: f64,
    upper: f64,
    effort: f64,
    damping: f64,
    friction: f64,
}

#[derive(Debug)]
struct UrdfRobot {
    links: BTreeMap<String, UrdfLink>,
    joints: BTreeMap<String, UrdfJoint>,
}

fn bad(source: &str, what: impl Into<String>) -> DescriptionError {
    DescriptionError::Invalid {
        file: source.to_string(),
        what: what.into(),
    }
}

fn parse_triple(
    text: Option<&str>,
    default: [f64; 3],
    source: &str,
    whose: &str,
) -> Result<Vector3<f64>, DescriptionError> {
    let Some(text) = text else {
        return Ok(Vector3::from(default));
    };
    let values: Vec<f64> = text
        .split_whitespace()
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| bad(source, format!("{whose}: '{text}' is not three numbers")))
        })
        .collect::<Result<_, _>>()?;
    if values.len() != 3 || values.iter().any(|v| !v.is_finite()) {
        return Err(bad(
            source,
            format!("{whose}: '{text}' is not three finite numbers"),
        ));
    }
    Ok(Vector3::new(values[0], values[1], values[2]))
}

fn parse_number(
    node: roxmltree::Node,
    attr: &str,
    default: f64,
    source: &str,
    whose: &str,
) -> Result<f64, DescriptionError> {
    match node.attribute(attr) {
        None => Ok(default),
        Some(t) => t
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                bad(
                    source,
                    format!("{whose}: attribute {attr}='{t}' is not a finite number"),
                )
            }),
    }
}

fn parse_origin(
    node: Option<roxmltree::Node>,
    source: &str,
    whose: &str,
) -> Result<Transform, DescriptionError> {
    let Some(node) = node else {
        return Ok(Transform::identity());
    };
    let xyz = parse_triple(
        node.attribute("xyz"),
        [0.0; 3],
        source,
        &format!("{whose} origin xyz"),
    )?;
    let r = parse_triple(
        node.attribute("rpy"),
        [0.0; 3],
        source,
        &format!("{whose} origin rpy"),
    )?;
    Ok(Transform::from_pose(rpy(r.x, r.y, r.z), xyz))
}

fn child<'a>(node: roxmltree::Node<'a, 'a>, tag: &str) -> Option<roxmltree::Node<'a, 'a>> {
    node.children().find(|c| c.has_tag_name(tag))
}

impl UrdfRobot {
    fn parse(text: &str, source: &str) -> Result<UrdfRobot, DescriptionError> {
        let doc = roxmltree::Document::parse(text)
            .map_err(|e| bad(source, format!("not valid XML: {e}")))?;
        let robot = doc.root_element();
        if !robot.has_tag_name("robot") {
            return Err(bad(source, "the root element is not <robot>"));
        }
        let mut links = BTreeMap::new();
        for node in robot.children().filter(|c| c.has_tag_name("link")) {
            let name = node
                .attribute("name")
                .ok_or_else(|| bad(source, "a <link> has no name"))?
                .to_string();
            let whose = format!("link '{name}'");
            let inertia = match child(node, "inertial") {
                None => RigidInertia::zero(),
                Some(inertial) => {
                    let pose = parse_origin(child(inertial, "origin"), source, &whose)?;
                    let mass = child(inertial, "mass")
                        .map(|m| parse_number(m, "value", 0.0, source, &whose))
                        .transpose()?
                        .unwrap_or(0.0);
                    if !(mass >= 0.0 && mass.is_finite()) {
                        return Err(bad(
                            source,
                            format!("{whose}: mass must be finite and ≥ 0, got {mass}"),
                        ));
                    }
                    let i = child(inertial, "inertia");
                    let get = |a: &str| {
                        i.map(|n| parse_number(n, a, 0.0, source, &whose))
                            .transpose()
                            .map(|v| v.unwrap_or(0.0))
                    };
                    let (ixx, ixy, ixz, iyy, iyz, izz) = (
                        get("ixx")?,
                        get("ixy")?,
                        get("ixz")?,
                        get("iyy")?,
                        get("iyz")?,
                        get("izz")?,
                    );
                    let local = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
                    let r = pose.orientation();
                    let inertia_com = r * local * r.transpose();
                    let eig = inertia_com.symmetric_eigenvalues();
                    let (a, b, c) = (eig[0], eig[1], eig[2]);
                    let tol = 1e-12 * (a.abs() + b.abs() + c.abs());
                    if a < -tol
                        || b < -tol
                        || c < -tol
                        || a + b < c - tol
                        || b + c < a - tol
                        || a + c < b - tol
                    {
                        return Err(bad(
                            source,
                            format!(
                                "{whose}: inertia is not physical (principal moments {a:.3e}, {b:.3e}, {c:.3e})"
                            ),
                        ));
                    }
                    RigidInertia {
                        mass,
                        com: pose.trans,
                        inertia_com,
                    }
                }
            };
            if links.insert(name.clone(), UrdfLink { inertia }).is_some() {
                return Err(bad(source, format!("link '{name}' is defined twice")));
            }
        }
        let mut joints = BTreeMap::new();
        for node in robot.children().filter(|c| c.has_tag_name("joint")) {
            let name = node
                .attribute("name")
                .ok_or_else(|| bad(source, "a <joint> has no name"))?
                .to_string();
            let whose = format!("joint '{name}'");
            let kind = node
                .attribute("type")
                .ok_or_else(|| bad(source, format!("{whose}: no type")))?
                .to_string();
            let link_of = |tag: &str| -> Result<String, DescriptionError> {
                child(node, tag)
                    .and_then(|n| n.attribute("link"))
                    .map(str::to_string)
                    .ok_or_else(|| bad(source, format!("{whose}: no <{tag} link=…>")))
            };
            let (parent, child_link) = (link_of("parent")?, link_of("child")?);
            let origin = parse_origin(child(node, "origin"), source, &whose)?;
            let axis = parse_triple(
                child(node, "axis").and_then(|a| a.attribute("xyz")),
                [1.0, 0.0, 0.0],
                source,
                &format!("{whose} axis"),
            )?;
            let (mut lower, mut upper, mut effort) =
                (f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY);
            if let Some(limit) = child(node, "limit") {
                if kind != "continuous" {
                    lower = parse_number(limit, "lower", 0.0, source, &whose)?;
                    upper = parse_number(limit, "upper", 0.0, source, &whose)?;
                }
                effort = parse_number(limit, "effort", f64::INFINITY, source, &whose)?;
            }
            let dynamics = |attr| {
                child(node, "dynamics")
                    .map(|d| parse_number(d, attr, 0.0, source, &whose))
                    .transpose()
                    .map(|v| v.unwrap_or(0.0))
            };
            let (damping, friction) = (dynamics("damping")?, dynamics("friction")?);
            if lower > upper {
                return Err(bad(
                    source,
                    format!("{whose}: limit lower {lower} is above upper {upper}"),
                ));
            }
            if effort < 0.0 || damping < 0.0 || !(friction >= 0.0 && friction.is_finite()) {
                return Err(bad(
                    source,
                    format!("{whose}: effort, damping and friction must be ≥ 0"),
                ));
            }
            let joint = UrdfJoint {
                name: name.clone(),
                kind,
                parent,
                child: child_link,
                origin,
                axis,
                lower,
                upper,
                effort,
                damping,
                friction,
            };
            if joints.insert(name.clone(), joint).is_some() {
                return Err(bad(source, format!("joint '{name}' is defined twice")));
            }
        }
        for j in joints.values() {
            for l in [&j.parent, &j.child] {
                if !links.contains_key(l) {
                    return Err(bad(
                        source,
                        format!("joint '{}' names link '{l}', which does not exist", j.name),
                    ));
                }
            }
        }
        Ok(UrdfRobot { links, joints })
    }

    fn build(&self, base: Base, source: &str) -> Result<Model, DescriptionError> {
        let mut is_child: HashMap<&str, &str> = HashMap::new();
        for j in self.joints.values() {
            if let Some(other) = is_child.insert(&j.child, &j.name) {
                return Err(bad(
                    source,
                    format!(
                        "link '{}' is the child of both '{other}' and '{}'",
                        j.child, j.name
                    ),
                ));
            }
        }
        let roots: Vec<&String> = self
            .links
            .keys()
            .filter(|l| !is_child.contains_key(l.as_str()))
            .collect();
        let root = match roots.as_slice() {
            [root] => (*root).clone(),
            [] => return Err(bad(source, "the links form a loop: no root link")),
            many => return Err(bad(source, format!("more than one root link: {many:?}"))),
        };
        let mut model = Model {
            base,
            bodies: Vec::new(),
            joint_body: Vec::new(),
            link_index: HashMap::new(),
        };
        if base == Base::Planar {
            let mut parent = None;
            let planar = |name: &str, kind, axis| Joint {
                name: name.to_string(),
                kind,
                axis,
                lower: f64::NEG_INFINITY,
                upper: f64::INFINITY,
                effort: 0.0,
                damping: 0.0,
                friction: 0.0,
                stiffness: 0.0,
                armature: 0.0,
                rest: 0.0,
                actuated: false,
            };
            let chain = [
                planar("base_x", JointKind::Prismatic, Vector3::x()),
                planar("base_z", JointKind::Prismatic, Vector3::z()),
                planar("base_pitch", JointKind::Revolute, -Vector3::y()),
            ];
            for (i, joint) in chain.into_iter().enumerate() {
                let body = if i == 2 {
                    root.clone()
                } else {
                    format!("{}_frame", joint.name)
                };
                model.push_body(body, parent, Transform::identity(), Some(joint));
                parent = Some(model.bodies.len() - 1);
            }
            let root_body = model.bodies.len() - 1;
            model.bodies[root_body].name = root.clone();
            model.attach_link(
                &root,
                root_body,
                Transform::identity(),
                &self.links[&root].inertia,
            );
            self.visit(&mut model, &root, root_body, Transform::identity(), source)?;
        } else {
            model.push_body(root.clone(), None, Transform::identity(), None);
            model.attach_link(&root, 0, Transform::identity(), &self.links[&root].inertia);
            self.visit(&mut model, &root, 0, Transform::identity(), source)?;
        }
        Ok(model)
    }

    /// Adds the subtree below `link`, whose frame sits at `offset` in body `body`.
    fn visit(
        &self,
        model: &mut Model,
        link: &str,
        body: usize,
        offset: Transform,
        source: &str,
    ) -> Result<(), DescriptionError> {
        // BTreeMap iteration is by joint name: urdfdom's order, hence Pinocchio's.
        for j in self.joints.values().filter(|j| j.parent == link) {
            let whose = format!("joint '{}'", j.name);
            let child_pose = offset.then(&j.origin);
            let inertia = &self.links[&j.child].inertia;
            let kind = match j.kind.as_str() {
                "fixed" => {
                    model.attach_link(&j.child, body, child_pose, inertia);
                    self.visit(model, &j.child, body, child_pose, source)?;
                    continue;
                }
                "revolute" | "continuous" => JointKind::Revolute,
                "prismatic" => JointKind::Prismatic,
                other => {
                    return Err(bad(
                        source,
                        format!(
                            "{whose}: type '{other}' is not supported (revolute, continuous, prismatic, fixed)"
                        ),
                    ));
                }
            };
            let norm = j.axis.norm();
            if norm < 1e-9 {
                return Err(bad(source, format!("{whose}: axis has zero length")));
            }
            let joint = Joint {
                name: j.name.clone(),
                kind,
                axis: j.axis / norm,
                lower: j.lower,
                upper: j.upper,
                effort: j.effort,
                damping: j.damping,
                friction: j.friction,
                armature: 0.0,
                stiffness: 0.0,
                rest: 0.0,
                actuated: true,
            };
            model.push_body(j.child.clone(), Some(body), child_pose, Some(joint));
            let new = model.bodies.len() - 1;
            model.attach_link(&j.child, new, Transform::identity(), inertia);
            self.visit(model, &j.child, new, Transform::identity(), source)?;
        }
        Ok(())
    }
}

impl Model {
    fn push_body(
        &mut self,
        name: String,
        parent: Option<usize>,
        tree: Transform,
        joint: Option<Joint>,
    ) {
        if joint.is_some() {
            self.joint_body.push(self.bodies.len());
        }
        self.bodies.push(Body {
            name,
            parent,
            tree,
            joint,
            inertia: RigidInertia::zero(),
            merged_links: Vec::new(),
        });
    }

    fn attach_link(&mut self, link: &str, body: usize, pose: Transform, inertia: &RigidInertia) {
        let b = &mut self.bodies[body];
        b.inertia = b.inertia.combined(&inertia.expressed_in_parent(&pose));
        if b.name != link {
            b.merged_links.push((link.to_string(), pose));
        }
        self.link_index.insert(link.to_string(), (body, pose));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINK: &str = r#"<robot name="t">
      <link name="base"><inertial><mass value="2"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <link name="b"><inertial><origin xyz="0 0 -0.1"/><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <link name="a"><inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <link name="tip"><inertial><mass value="0.1"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="zz" type="revolute"><parent link="base"/><child link="b"/><axis xyz="0 -1 0"/><limit lower="-1" upper="1" effort="3" velocity="1"/></joint>
      <joint name="aa" type="prismatic"><parent link="base"/><child link="a"/><origin xyz="0.1 0 0"/><axis xyz="0 0 2"/><limit lower="0" upper="0.1" effort="30" velocity="1"/></joint>
      <joint name="tipj" type="fixed"><parent link="b"/><child link="tip"/><origin xyz="0 0 -0.2"/></joint>
    </robot>"#;

    #[test]
    fn children_are_ordered_by_joint_name_and_fixed_links_merge() {
        let m = Model::from_urdf(TWO_LINK, "two.urdf", Base::Floating).unwrap();
        let names: Vec<_> = m.joints().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["aa", "zz"]);
        assert_eq!(m.joint(0).axis, Vector3::z());
        let (body, pose) = m.link("tip").unwrap();
        assert_eq!(m.bodies[body].name, "b");
        assert_eq!(pose.trans, Vector3::new(0.0, 0.0, -0.2));
        assert!((m.bodies[body].inertia.mass - 0.6).abs() < 1e-15);
        assert!((m.total_mass() - 3.1).abs() < 1e-12);
    }

    #[test]
    fn planar_base_adds_three_joints_ahead() {
        let m = Model::from_urdf(TWO_LINK, "two.urdf", Base::Planar).unwrap();
        let names: Vec<_> = m.joints().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["base_x", "base_z", "base_pitch", "aa", "zz"]);
        assert_eq!(m.bodies[m.root_body()].name, "base");
    }

    #[test]
    fn errors_name_the_file_and_the_element() {
        let broken = TWO_LINK.replace(r#"<axis xyz="0 0 2"/>"#, r#"<axis xyz="0 0 0"/>"#);
        let e = Model::from_urdf(&broken, "two.urdf", Base::Floating)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("two.urdf") && e.contains("joint 'aa'") && e.contains("zero length"),
            "{e}"
        );
        let e = Model::from_urdf(
            &TWO_LINK.replace(r#"link="tip""#, r#"link="nowhere""#),
            "x.urdf",
            Base::Floating,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("nowhere"), "{e}");
        let e = Model::from_urdf(
            &TWO_LINK.replace(r#"ixx="0.1""#, r#"ixx="-5""#),
            "x.urdf",
            Base::Floating,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("link 'base'") && e.contains("not physical"),
            "{e}"
        );
    }
}
