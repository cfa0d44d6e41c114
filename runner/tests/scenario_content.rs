//! What scenarios carry beyond the plant: controller overrides, the seed and the timed events. Each event must show
//! in a short run exactly from its control period on, and bad entries must be refused with the key at fault.

use spinal_runner::{Override, Period, Scenario, run};

const BASE: &str =
    "name = \"t\"\nrobot = \"tekken2\"\npreset = \"tekken2-trot\"\nduration = 0.12\n";

fn periods(text: &str) -> Vec<Period> {
    let s = Scenario::parse(text, "t.toml").unwrap();
    let mut out = Vec::new();
    let summary = run(&s, |p, _| out.push(p)).unwrap();
    assert!(summary.stopped.is_none(), "{:?}", summary.stopped);
    out
}

/// The first period at which `f` differs between the run with the event and the one without.
fn first_difference<T: PartialEq>(event: &str, f: impl Fn(&Period) -> T) -> Option<usize> {
    let with = periods(&format!("{BASE}{event}"));
    let without = periods(BASE);
    assert_eq!(with.len(), without.len());
    (0..with.len()).find(|&k| f(&with[k]) != f(&without[k]))
}

#[test]
fn upper_level_events_act_from_their_control_period_on() {
    // At 0.05 s, h = 1 ms: period 50. The CPG state of a period is after advancing with that period's u0.
    let at = "[[event]]\nat = 0.05\n";
    assert_eq!(
        first_difference(&format!("{at}u0 = 2.0\n"), |p| p.cpg),
        Some(50)
    );
    assert_eq!(
        first_difference(&format!("{at}turn = 0.2\n"), |p| p.commands.legs),
        Some(50)
    );
    assert_eq!(
        // tekken2-trot's speed command is the stance hip gain G5 (2.91 in the preset).
        first_difference(&format!("{at}speed = 2.0\n"), |p| p.commands.legs),
        Some(50)
    );
    // `at` between two communication points acts at the next one.
    assert_eq!(
        first_difference("[[event]]\nat = 0.0495\nu0 = 2.0\n", |p| p.cpg),
        Some(50)
    );
}

#[test]
fn a_load_and_a_push_change_the_motion_from_the_next_period_on() {
    // The truth of period k is at t_k, before the plant carries the load over [t_k, t_k + h].
    let position = |p: &Period| p.truth.position;
    let load = "[[event]]\nat = 0.05\nload = { mass = 1.0, position = [0.1, 0.0, 0.0] }\n";
    assert_eq!(first_difference(load, position), Some(51));
    // A sideways push of 30 N for 20 ms gives the trunk a sideways speed; none before it.
    let push = "[[event]]\nat = 0.05\npush = { force = [0.0, 30.0, 0.0], duration = 0.02 }\n";
    assert_eq!(first_difference(push, position), Some(51));
    let with = periods(&format!("{BASE}{push}"));
    let without = periods(BASE);
    let dv = with[70].truth.linear_velocity[1] - without[70].truth.linear_velocity[1];
    // 30 N × 0.02 s on 4.3 kg is 0.14 m/s for a free body; the legs on the ground take some of it.
    assert!(dv > 0.03, "sideways speed gained {dv}");
    // The push is held over periods 50..70 and no longer.
    let mut lp = Scenario::parse(&format!("{BASE}{push}"), "t.toml")
        .unwrap()
        .build()
        .unwrap();
    let mut held = Vec::new();
    for _ in 0..80 {
        lp.step().unwrap();
        held.push(lp.plant.trunk_force()[1]);
    }
    assert_eq!(held[49], 0.0);
    assert!(held[50..70].iter().all(|f| *f == 30.0));
    assert!(held[70..].iter().all(|f| *f == 0.0));
}

#[test]
fn a_switch_changes_a_controller_parameter_mid_run() {
    // Both knee gains, so the switch shows whatever state the fore legs are in.
    let event = "[[event]]\nat = 0.05\nswitch = { key = \"reflex.spring_damper.fore.knee_c_gain\", value = 0.0 }\n\
                 [[event]]\nat = 0.05\nswitch = { key = \"reflex.spring_damper.fore.knee_ab_gain\", value = 0.0 }\n";
    let k = first_difference(event, |p| p.commands.legs).expect("the switch shows");
    assert!(k >= 50, "not before the event: {k}");
    let off = "[[event]]\nat = 0.0\nswitch = { key = \"reflex.stretch_reflex.enabled\", value = false }\n";
    let s = Scenario::parse(&format!("{BASE}{off}"), "t.toml").unwrap();
    let mut lp = s.build().unwrap();
    lp.step().unwrap();
    assert!(
        !lp.controller
            .params()
            .reflex
            .as_ref()
            .unwrap()
            .stretch_reflex
            .enabled
    );
}

