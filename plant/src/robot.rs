//! Robot descriptions: a URDF (the rigid bodies and joints, readable by Pinocchio and MuJoCo) plus a small TOML
//! file of simulation extras (base kind, passive springs, contact spheres, IMU placement, standing pose).
//!
//! The four robots of the papers (and Patrush's running variant with leg springs) are embedded in the binary; a user's own description is loaded from a path.

use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::dynamics::{Kinematics, State, column_of_joint, mass_matrix};
use crate::error::DescriptionError;
use crate::model::{Base, JointKind, Model};
use crate::spatial::{Motion, Transform};
use spinal_msgs::{Leg, LegJoint};

/// The built-in robots: name, URDF text, extras text.
const BUILT_IN: [(&str, &str, &str); 5] = [
    (
        "tekken2",
        include_str!("../robots/tekken2/tekken2.urdf"),
        include_str!("../robots/tekken2/tekken2.toml"),
    ),
    (
        "tekken",
        include_str!("../robots/tekken/tekken.urdf"),
        include_str!("../robots/tekken/tekken.toml"),
    ),
    (
        "patrush",
        include_str!("../robots/patrush/patrush.urdf"),
        include_str!("../robots/patrush/patrush.toml"),
    ),
    (
        "patrush_running",
        include_str!("../robots/patrush_running/patrush_running.urdf"),
        include_str!("../robots/patrush_running/patrush_running.toml"),
    ),
    (
        "owaki",
        include_str!("../robots/owaki/owaki.urdf"),
        include_str!("../robots/owaki/owaki.toml"),
    ),
];

/// The default robot (DESIGN.md §4).
pub const DEFAULT_ROBOT: &str = "tekken2";

