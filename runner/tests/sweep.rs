//! Sweeps: every grid point is the run `spinal run --set` would make, whatever thread ran it.

use spinal_runner::sweep::{self, Vary};
use spinal_runner::{Override, Scenario, run};

const BASE: &str =
    "name = \"t\"\nrobot = \"tekken2\"\npreset = \"tekken2-trot\"\nduration = 0.05\n";

#[test]
fn every_point_is_the_run_of_its_values_and_the_tables_hold_them_all() {
    let base = Scenario::parse(BASE, "t.toml").unwrap();
    let varies = [
        Vary::parse("duration=0.02:0.04:2").unwrap(),
        Vary::parse("reflex.spring_damper.hind.knee_c_gain=1:4:2").unwrap(),
    ];
    let done = std::sync::atomic::AtomicUsize::new(0);
    let points = sweep::sweep(&base, &varies, || {
        done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(points.len(), 4);
    assert_eq!(done.into_inner(), 4);
    for p in &points {
        let s = p.summary.as_ref().expect("each point runs");
        // The varied duration is the simulated time.
        assert!((s.duration - p.values[0]).abs() < 1e-12, "{:?}", p.values);
        let mut alone = base.clone();
        alone
            .set(&Override::parse(&format!("duration={}", p.values[0])).unwrap())
            .unwrap();
        alone
            .set(
                &Override::parse(&format!(
                    "reflex.spring_damper.hind.knee_c_gain={}",
                    p.values[1]
                ))
                .unwrap(),
            )
            .unwrap();
        let one = run(&alone, |_, _| {}).unwrap();
        assert_eq!(one.metrics, s.metrics, "the same run as on its own");
    }
    assert_ne!(
        points[0].summary.as_ref().unwrap().metrics,
        points[1].summary.as_ref().unwrap().metrics,
        "the gain reaches the controller"
    );
    let csv = sweep::csv(&varies, &points);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 5);
    let header: Vec<&str> = lines[0].split(',').collect();
    for column in [
        "duration",
        "reflex.spring_damper.hind.knee_c_gain",
        "distance",
        "mean_speed",
        "gait",
        "duty_factors[0]",
        "min_wsm",
        "stance_slip",
        "cost_of_transport",
        "fell_at",
        "error",
    ] {
        assert!(header.contains(&column), "{column} in {header:?}");
    }
    assert!(
        lines[1..]
            .iter()
            .all(|l| l.split(',').count() == header.len())
    );
    let json: serde_json::Value = serde_json::from_str(&sweep::json(&varies, &points)).unwrap();
    assert_eq!(json["points"].as_array().unwrap().len(), 4);
    assert_eq!(
        json["vary"][1]["key"],
        "reflex.spring_damper.hind.knee_c_gain"
    );
    let map = sweep::success_figure("t", &varies, &points, 0.05);
    assert!(map.png().len() > 100);
}

#[test]
fn a_bad_vary_fails_before_anything_runs() {
    let base = Scenario::parse(BASE, "t.toml").unwrap();
    let varies = [Vary::parse("duration=-1:0.02:2").unwrap()];
    let e = sweep::sweep(&base, &varies, || panic!("nothing may run")).unwrap_err();
    assert!(e.contains("duration") && e.contains("must be in"), "{e}");
    let varies = [Vary::parse("reflex.nope=0:1:2").unwrap()];
    let e = sweep::sweep(&base, &varies, || panic!("nothing may run")).unwrap_err();
    assert!(e.contains("no 'nope'"), "{e}");
}
