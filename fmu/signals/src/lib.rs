//! Variable names of the signals that cross between the two FMUs, written once so that the plant's outputs and
//! the controller's inputs carry the same names (and an SSP can connect them by name).
//!
//! Naming convention (`variableNamingConvention="structured"`): the leg prefix of `spinal-msgs` (`lf`, `lh`, `rf`,
//! `rh` = legs 1..4 of the papers), then the joint suffix and the quantity:
//! `lf.hip_pitch.angle`, `lf.hip_pitch.rate`, `lf.hip_pitch.torque`, `lf.foot_contact`, `lf.toe_contact`,
//! `lf.foot_load`; body signals `gyro.x|y|z` and `inclinometer.pitch|roll`. SI units, sign conventions of
//! `spinal-msgs`.

use spinal_fmi2::{Causality, Value, VarType, Variable};
use spinal_msgs::{Leg, LegJoint, Sensors};

/// Where a sensor variable lives in [`Sensors`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SensorSlot {
    Angle(Leg, LegJoint),
    Rate(Leg, LegJoint),
    FootContact(Leg),
    ToeContact(Leg),
    FootLoad(Leg),
    Gyro(usize),
    /// 0 = pitch, 1 = roll.
    Inclinometer(usize),
}

/// A signal as an input (its start value holds until the master sets one) or as an output calculated by the
/// model.
fn var(
    name: String,
    description: String,
    causality: Causality,
    ty: VarType,
    start: Value,
) -> Variable {
    match causality {
        Causality::Input => Variable::input(name, description, ty, start),
        _ => Variable::calculated_output(name, description, ty),
    }
}

/// The sensor signals (DESIGN.md §3), as inputs (controller) or outputs (plant).
pub fn sensor_variables(causality: Causality) -> Vec<(Variable, SensorSlot)> {
    let mut out = Vec::new();
    for leg in Leg::ALL {
        let p = leg.prefix();
        for joint in LegJoint::ALL {
            let j = joint.suffix();
            let (u, ur) = if joint.is_linear() {
                ("m", "m/s")
            } else {
                ("rad", "rad/s")
            };
            out.push((
                var(
                    format!("{p}.{j}.angle"),
                    format!("{p} {j} position (pitch joints: toe forward +; hip yaw and hip roll: toe left +; extension: lengthening +)"),
                    causality,
                    VarType::real(u),
                    Value::Real(0.0),
                ),
                SensorSlot::Angle(leg, joint),
            ));
            out.push((
                var(
                    format!("{p}.{j}.rate"),
                    format!("{p} {j} rate"),
                    causality,
                    VarType::real(ur),
                    Value::Real(0.0),
                ),
                SensorSlot::Rate(leg, joint),
            ));
        }
        out.push((
            var(
                format!("{p}.foot_contact"),
                format!("{p} foot contact switch: the sole presses on the ground"),
                causality,
                VarType::Boolean,
                Value::Boolean(false),
            ),
            SensorSlot::FootContact(leg),
        ));
        out.push((
            var(
                format!("{p}.toe_contact"),
                format!("{p} stumble sensor: the toe switch touches an obstacle (Tekken2: its ankle bent toe-back past 5 deg)"),
                causality,
                VarType::Boolean,
                Value::Boolean(false),
            ),
            SensorSlot::ToeContact(leg),
        ));
        out.push((
            var(
                format!("{p}.foot_load"),
                format!("{p} foot normal load"),
                causality,
                VarType::real("N"),
                Value::Real(0.0),
            ),
            SensorSlot::FootLoad(leg),
        ));
    }
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        out.push((
            var(
                format!("gyro.{axis}"),
                format!("body angular velocity about the body {axis} axis (rate gyro)"),
                causality,
                VarType::real("rad/s"),
                Value::Real(0.0),
            ),
            SensorSlot::Gyro(k),
        ));
    }
    for (k, (axis, d)) in [("pitch", "nose up +"), ("roll", "right side down +")]
        .iter()
        .enumerate()
    {
        out.push((
            var(
                format!("inclinometer.{axis}"),
                format!("body {axis} from gravity, {d}"),
                causality,
                VarType::real("rad"),
                Value::Real(0.0),
            ),
            SensorSlot::Inclinometer(k),
        ));
    }
    out
}