#[test]
fn controller_overrides_and_set_reach_the_built_controller() {
    let text = format!(
        "{BASE}[controller]\nreflex.spring_damper.fore.knee_c_gain = 20\n\"reflex.stretch_reflex.enabled\" = false\n"
    );
    let mut s = Scenario::parse(&text, "t.toml").unwrap();
    let gain = |s: &Scenario| {
        let p = s.build().unwrap().controller.params().clone();
        let v = serde_json::to_value(&p).unwrap();
        v.pointer("/reflex/spring_damper/fore/knee_c_gain")
            .and_then(|v| v.as_f64())
            .unwrap()
    };
    assert_eq!(gain(&s), 20.0);
    assert!(
        !s.build()
            .unwrap()
            .controller
            .params()
            .reflex
            .as_ref()
            .unwrap()
            .stretch_reflex
            .enabled
    );
    // `--set` over the file: a controller key, and a key of the scenario itself.
    s.set(&Override::parse("reflex.spring_damper.fore.knee_c_gain=25").unwrap())
        .unwrap();
    s.set(&Override::parse("duration=0.5").unwrap()).unwrap();
    s.set(&Override::parse("terrain.ground.pitch_deg=3").unwrap())
        .unwrap();
    assert_eq!(gain(&s), 25.0);
    assert_eq!(s.duration, 0.5);
    assert_eq!(s.terrain.ground.pitch_deg, 3.0);
    let e = s.set(&Override::parse("duration=-1").unwrap()).unwrap_err();
    assert_eq!(e.fault.key, "duration");
    assert_eq!(s.duration, 0.5, "a refused set changes nothing");
}

#[test]
fn the_seed_redraws_the_noise_and_the_pebbles() {
    let noisy = "[plant.noise]\njoint_angle = 0.01\n[[terrain.feature]]\nkind = \"pebbles\"\nx = [0.5, 1.0]\ny = [-0.2, 0.2]\ndensity = 50.0\nmin_size = 0.005\nmax_size = 0.01\nseed = 3\n";
    let sensors = |seed: u64| {
        let s = Scenario::parse(&format!("{BASE}seed = {seed}\n{noisy}"), "t.toml").unwrap();
        let mut lp = s.build().unwrap();
        let pebbles: Vec<_> = lp.plant.terrain().pebbles().collect();
        (
            lp.plant.sensors().legs[0].knee.angle,
            format!("{pebbles:?}"),
        )
    };
    let (a, b, a_again) = (sensors(1), sensors(2), sensors(1));
    assert_eq!(a, a_again, "same seed, same draws");
    assert_ne!(a.0, b.0, "the noise follows the seed");
    assert_ne!(a.1, b.1, "the pebbles follow the seed");
    let e = Scenario::parse(
        &format!("{BASE}seed = 1\n[plant.noise]\nseed = 4\n"),
        "t.toml",
    )
    .unwrap_err();
    assert_eq!(e.fault.key, "seed", "{e}");
}

