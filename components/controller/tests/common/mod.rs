//! What several controller tests share.

use spinal_msgs::{Commands, Leg, Sensors};

/// A deterministic, plant-free sensor script that exercises contacts, stumbles, attitude and, through the
/// commands fed back into the hip angles, the reflexes.
pub fn sensors(k: usize, last: &Commands) -> Sensors {
    let t = k as f64 * 0.001;
    let mut s = Sensors {
        time: t,
        ..Default::default()
    };
    for leg in Leg::ALL {
        let i = leg.index();
        let phase =
            2.0 * std::f64::consts::PI * (t / 0.5 + if i == 0 || i == 3 { 0.0 } else { 0.5 });
        let l = &mut s.legs[i];
        l.hip_pitch.angle = -0.6 + 0.5 * phase.sin() + 0.01 * last.legs[i].hip_pitch;
        l.hip_pitch.rate = 0.5 * 4.0 * std::f64::consts::PI * phase.cos();
        l.knee.angle = 0.9 + 0.6 * phase.cos();
        // Now and then a leg misses the ground for a whole stance (the corrective stepping reflex's cue).
        l.foot_contact = phase.sin() < 0.0 && (k / 400) % 4 != i;
        l.toe_contact = (k / 37) % 11 == i;
        l.foot_load = if l.foot_contact {
            6.0 + 3.0 * phase.sin().abs()
        } else {
            0.0
        };
        l.hip_roll.angle = 0.01 * phase.sin();
    }
    s.gyro = [0.2 * (3.0 * t).sin(), -0.1 * (5.0 * t).cos(), 0.0];
    s.inclinometer.pitch = 0.3 * (0.7 * t).sin();
    s.inclinometer.roll = 0.1 * (1.3 * t).sin();
    s
}