pub fn read_sensor(s: &Sensors, slot: SensorSlot) -> Value {
    match slot {
        SensorSlot::Angle(l, j) => Value::Real(s.leg(l).joint(j).angle),
        SensorSlot::Rate(l, j) => Value::Real(s.leg(l).joint(j).rate),
        SensorSlot::FootContact(l) => Value::Boolean(s.leg(l).foot_contact),
        SensorSlot::ToeContact(l) => Value::Boolean(s.leg(l).toe_contact),
        SensorSlot::FootLoad(l) => Value::Real(s.leg(l).foot_load),
        SensorSlot::Gyro(k) => Value::Real(s.gyro[k]),
        SensorSlot::Inclinometer(0) => Value::Real(s.inclinometer.pitch),
        SensorSlot::Inclinometer(_) => Value::Real(s.inclinometer.roll),
    }
}

/// Writes `v` into the sensor field of `slot`; an error if `v` is not of the slot's type.
pub fn write_sensor(s: &mut Sensors, slot: SensorSlot, v: &Value) -> Result<(), String> {
    // Each slot takes its own type only: a contact flag written as a number (or an angle as a flag) is a caller's
    // bug, reported rather than read as 0 or false.
    match slot {
        SensorSlot::Angle(l, j) => s.legs[l.index()].joint_mut(j).angle = v.real()?,
        SensorSlot::Rate(l, j) => s.legs[l.index()].joint_mut(j).rate = v.real()?,
        SensorSlot::FootContact(l) => s.legs[l.index()].foot_contact = v.boolean()?,
        SensorSlot::ToeContact(l) => s.legs[l.index()].toe_contact = v.boolean()?,
        SensorSlot::FootLoad(l) => s.legs[l.index()].foot_load = v.real()?,
        SensorSlot::Gyro(k) => s.gyro[k] = v.real()?,
        SensorSlot::Inclinometer(0) => s.inclinometer.pitch = v.real()?,
        SensorSlot::Inclinometer(_) => s.inclinometer.roll = v.real()?,
    }
    Ok(())
}

/// The joint torque signals (N m; N for the extension), as outputs (controller, exact start 0: nothing is
/// commanded before the first step) or inputs (plant).
pub fn torque_variables(causality: Causality) -> Vec<(Variable, (Leg, LegJoint))> {
    let mut out = Vec::new();
    for leg in Leg::ALL {
        let p = leg.prefix();
        for joint in LegJoint::ALL {
            let j = joint.suffix();
            let unit = if joint.is_linear() { "N" } else { "N.m" };
            let name = format!("{p}.{j}.torque");
            let description = format!(
                "{p} {j} commanded torque (force for the extension), after the torque limits"
            );
            let v = match causality {
                Causality::Output => {
                    Variable::exact_output(name, description, VarType::real(unit), Value::Real(0.0))
                }
                _ => var(
                    name,
                    description,
                    causality,
                    VarType::real(unit),
                    Value::Real(0.0),
                ),
            };
            out.push((v, (leg, joint)));
        }
    }
    out
}

/// The units the signal variables use, with their SI exponents.
pub fn units() -> Vec<spinal_fmi2::Unit> {
    use spinal_fmi2::Unit;
    vec![
        Unit::new("rad", 0, 0, 0, 1),
        Unit::new("rad/s", 0, 0, -1, 1),
        Unit::new("m", 0, 1, 0, 0),
        Unit::new("m/s", 0, 1, -1, 0),
        Unit::new("N", 1, 1, -2, 0),
        Unit::new("N.m", 1, 2, -2, 0),
        Unit::new("s", 0, 0, 1, 0),
        Unit::new("kg", 1, 0, 0, 0),
        Unit::new("J", 1, 2, -2, 0),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A value of the other type is refused and leaves the sensors as they were.
    #[test]
    fn write_sensor_checks_the_type() {
        let mut s = Sensors::default();
        let angle = SensorSlot::Angle(Leg::ALL[0], LegJoint::ALL[0]);
        let contact = SensorSlot::FootContact(Leg::ALL[0]);
        let e = write_sensor(&mut s, angle, &Value::Boolean(true)).unwrap_err();
        assert!(e.contains("Boolean") && e.contains("Real"), "{e}");
        let e = write_sensor(&mut s, contact, &Value::Real(1.0)).unwrap_err();
        assert!(e.contains("Real") && e.contains("Boolean"), "{e}");
        assert_eq!(s, Sensors::default());
        write_sensor(&mut s, angle, &Value::Real(0.5)).unwrap();
        write_sensor(&mut s, contact, &Value::Boolean(true)).unwrap();
        assert_eq!(read_sensor(&s, angle), Value::Real(0.5));
        assert_eq!(read_sensor(&s, contact), Value::Boolean(true));
    }
}
