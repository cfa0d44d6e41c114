//! Setting one parameter by its dotted key: applied, typed, validated, named in every error, nothing changed on
//! error.

use spinal_controller::{Controller, ControllerParams};

fn tekken2() -> Controller {
    Controller::from_preset("tekken2-trot").unwrap()
}

#[test]
fn a_dotted_key_sets_one_parameter_and_keeps_the_rest() {
    let mut c = tekken2();
    let before = c.params().clone();
    c.set_param("reflex.spring_damper.fore.knee_c_gain", "20")
        .unwrap();
    let sd = c.params().reflex.as_ref().unwrap().spring_damper.unwrap();
    assert_eq!(sd.fore.knee_c_gain, 20.0);
    // Everything else is as it was.
    let mut expected = before.clone();
    expected
        .reflex
        .as_mut()
        .unwrap()
        .spring_damper
        .as_mut()
        .unwrap()
        .fore
        .knee_c_gain = 20.0;
    assert_eq!(c.params(), &expected);

    c.set_param("cpg.initial[2].u_e", "0.25").unwrap();
    assert_eq!(c.params().cpg.unwrap().initial[2].u_e, 0.25);
    c.set_param("reflex.stretch_reflex.enabled", "false")
        .unwrap();
    assert!(!c.params().reflex.as_ref().unwrap().stretch_reflex.enabled);
}

#[test]
fn bad_keys_and_values_are_refused_by_name_and_reason() {
    let mut c = tekken2();
    let before: ControllerParams = c.params().clone();
    let cases = [
        ("reflex.spring_damper.fore.knee_c_gain", "-1", "knee_c_gain"),
        ("reflex.corrective_stepping.slope_time", "-2", "must be"),
        (
            "reflex.spring_damper.fore.knee_c_gain",
            "\"stiff\"",
            "invalid type: string \"stiff\", expected f64",
        ),
        (
            "reflex.spring_damper.fore.knee_c_gain",
            "20 x",
            "invalid type: string \"20 x\", expected f64",
        ),
        (
            "reflex.spring_damper.fore.no_such_gain",
            "1",
            "no such parameter",
        ),
        ("cpg.initial[9].u_e", "1", "index 9"),
        (
            "reflex.spring_damper.fore.knee_c_gain.x",
            "1",
            "holds a value, not a table",
        ),
        ("", "1", "no such parameter"),
        // Tekken2's speed command (G5) overwrites the stance hip gain every period.
        (
            "reflex.spring_damper.hind.hip_c_gain.constant",
            "12",
            "set upper.speed",
        ),
    ];
    for (key, value, reason) in cases {
        let e = c.set_param(key, value).unwrap_err();
        assert!(
            e.key.contains(key) || key.contains(&e.key) && !e.key.is_empty(),
            "{key}={value}: error names {:?}",
            e.key
        );
        assert!(e.to_string().contains(reason), "{key}={value}: {e}");
        assert_eq!(c.params(), &before, "{key}={value} changed the parameters");
    }
}

#[test]
fn the_speed_commanded_key_is_refused_only_under_its_own_speed_command() {
    // Tekken's θ_stance command replaces the stance hip target, not the gain; Patrush has no spring-damper.
    let mut tekken = Controller::from_preset("tekken-walk").unwrap();
    let e = tekken
        .set_param("reflex.spring_damper.fore.hip_c_target", "-0.9")
        .unwrap_err();
    assert!(e.to_string().contains("theta_stance"), "{e}");
    tekken
        .set_param("reflex.spring_damper.fore.hip_c_gain.constant", "5")
        .unwrap();
    let mut tekken2 = tekken2();
    tekken2
        .set_param("reflex.spring_damper.fore.hip_c_target", "-1.0")
        .unwrap();
}

/// The upper-level commands are checked by what the parameters make of them: speed is a gain under
/// tekken2's stance-gain command and the ω factor of owaki's phase oscillators (not negative there), an angle
/// under tekken's θ_stance (any sign); turn within ±1.6 rad everywhere.
#[test]
fn upper_level_commands_are_checked_by_what_the_parameters_make_of_them() {
    use spinal_msgs::UpperLevel;
    let p = |name| spinal_controller::preset(name).unwrap();
    let command = |speed, turn| UpperLevel {
        u0: 1.0,
        speed,
        turn,
    };
    for gain_or_factor in ["tekken2-trot", "owaki-walk"] {
        let e = p(gain_or_factor)
            .check_upper_level(&command(-0.5, 0.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("upper.speed"), "{gain_or_factor}: {e}");
        p(gain_or_factor)
            .check_upper_level(&command(0.5, 0.0))
            .unwrap();
    }
    p("tekken-walk")
        .check_upper_level(&command(-0.9, 0.0))
        .unwrap();
    let e = p("tekken-walk")
        .check_upper_level(&command(-0.9, 5.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("upper.turn"), "{e}");
}
