//! The stages composed by hand, each in a controller of its own (as the Zenoh vestibular, cpg and reflex nodes
//! hold them), equal `Controller::step` bit for bit.

use spinal_controller::{Controller, PRESETS};
use spinal_msgs::Commands;

mod common;
use common::sensors;

/// Every float by its shortest round-trip text, so -0.0 ≠ 0.0 and NaN = NaN: equality of the bits.
fn bits<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap()
}

#[test]
fn stages_in_separate_controllers_compose_to_step_bit_for_bit() {
    let h = 0.001;
    let mut fed_back = 0;
    for name in PRESETS {
        let mut whole = Controller::from_preset(name).unwrap();
        let mut vestibular = Controller::from_preset(name).unwrap();
        let mut cpg = Controller::from_preset(name).unwrap();
        let mut reflex = Controller::from_preset(name).unwrap();
        let mut last = Commands::default();
        let mut changed = 0;
        for k in 0..3000 {
            let s = sensors(k, &last);
            let expected = whole.step(&s, h);

            let attitude = vestibular.vestibular_stage(&s, h);
            // The feedback of period k − 1, as the reflex node sends it to the cpg node.
            let feedback = reflex.reflex_feedback();
            fed_back += feedback.corrective_stepping.iter().filter(|a| **a).count();
            let out = cpg.cpg_stage(&s, &attitude, &feedback, h);
            let commands = reflex.reflex_stage(&s, &attitude, &out, h);

            assert_eq!(
                bits(&attitude),
                bits(whole.attitude()),
                "{name}: attitude at {k}"
            );
            assert_eq!(
                bits(&out.cpg),
                bits(whole.cpg_state()),
                "{name}: cpg at {k}"
            );
            assert_eq!(bits(&commands), bits(&expected), "{name}: commands at {k}");
            changed += usize::from(commands.legs != last.legs);
            last = commands;
        }
        assert!(
            changed > 100,
            "{name}: the commands hardly changed ({changed})"
        );
    }
    // The one backward link (reflex → cpg of the next period) was exercised, not just carried as false.
    assert!(
        fed_back > 0,
        "no preset ever fed the corrective stepping reflex back"
    );
}
