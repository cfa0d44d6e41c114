//! The plots of a run: every figure as SVG and PNG, decodable, of its size and not blank.

use spinal_runner::plot::{Traces, save_run_plots};
use spinal_runner::{Scenario, run};

#[test]
fn a_run_writes_every_plot_in_both_formats() {
    let mut s = Scenario::default_scenario();
    s.duration = 0.1;
    let lp = s.build().unwrap();
    let width = spinal_runner::metrics::body_width(&lp.plant);
    let mut traces = Traces::new(100, 40, width);
    let summary = run(&s, |p, _| traces.add(&p)).unwrap();
    assert_eq!(traces.time.len(), 34, "every third period of 100");
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("spinal-plots-{}", std::process::id()));
    let written = save_run_plots(&dir, "t", &summary, &traces).unwrap();
    assert_eq!(written, ["gait", "cpg", "attitude", "wsm", "hildebrand"]);
    for stem in &written {
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        let file = std::fs::File::open(dir.join(format!("{stem}.png"))).unwrap();
        let mut reader = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        let expected = if *stem == "hildebrand" {
            (520, 520)
        } else if *stem == "gait" {
            (900, 240)
        } else {
            (900, 320)
        };
        assert_eq!((info.width, info.height), expected, "{stem}");
        let inked = buf.chunks(3).filter(|px| px != &[255, 255, 255]).count();
        let share = inked as f64 / (info.width * info.height) as f64;
        assert!(
            share > 0.005 && share < 0.9,
            "{stem}: {share} of the pixels drawn"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
