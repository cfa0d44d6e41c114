//! Writing a trace and reading it back, whole and cut short.

use serde_json::json;
use spinal_trace::{Channel, TraceMeta, TraceWriter, read_trace};

#[test]
fn messages_metadata_and_a_cut_file_read_back() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("spinal-trace-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("t.mcap");
    let meta = TraceMeta {
        metadata: [("robot".to_string(), "tekken2".to_string())].into(),
        attachments: vec![],
    };
    let mut w = TraceWriter::create(&path, &meta).unwrap();
    for k in 0..20_000 {
        let t = k as f64 * 1e-3;
        w.write(
            Channel {
                topic: "/a",
                schema: "test.A",
            },
            None,
            t,
            &json!({ "x": t.sin(), "leg": [k % 2 == 0, false] }),
        )
        .unwrap();
    }
    w.finish().unwrap();
    let (trace, truncated) = read_trace(&path).unwrap();
    assert!(!truncated);
    assert_eq!(trace.topics["/a"].len(), 20_000);
    assert_eq!(trace.topics["/a"][1234].0, 1_234_000_000);
    assert_eq!(trace.topics["/a"][1234].1["x"], json!(1.234f64.sin()));
    assert_eq!(trace.metadata["robot"], "tekken2");
    // Cut the file in the middle, as a killed writer would leave it.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let (partial, truncated) = read_trace(&cut).unwrap();
    assert!(truncated);
    let n = partial.topics["/a"].len();
    assert!(n > 1000 && n < 20_000, "{n} messages before the cut");
    std::fs::write(&cut, b"garbage").unwrap();
    assert!(
        read_trace(&cut)
            .unwrap_err()
            .to_string()
            .contains("cut.mcap")
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A killed writer never writes the summary, through which metadata used to be read: the metadata record at the
/// start of the file must still come back, and the missing summary is reported.
#[test]
fn a_killed_writers_trace_keeps_its_metadata() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("spinal-trace-killed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("killed.mcap");
    let meta = TraceMeta {
        metadata: [
            ("robot".to_string(), "tekken2".to_string()),
            ("scenario".to_string(), "short".to_string()),
        ]
        .into(),
        attachments: vec![("scenario.toml".into(), "text/plain".into(), b"x".to_vec())],
    };
    let mut w = TraceWriter::create(&path, &meta).unwrap();
    for k in 0..5_000 {
        w.write(
            Channel {
                topic: "/a",
                schema: "test.A",
            },
            None,
            k as f64 * 1e-3,
            &json!({ "x": k }),
        )
        .unwrap();
        if k == 2_000 {
            w.flush().unwrap();
        }
    }
    w.flush().unwrap();
    // What a SIGKILL leaves: the flushed chunks and no summary (the writer is never finished).
    std::mem::forget(w);
    let (trace, truncated) = read_trace(&path).unwrap();
    assert!(truncated);
    assert_eq!(trace.topics["/a"].len(), 5_000);
    assert_eq!(trace.metadata["robot"], "tekken2");
    assert_eq!(trace.metadata["scenario"], "short");
    assert!(
        trace
            .warnings
            .iter()
            .any(|w| w.contains("no readable summary")),
        "{:?}",
        trace.warnings
    );
    // Cut inside a chunk as well.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let (partial, truncated) = read_trace(&cut).unwrap();
    assert!(truncated && partial.metadata["robot"] == "tekken2");
    std::fs::remove_dir_all(&dir).ok();
}
