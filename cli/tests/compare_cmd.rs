//! `spinal compare` on small traces written here: a trace that stops early, or lacks a channel, fails and is
//! named, unless `--allow-partial`; identical traces pass.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::json;
use spinal_trace::{Channel, TraceMeta, TraceWriter};

fn spinal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spinal"))
}

/// A fixed-step trace: /sensors and, if `commands`, /commands every ms up to `until` s.
fn write(path: &Path, until: f64, commands: bool) {
    let mut w = TraceWriter::create(path, &TraceMeta::default()).unwrap();
    let steps = (until * 1e3).round() as u64;
    for k in 0..=steps {
        let t = k as f64 * 1e-3;
        w.write(
            Channel {
                topic: "/sensors",
                schema: "spinal.Sensors",
            },
            None,
            t,
            &json!({ "angle": t.sin() }),
        )
        .unwrap();
        if commands {
            w.write(
                Channel {
                    topic: "/commands",
                    schema: "spinal.Commands",
                },
                None,
                t,
                &json!({ "knee": t.cos() }),
            )
            .unwrap();
        }
        // Chunks closed every 0.1 s, as a long run's would be by their size: a cut file keeps its head.
        if k % 100 == 99 {
            w.flush().unwrap();
        }
    }
    w.finish().unwrap();
}

fn compare(a: &Path, b: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let Output {
        status,
        stdout,
        stderr,
    } = spinal()
        .arg("compare")
        .arg(a)
        .arg(b)
        .args(extra)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&stdout).to_string() + &String::from_utf8_lossy(&stderr);
    (status.code(), text)
}

#[test]
fn a_trace_that_stops_early_or_lacks_a_channel_fails_unless_partial_is_allowed() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("spinal-compare-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = |name: &str| -> PathBuf { dir.join(name) };
    write(&p("full.mcap"), 1.0, true);
    write(&p("again.mcap"), 1.0, true);
    write(&p("early.mcap"), 0.5, true);
    write(&p("no-commands.mcap"), 1.0, false);

    let (code, text) = compare(&p("full.mcap"), &p("again.mcap"), &[]);
    assert_eq!(code, Some(0), "{text}");
    assert!(
        text.contains("PASS") && text.contains("compared 100.0%"),
        "{text}"
    );

    // The run that stopped at 0.5 s agrees where it exists: that is no pass.
    let (code, text) = compare(&p("full.mcap"), &p("early.mcap"), &[]);
    assert_eq!(code, Some(1), "{text}");
    assert!(
        text.contains("FAIL: the comparison is incomplete")
            && text.contains("/sensors: the traces cover different times; 501 of")
            && text.contains("only: 0.501000–1.000000 s")
            && text.contains("compared 50.0%"),
        "{text}"
    );
    let (code, text) = compare(&p("early.mcap"), &p("full.mcap"), &[]);
    assert_eq!(code, Some(1), "{text}");
    let (code, text) = compare(&p("full.mcap"), &p("early.mcap"), &["--allow-partial"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(
        text.contains("PASS")
            && text.contains("left out, allowed by --allow-partial")
            && text.contains("left out: /commands"),
        "{text}"
    );

    // A trace missing /commands.
    let (code, text) = compare(&p("full.mcap"), &p("no-commands.mcap"), &[]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("/commands: channel only in"), "{text}");
    let (code, _) = compare(
        &p("full.mcap"),
        &p("no-commands.mcap"),
        &["--topic", "/sensors"],
    );
    assert_eq!(code, Some(0), "the channels asked for are complete");
    let (code, text) = compare(
        &p("full.mcap"),
        &p("no-commands.mcap"),
        &["--allow-partial"],
    );
    assert_eq!(code, Some(0), "{text}");

    // A recorder killed mid-run: no summary, the tail lost.
    let bytes = std::fs::read(p("full.mcap")).unwrap();
    std::fs::write(p("killed.mcap"), &bytes[..bytes.len() / 2]).unwrap();
    let (code, text) = compare(&p("full.mcap"), &p("killed.mcap"), &[]);
    assert_eq!(code, Some(1), "{text}");
    assert!(
        text.contains("cut short") && text.contains("cover different times"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