#[test]
fn bad_events_and_overrides_name_file_key_and_reason() {
    let err = |extra: &str| Scenario::parse(&format!("{BASE}{extra}"), "bad.toml").unwrap_err();
    let cases = [
        ("[[event]]\nat = 5.0\nu0 = 1\n", "event[0].at", "duration"),
        ("[[event]]\nat = 0.01\n", "event[0]", "does nothing"),
        ("[[event]]\nat = 0.01\nturn = 9\n", "event[0].turn", "9"),
        (
            "[[event]]\nat = 0.01\nload = { mass = -1, position = [0, 0, 0] }\n",
            "event[0].load.mass",
            "> 0",
        ),
        (
            "[[event]]\nat = 0.01\npush = { force = [1, 0, 0], duration = 0 }\n",
            "event[0].push.duration",
            "> 0",
        ),
        (
            "[[event]]\nat = 0.01\nswitch = { key = \"reflex.strech_reflex.enabled\", value = false }\n",
            "event[0].switch.key",
            "strech_reflex",
        ),
        (
            "[[event]]\nat = 0.01\nswitch = { key = \"upper.u0\", value = 1 }\n",
            "event[0].switch.key",
            "u0, speed and turn",
        ),
        (
            "[[event]]\nat = 0.01\njump = 1\n",
            "event[0].jump",
            "unknown field",
        ),
        (
            "[controller]\nreflex.spring_damper.fore.knee_c_gain = \"high\"\n",
            "controller.reflex.spring_damper.fore.knee_c_gain",
            "string",
        ),
        (
            "[controller]\ncpg.oscillator.tau = -1\n",
            "controller.cpg.oscillator.tau",
            "> 0",
        ),
        (
            "[controller]\nreflex.nope = 1\n",
            "controller.reflex.nope",
            "no 'nope'",
        ),
        // The plant's settings, refused before anything runs: a negative σ used to flip the sample's sign, a
        // negative limit stiffness push joints out, a negative threshold close the foot switch on any contact.
        (
            "[plant.noise]\ngyro = -0.01\n",
            "plant.noise.gyro",
            "must be finite and ≥ 0, got -0.01",
        ),
        (
            "[plant.noise]\ninclinometer = nan\n",
            "plant.noise.inclinometer",
            "got NaN",
        ),
        (
            "[plant]\njoint_limit_stiffness = -50\n",
            "plant.joint_limit_stiffness",
            "≥ 0",
        ),
        (
            "[plant]\nfoot_switch_threshold = -0.2\n",
            "plant.foot_switch_threshold",
            "≥ 0",
        ),
        (
            "[terrain.ground]\nheight = nan\n",
            "terrain.ground.height",
            "must be finite",
        ),
        (
            "[[terrain.feature]]\nkind = \"heightfield\"\norigin = [1, -1]\nspacing = 1\nrows = 2\ncols = 2\nheights = [0, 0.1, 0, 0]\n",
            "terrain.feature[0].heights",
            "would find itself 0.100 m deep",
        ),
    ];
    for (extra, key, reason) in cases {
        let e = err(extra);
        assert_eq!(
            (e.file.as_str(), e.fault.key.as_str()),
            ("bad.toml", key),
            "{e}"
        );
        assert!(e.fault.reason.contains(reason), "{extra}: {e}");
    }
}

/// Every scenario file of the repository (the experiments' among them) parses and builds.
/// A load's link is the robot's business: a file naming one the robot lacks parses, and is refused by key before
/// the run starts, not when the event comes.
#[test]
fn a_load_on_a_link_the_robot_lacks_is_refused_before_the_run() {
    let text = format!(
        "{BASE}[[event]]\nat = 0.1\nload = {{ link = \"tail\", mass = 0.2, position = [0, 0, 0] }}\n"
    );
    let s = Scenario::parse(&text, "t.toml").unwrap();
    let e = s
        .build()
        .err()
        .expect("no link tail on tekken2")
        .to_string();
    assert!(
        e.contains("t.toml")
            && e.contains("event[0].load.link: the robot tekken2 has no link \"tail\""),
        "{e}"
    );
    let on_the_trunk = text.replace("\"tail\"", "\"body\"");
    assert!(
        Scenario::parse(&on_the_trunk, "t.toml")
            .unwrap()
            .build()
            .is_ok()
    );
}

#[test]
fn every_scenario_file_parses_and_builds() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            s.build()
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            seen += 1;
        }
    }
    assert!(seen >= 1, "no scenario files in {}", dir.display());
}

/// The README's scenario example is a valid scenario (the documentation cannot drift from the parser).
#[test]
fn the_readme_example_parses() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
    let section = &readme[readme.find("### Scenarios").expect("the section")..];
    let start = section.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let block = &section[start..start + section[start..].find("```").unwrap()];
    let s = Scenario::parse(
        &format!(
            "{}duration = 6.0\n{block}",
            BASE.replace("duration = 0.12\n", "")
        ),
        "README.md",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        (s.seed, s.events.len(), s.controller.len()),
        (Some(7), 2, 3)
    );
}
