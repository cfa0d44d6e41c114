//! The paper experiments (scenarios/experiments/E*.toml): every file loads and its criteria parse (fast), and each
//! experiment, run with and without its mechanism, comes out as its file records (`reproduced`): a row that
//! starts or stops reproducing fails its test until the file (and the README's table) says so.

use std::path::{Path, PathBuf};

use spinal_runner::experiments::{self, Experiment, Row};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/experiments")
}

#[test]
fn every_experiment_of_the_design_table_has_a_file_that_loads() {
    let all = experiments::load_dir(&dir()).unwrap_or_else(|e| panic!("{e}"));
    let numbers: Vec<u32> = all.iter().map(Experiment::number).collect();
    assert_eq!(
        numbers,
        (1..=22).collect::<Vec<_>>(),
        "E1–E22, one file each"
    );
    for e in &all {
        let file = Path::new(&e.source).file_name().unwrap().to_str().unwrap();
        assert_eq!(
            file,
            format!("E{:02}.toml", e.number()),
            "{}: the file is named by its id",
            e.id
        );
        assert!(
            e.with.name.starts_with(&format!("{} ", e.id)),
            "{}: the scenario's name starts with the id, got '{}'",
            e.id,
            e.with.name
        );
        assert!(
            !(e.expect_with.is_empty() && e.expect_without.is_empty() && e.compare.is_empty()),
            "{}",
            e.id
        );
    }
}

/// Runs one experiment with and without its mechanism.
fn row(id: u32) -> Row {
    let path = dir().join(format!("E{id:02}.toml"));
    let e = Experiment::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut rows = experiments::run_all(std::slice::from_ref(&e), || {});
    rows.pop().expect("one row")
}

macro_rules! experiment_tests {
    ($($name:ident = $id:literal),* $(,)?) => {$(
        /// The run's outcome equals the status its file records.
        #[test]
        #[cfg_attr(debug_assertions, ignore = "full closed-loop runs: cargo test --release")]
        fn $name() {
            let r = row($id);
            assert!(r.error.is_none(), "{:?}", r.error);
            assert_eq!(
                r.reproduced,
                r.recorded,
                "E{}: the file records reproduced = {}, the runs give {}; update the file and the README:\n{}",
                $id,
                r.recorded,
                r.reproduced,
                experiments::table(std::slice::from_ref(&r))
            );
        }
    )*};
}

experiment_tests! {
    e01_stretch_reflex = 1,
    e02_flexor_reflex_over_a_box = 2,
    e03_u0_raised_at_a_step = 3,
    e04_pronk_entrainment = 4,
    e05_pronk_to_bound = 5,
    e06_muscle_stiffness = 6,
    e07_vestibulospinal_reflex = 7,
    e08_cerebellar_tau = 8,
    e09_reflex_coordination = 9,
    e10_theta_stance_walk_to_trot = 10,
    e11_tonic_labyrinthine_roll = 11,
    e12_tonic_labyrinthine_pitch_bound = 12,
    e13_stumble_flexor_reflex = 13,
    e14_sideways_stepping = 14,
    e15_corrective_stepping = 15,
    e16_crossed_flexor = 16,
    e17_natural_ground = 17,
    e18_wsm_tau = 18,
    e19_gait_from_equal_phases = 19,
    e20_fore_and_hind_load = 20,
    e21_stand_and_walk_by_omega = 21,
    e22_omega_raised = 22,
}
