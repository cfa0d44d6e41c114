//! `spinal experiments`: the table on stdout, the rows as JSON with a boolean `reproduced`, the plots, and an exit
//! status that says whether every row was reproduced.

use std::process::Command;

fn spinal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spinal"))
}

#[test]
#[cfg_attr(debug_assertions, ignore = "closed-loop runs: cargo test --release")]
fn one_experiment_prints_its_row_writes_json_and_plots_and_exits_by_its_outcome() {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("spinal-experiments-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let json = out.join("rows.json");
    let plots = out.join("plots");
    let run = spinal()
        .args(["experiments", "--only", "E20", "--json"])
        .arg(&json)
        .arg("--plots")
        .arg(&plots)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("| E20 | 004 | owaki |"), "{stdout}");
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 1);
    let reproduced = rows[0]["reproduced"].as_bool().expect("a boolean");
    assert_eq!(
        run.status.success(),
        reproduced,
        "exit status follows the row"
    );
    assert!(!reproduced || run.status.code() == Some(0));
    for stem in ["E20-with-gait", "E20-without-gait", "E20-hildebrand"] {
        for ext in ["svg", "png"] {
            assert!(
                plots.join(format!("{stem}.{ext}")).is_file(),
                "{stem}.{ext}"
            );
        }
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn an_unknown_experiment_is_refused_by_name() {
    let run = spinal()
        .args(["experiments", "--only", "E99"])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("no experiment E99"), "{stderr}");
}

#[test]
fn a_set_a_row_cannot_take_is_refused_before_any_run_naming_its_file() {
    // Patrush's controller drives its hips from the oscillators and has no virtual spring–damper.
    let run = spinal()
        .args(["experiments", "--only", "E1,E13", "--set"])
        .arg("reflex.spring_damper.fore.hip_c_target=-1.7")
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("E01.toml: --set reflex.spring_damper.fore.hip_c_target")
            && stderr.contains("no 'spring_damper' in 'reflex'"),
        "{stderr}"
    );
    assert!(String::from_utf8_lossy(&run.stdout).is_empty());
}