/// What a contact sphere does besides pushing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactRole {
    /// A toe: contact switch, load sensor, toe (stumble) switch.
    Foot,
    Knee,
    /// A trunk corner: touching the ground means a fall.
    Body,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExtrasFile {
    name: String,
    urdf: String,
    base: Base,
    standing_height: f64,
    #[serde(default)]
    wsm_width: Option<f64>,
    #[serde(default)]
    stumble_ankle: Option<f64>,
    #[serde(default)]
    standing_pose: BTreeMap<String, f64>,
    #[serde(default, rename = "joint")]
    joints: Vec<JointExtra>,
    #[serde(default, rename = "contact")]
    contacts: Vec<ContactExtra>,
    imu: ImuExtra,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointExtra {
    name: String,
    #[serde(default)]
    stiffness: f64,
    #[serde(default)]
    rest: f64,
    /// Reflected rotor inertia, kg m².
    #[serde(default)]
    armature: f64,
    #[serde(default = "yes")]
    actuated: bool,
}

fn yes() -> bool {
    true
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ContactExtra {
    name: String,
    link: String,
    position: [f64; 3],
    radius: f64,
    role: ContactRole,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ImuExtra {
    link: String,
}

/// A contact sphere fixed to a body.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactSphere {
    pub name: String,
    pub body: usize,
    /// Sphere centre in the body frame.
    pub position: Vector3<f64>,
    pub radius: f64,
    pub role: ContactRole,
    /// The leg a foot or knee belongs to (from the `lf_`… prefix of its name).
    pub leg: Option<Leg>,
}

/// A robot ready to simulate.
#[derive(Clone, Debug)]
pub struct Robot {
    pub name: String,
    pub model: Model,
    pub contacts: Vec<ContactSphere>,
    /// The body carrying the gyro and inclinometer, and the IMU frame's pose in it.
    pub imu: (usize, Transform),
    /// Height of the trunk origin above flat ground in the standing pose.
    pub standing_height: f64,
    /// The width that normalizes the wide stability margin, m, where the robot's paper names one (Tekken2: "the
    /// body width of Tekken2 (135 mm)", seed 001 eq. 3, its trunk's); `None`: the hips' lateral distance.
    pub wsm_width: Option<f64>,
    /// Where the robot senses a stumble with its passive ankle rather than a toe switch: the ankle bent this far
    /// (rad) toe-back, the toe held while the leg moves on (Tekken2: "stumble on an obstacle (ζ > 5 degrees)", seed
    /// 001 §2, read from the ankle's encoder). `None`: the toe switch, a face ahead of the toe (Patrush's
    /// micro-switch, seed 000 §3.1).
    pub stumble_ankle: Option<f64>,
    /// Joint positions of the standing pose, in model joint order.
    pub standing_pose: Vec<f64>,
    /// Model joint index of each leg joint slot, per leg (`None` where the robot lacks that joint).
    pub leg_joints: [[Option<usize>; LegJoint::ALL.len()]; 4],
    /// The URDF text and where it lives (a path for files, `builtin:<name>` for the embedded ones).
    pub urdf: String,
    pub urdf_source: String,
}

impl Robot {
    /// One of the built-in robots by name.
    pub fn builtin(name: &str) -> Result<Robot, DescriptionError> {
        Self::builtin_with_base(name, None)
    }

    /// A built-in robot with its base kind overridden (the dynamics contract always uses a free base).
    pub fn builtin_with_base(name: &str, base: Option<Base>) -> Result<Robot, DescriptionError> {
        let (_, urdf, extras) = BUILT_IN
            .iter()
            .find(|(n, _, _)| *n == name)
            .ok_or_else(|| unknown_robot(name))?;
        Self::from_description(
            urdf,
            &format!("builtin:{name}.urdf"),
            extras,
            &format!("builtin:{name}.toml"),
            base,
        )
    }

    /// The names of the built-in robots.
    pub fn builtin_names() -> impl Iterator<Item = &'static str> {
        BUILT_IN.iter().map(|(n, _, _)| *n)
    }

    /// Loads a robot from its extras file on disk (the URDF path in it is relative to that file).
    pub fn from_extras_file(path: &Path, base: Option<Base>) -> Result<Robot, DescriptionError> {
        let read = |p: &Path| {
            std::fs::read_to_string(p).map_err(|e| DescriptionError::Invalid {
                file: p.display().to_string(),
                what: format!("cannot read: {e}"),
            })
        };
        let extras = read(path)?;
        let parsed: ExtrasFile =
            toml::from_str(&extras).map_err(|e| toml_error(&path.display().to_string(), e))?;
        let urdf_path: PathBuf = path.parent().unwrap_or(Path::new(".")).join(&parsed.urdf);
        let urdf = read(&urdf_path)?;
        Self::from_description(
            &urdf,
            &urdf_path.display().to_string(),
            &extras,
            &path.display().to_string(),
            base,
        )
    }

    /// A built-in name, or a path to an extras `.toml` file.
    pub fn load(name_or_path: &str, base: Option<Base>) -> Result<Robot, DescriptionError> {
        if BUILT_IN.iter().any(|(n, _, _)| *n == name_or_path) {
            Self::builtin_with_base(name_or_path, base)
        } else if name_or_path.ends_with(".toml") {
            Self::from_extras_file(Path::new(name_or_path), base)
        } else {
            Err(unknown_robot(name_or_path))
        }
    }

    /// A robot from URDF and extras texts; the sources name them in errors.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x > 0)` on purpose: it also rejects NaN.
    pub fn from_description(
        urdf: &str,
        urdf_source: &str,
        extras: &str,
        extras_source: &str,
        base: Option<Base>,
    ) -> Result<Robot, DescriptionError> {
        let extras: ExtrasFile =
            toml::from_str(extras).map_err(|e| toml_error(extras_source, e))?;
        let bad = |what: String| DescriptionError::Invalid {
            file: extras_source.to_string(),
            what,
        };
        let mut model = Model::from_urdf(urdf, urdf_source, base.unwrap_or(extras.base))?;
        // A second entry for a joint or contact would silently replace the first (a `[[joint]]` written for its
        // armature alone would make a passive spring a motor).
        let mut seen = std::collections::BTreeSet::new();
        for name in extras
            .joints
            .iter()
            .map(|j| format!("joint.{}", j.name))
            .chain(
                extras
                    .contacts
                    .iter()
                    .map(|c| format!("contact.{}", c.name)),
            )
        {
            if !seen.insert(name.clone()) {
                return Err(bad(format!("{name}: given twice")));
            }
        }
        for extra in &extras.joints {
            let j = model
                .joint_index(&extra.name)
                .ok_or_else(|| bad(format!("joint.{}: no such joint in the URDF", extra.name)))?;
            if !extra.rest.is_finite() {
                return Err(bad(format!(
                    "joint.{}.rest: must be finite, got {}",
                    extra.name, extra.rest
                )));
            }
            if !(extra.stiffness >= 0.0 && extra.stiffness.is_finite()) {
                return Err(bad(format!(
                    "joint.{}.stiffness: must be finite and ≥ 0, got {}",
                    extra.name, extra.stiffness
                )));
            }
            let body = model.joint_body[j];
            let joint = model.bodies[body].joint.as_mut().expect("jointed body");
            if !(extra.armature >= 0.0 && extra.armature.is_finite()) {
                return Err(bad(format!(
                    "joint.{}.armature: must be finite and ≥ 0, got {}",
                    extra.name, extra.armature
                )));
            }
            joint.armature = extra.armature;
            joint.stiffness = extra.stiffness;
            joint.rest = extra.rest;
            joint.actuated = extra.actuated;
        }
        let mut contacts = Vec::new();
        for c in &extras.contacts {
            let (body, pose) = model.link(&c.link).ok_or_else(|| {
                bad(format!(
                    "contact.{}.link: no link '{}' in the URDF",
                    c.name, c.link
                ))
            })?;
            if !(c.radius > 0.0 && c.radius.is_finite()) {
                return Err(bad(format!(
                    "contact.{}.radius: must be > 0, got {}",
                    c.name, c.radius
                )));
            }
            if !c.position.iter().all(|x| x.is_finite()) {
                return Err(bad(format!(
                    "contact.{}.position: must be finite, got {:?}",
                    c.name, c.position
                )));
            }
            let leg = Leg::ALL
                .into_iter()
                .find(|l| c.name.starts_with(&format!("{}_", l.prefix())));
            if c.role == ContactRole::Foot && leg.is_none() {
                return Err(bad(format!(
                    "contact.{}: a foot contact's name must start with its leg (lf_, lh_, rf_, rh_)",
                    c.name
                )));
            }
            contacts.push(ContactSphere {
                name: c.name.clone(),
                body,
                position: pose.point_to_parent(&Vector3::from(c.position)),
                radius: c.radius,
                role: c.role,
                leg,
            });
        }
        let imu = model.link(&extras.imu.link).ok_or_else(|| {
            bad(format!(
                "imu.link: no link '{}' in the URDF",
                extras.imu.link
            ))
        })?;
        let mut standing_pose = vec![0.0; model.joint_count()];
        for (name, value) in &extras.standing_pose {
            let j = model
                .joint_index(name)
                .ok_or_else(|| bad(format!("standing_pose.{name}: no such joint in the URDF")))?;
            let joint = model.joint(j);
            if !(*value >= joint.lower && *value <= joint.upper) {
                return Err(bad(format!(
                    "standing_pose.{name}: {value} is outside the joint's limits [{}, {}]",
                    joint.lower, joint.upper
                )));
            }
            standing_pose[j] = *value;
        }
        let mut leg_joints = [[None; LegJoint::ALL.len()]; 4];
        for leg in Leg::ALL {
            for (k, slot) in LegJoint::ALL.into_iter().enumerate() {
                leg_joints[leg.index()][k] =
                    model.joint_index(&format!("{}_{}", leg.prefix(), slot.suffix()));
                if let Some(j) = leg_joints[leg.index()][k] {
                    let kind = model.joint(j).kind;
                    let expected = if slot.is_linear() {
                        JointKind::Prismatic
                    } else {
                        JointKind::Revolute
                    };
                    if kind != expected {
                        return Err(DescriptionError::Invalid {
                            file: urdf_source.to_string(),
                            what: format!("joint '{}' must be {expected:?}", model.joint(j).name),
                        });
                    }
                }
            }
        }
        if !(extras.standing_height > 0.0 && extras.standing_height.is_finite()) {
            return Err(bad(format!(
                "standing_height: must be finite and > 0, got {}",
                extras.standing_height
            )));
        }
        if let Some(w) = extras.wsm_width
            && !(w > 0.0 && w.is_finite())
        {
            return Err(bad(format!("wsm_width: must be finite and > 0, got {w}")));
        }
        if let Some(a) = extras.stumble_ankle
            && !(a > 0.0 && a.is_finite())
        {
            return Err(bad(format!(
                "stumble_ankle: must be finite and > 0, got {a}"
            )));
        }
        if extras.stumble_ankle.is_some()
            && let Some(leg) = Leg::ALL
                .into_iter()
                .find(|l| leg_joints[l.index()][LegJoint::Ankle.index()].is_none())
        {
            return Err(bad(format!(
                "stumble_ankle: the stumble is read from the ankle, but leg {} has no ankle joint",
                leg.prefix()
            )));
        }
        if let Some(what) = massless_motion(&model, &standing_pose) {
            return Err(DescriptionError::Invalid {
                file: urdf_source.to_string(),
                what,
            });
        }
        Ok(Robot {
            name: extras.name,
            model,
            contacts,
            imu,
            standing_height: extras.standing_height,
            wsm_width: extras.wsm_width,
            stumble_ankle: extras.stumble_ankle,
            standing_pose,
            leg_joints,
            urdf: urdf.to_string(),
            urdf_source: urdf_source.to_string(),
        })
    }

    /// The model joint index of a leg's joint slot.
    pub fn leg_joint(&self, leg: Leg, joint: LegJoint) -> Option<usize> {
        self.leg_joints[leg.index()][joint.index()]
    }
}

/// What of the model moves no mass at the standing pose, if anything: a free base with no mass, or a joint whose
/// links below carry neither mass nor rotor inertia. Its row of the mass matrix is zero, so no forward dynamics can
/// be solved; refused where the description is read, the file is named instead of the plant failing at its first
/// step.
#[allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x > 0)` on purpose: it also rejects NaN.
fn massless_motion(model: &Model, standing_pose: &[f64]) -> Option<String> {
    let state = State {
        position: Vector3::zeros(),
        orientation: UnitQuaternion::identity(),
        twist: Motion::zeros(),
        q: standing_pose.to_vec(),
        qd: vec![0.0; standing_pose.len()],
    };
    let mut kin = Kinematics::new(model);
    kin.update(model, &state);
    let h = mass_matrix(model, &kin);
    if h.clone().cholesky().is_some() {
        return None;
    }
    let scale = h.diagonal().amax();
    let massless = |c: usize| !(h[(c, c)] > 1e-12 * scale.max(f64::MIN_POSITIVE));
    if model.is_floating() && (0..6).any(massless) {
        return Some(
            "the floating base and its links carry no mass: give the links <inertial> masses"
                .into(),
        );
    }
    let what = match (0..model.joint_count()).find(|&j| massless(column_of_joint(model, j))) {
        Some(j) => format!(
            "joint '{}' moves no mass: the links below it have neither mass nor inertia (nor the joint an \
             armature)",
            model.joint(j).name
        ),
        None => "the mass matrix at the standing pose is not positive definite: check the links' inertia tensors"
            .into(),
    };
    Some(what)
}

fn toml_error(source: &str, e: toml::de::Error) -> DescriptionError {
    DescriptionError::Invalid {
        file: source.to_string(),
        what: e.message().to_string() + &span_note(&e),
    }
}

fn span_note(e: &toml::de::Error) -> String {
    e.span()
        .map(|s| format!(" (at byte {})", s.start))
        .unwrap_or_default()
}

/// The error for a robot name that is neither built in nor an extras file, listing the built-in names.
fn unknown_robot(name: &str) -> DescriptionError {
    DescriptionError::UnknownRobot {
        name: name.to_string(),
        known: Robot::builtin_names().collect::<Vec<_>>().join(", "),
    }
}
