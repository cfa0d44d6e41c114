use spinal_controller::{Controller, ControllerParams, MECHANISMS, PRESETS, preset};

#[test]
fn every_preset_round_trips_through_toml() {
    for name in PRESETS {
        let p = preset(name).unwrap();
        let text = p.to_toml();
        let back =
            ControllerParams::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
        assert_eq!(back, p, "{name}");
        assert_eq!(back.preset, *name);
    }
}

#[test]
fn unknown_keys_are_errors_naming_the_key() {
    let text = preset("tekken-walk").unwrap().to_toml();
    let bad = text.replacen("[cpg.oscillator]\n", "[cpg.oscillator]\ntua = 0.04\n", 1);
    assert_ne!(bad, text);
    let e = ControllerParams::from_toml(&bad).unwrap_err();
    assert_eq!(e.key, "cpg.oscillator.tua", "{e}");
    assert!(e.reason.contains("unknown field"), "{e}");

    let bad = text.replacen(
        "[reflex.stretch_reflex]\n",
        "[reflex.stretch_reflex]\ngain = 1.0\n",
        1,
    );
    assert_ne!(bad, text);
    assert_eq!(
        ControllerParams::from_toml(&bad).unwrap_err().key,
        "reflex.stretch_reflex.gain"
    );
}

#[test]
fn out_of_range_values_are_errors_naming_the_key() {
    let mut p = preset("tekken-walk").unwrap();
    p.cpg.as_mut().unwrap().oscillator.tau = -0.1;
    let text = p.to_toml();
    let e = ControllerParams::from_toml(&text).unwrap_err();
    assert_eq!(e.to_string(), "cpg.oscillator.tau: must be > 0, got -0.1");

    let mut p = preset("tekken2-trot").unwrap();
    p.reflex.as_mut().unwrap().stretch_reflex.timing.active_time = -1.0;
    assert_eq!(
        p.validate().unwrap_err().key,
        "reflex.stretch_reflex.timing.active_time"
    );

    // τ = 0.12·WSM may lower τ to tau_min, below which the oscillator's RK4 sub-step is too long.
    let mut p = preset("tekken2-trot").unwrap();
    let cpg = p.cpg.as_mut().unwrap();
    cpg.responses.wsm_tau.enabled = true;
    cpg.responses.wsm_tau.tau_min = 0.001;
    let e = p.validate().unwrap_err();
    assert_eq!(e.key, "cpg.responses.wsm_tau.tau_min", "{e}");
    assert!(e.reason.contains("max_substep"), "{e}");
    p.cpg.as_mut().unwrap().responses.wsm_tau.enabled = false;
    assert_eq!(p.validate(), Ok(()), "off, τ never leaves its own value");

    let mut p = preset("owaki-walk").unwrap();
    p.phase.as_mut().unwrap().stance_amplitude = 0.2;
    assert_eq!(p.validate().unwrap_err().key, "phase.stance_amplitude");

    let mut p = preset("patrush-trot").unwrap();
    p.cpg.as_mut().unwrap().weights.0[1][1] = 0.5;
    assert_eq!(p.validate().unwrap_err().key, "cpg.weights[1][1]");

    // A wrong type is named too.
    let text =
        preset("tekken-walk")
            .unwrap()
            .to_toml()
            .replacen("beta = 3.0", "beta = \"three\"", 1);
    assert_eq!(
        ControllerParams::from_toml(&text).unwrap_err().key,
        "cpg.oscillator.beta"
    );
    assert!(Controller::from_toml("nonsense").is_err());
    assert!(preset("tekken3").is_err());
}

#[test]
fn every_mechanism_is_switched_by_its_name_at_its_key() {
    for (name, key) in MECHANISMS {
        let base = if *name == "load_feedback" {
            "owaki-walk"
        } else {
            "tekken2-trot"
        };
        let mut p = preset(base).unwrap();
        p.set_enabled(name, true).unwrap();
        let on: toml::Value = toml::from_str(&p.to_toml()).unwrap();
        p.set_enabled(name, false).unwrap();
        let off: toml::Value = toml::from_str(&p.to_toml()).unwrap();
        let lookup = |v: &toml::Value| {
            key.split('.').fold(v.clone(), |v, k| {
                v.get(k).unwrap_or_else(|| panic!("{key}")).clone()
            })
        };
        assert_eq!(lookup(&on), toml::Value::Boolean(true), "{name}");
        assert_eq!(lookup(&off), toml::Value::Boolean(false), "{name}");
        // Nothing else changed.
        let mut on_flat = on.clone();
        let set = |v: &mut toml::Value| {
            let mut cur = v;
            let parts: Vec<&str> = key.split('.').collect();
            for k in &parts[..parts.len() - 1] {
                cur = cur.get_mut(*k).unwrap();
            }
            cur.as_table_mut()
                .unwrap()
                .insert(parts[parts.len() - 1].into(), toml::Value::Boolean(false));
        };
        set(&mut on_flat);
        assert_eq!(on_flat, off, "{name} must only flip its own flag");
    }
    let mut p = preset("owaki-walk").unwrap();
    assert!(
        p.set_enabled("stretch_reflex", false).is_err(),
        "no reflex layer in the phase preset"
    );
    assert_eq!(
        p.set_enabled("no_such_reflex", false).unwrap_err().key,
        "no_such_reflex"
    );
}

#[test]
fn get_reads_a_key_as_set_writes_it() {
    let mut p = preset("tekken2-trot").unwrap();
    p.set("cpg.weights[1][0]", "-0.25")
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        p.get("cpg.weights[1][0]").unwrap(),
        serde_json::json!(-0.25)
    );
    let e = p.get("cpg.weights[9][0]").unwrap_err();
    assert_eq!(e.key, "cpg.weights[9][0]");
    assert!(e.reason.contains("index 9"), "{e}");
}

/// The muscle stiffness model softens the stance knee's PD (seed 002 §4.2: the softer stretch reflex keeps the knee
/// bent). On a PD at its torque limit a softer gain changes no torque, which made E6 a coin flip until session 22
/// (components/NOTEBOOK.md, "patrush-trot with a stance knee the muscle stiffness model can soften"). So from the
/// curve's start to 0.42 rad, the most bent fore landing on E6's bump (`stiffness_probe`), patrush-trot's stance PD
/// must stay under the knee's limit and the curve must lower its torque.
#[test]
fn patrush_trots_stance_knee_is_softened_below_its_torque_limit() {
    let reflex = preset("patrush-trot").unwrap().reflex.unwrap();
    let pd = reflex.oscillator_torque.unwrap();
    let curve = reflex.muscle_stiffness;
    assert!(curve.enabled);
    for i in 0..=20 {
        let knee = curve.full_until + (0.42 - curve.full_until) * f64::from(i) / 20.0;
        let torque = |factor: f64| pd.knee_stance_gain * factor * (knee - pd.knee_stance_target);
        let (nominal, softened) = (torque(1.0), torque(curve.factor(knee)));
        assert!(
            nominal < reflex.torque_limits.knee,
            "knee {knee:.3} rad: the stance PD asks {nominal:.2} N m, over the {} N m limit",
            reflex.torque_limits.knee
        );
        if i > 0 {
            assert!(softened < nominal, "knee {knee:.3} rad: not softened");
        }
    }
}
