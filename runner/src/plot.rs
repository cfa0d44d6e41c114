//! Plots of runs and sweeps, as SVG and PNG alike, with no font or graphics library of the system: a [`Figure`] is
//! a list of marks (lines, rectangles, dots, text) drawn once by the charts here and written by [`Figure::svg`] or
//! rasterized by [`Figure::png`], whose text comes from the public-domain 8×8 bitmap font of the `font8x8` crate
//! (SVG text is left to the viewer, which always has a font).
//!
//! The charts: [`gait_diagram`], [`time_series`] (CPG outputs, body pitch and roll, WSM), [`hildebrand`]
//! (diagonality against duty factor) and [`success_map`] (a sweep's outcome over one or two varied keys).

use std::fmt::Write;

use crate::Period;
use crate::metrics::{Stance, pitch_roll, truth_wsm};

pub const LEGS: [&str; 4] = ["LF", "LH", "RF", "RH"];

/// An sRGB colour.
pub type Rgb = [u8; 3];

pub const BLACK: Rgb = [0, 0, 0];
pub const GREY: Rgb = [200, 200, 200];
pub const DARK: Rgb = [51, 51, 51];
/// One colour per series (legs in [`LEGS`] order first), distinguishable in print.
pub const PALETTE: [Rgb; 6] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
];

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Anchor {
    Start,
    Middle,
    End,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Mark {
    Line {
        points: Vec<[f64; 2]>,
        color: Rgb,
        width: f64,
    },
    Rect {
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        fill: Rgb,
    },
    Dot {
        x: f64,
        y: f64,
        r: f64,
        fill: Rgb,
    },
    /// `size` is the glyph height in pixels: 8 or a multiple.
    Text {
        x: f64,
        y: f64,
        text: String,
        size: f64,
        anchor: Anchor,
        color: Rgb,
    },
}

/// A drawing in pixel coordinates, y down, on white.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub width: u32,
    pub height: u32,
    pub marks: Vec<Mark>,
}

impl Figure {
    pub fn new(width: u32, height: u32) -> Figure {
        Figure {
            width,
            height,
            marks: Vec::new(),
        }
    }

    pub fn line(&mut self, points: Vec<[f64; 2]>, color: Rgb, width: f64) {
        self.marks.push(Mark::Line {
            points,
            color,
            width,
        });
    }

    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, fill: Rgb) {
        self.marks.push(Mark::Rect { x, y, w, h, fill });
    }

    pub fn dot(&mut self, x: f64, y: f64, r: f64, fill: Rgb) {
        self.marks.push(Mark::Dot { x, y, r, fill });
    }

    /// The title at the top left: large when it fits, small otherwise.
    pub fn title(&mut self, x: f64, text: &str) {
        let large = text.chars().count() as f64 * 16.0 <= self.width as f64 - x - 10.0;
        self.text(x, 8.0, text, if large { 16.0 } else { 8.0 }, Anchor::Start);
    }

    pub fn text(&mut self, x: f64, y: f64, text: &str, size: f64, anchor: Anchor) {
        self.marks.push(Mark::Text {
            x,
            y,
            text: text.to_string(),
            size,
            anchor,
            color: BLACK,
        });
    }

    pub fn svg(&self) -> String {
        let (w, h) = (self.width, self.height);
        let mut svg = String::new();
        let _ = writeln!(
            svg,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="monospace">"#
        );
        let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let hex = |c: Rgb| format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
        for m in &self.marks {
            let _ = match m {
                Mark::Line {
                    points,
                    color,
                    width,
                } => {
                    let pts: Vec<String> = points
                        .iter()
                        .map(|p| format!("{:.2},{:.2}", p[0], p[1]))
                        .collect();
                    writeln!(
                        svg,
                        r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{width}"/>"#,
                        pts.join(" "),
                        hex(*color)
                    )
                }
                Mark::Rect { x, y, w, h, fill } => writeln!(
                    svg,
                    r#"<rect x="{x:.2}" y="{y:.2}" width="{w:.2}" height="{h:.2}" fill="{}"/>"#,
                    hex(*fill)
                ),
                Mark::Dot { x, y, r, fill } => writeln!(
                    svg,
                    r#"<circle cx="{x:.2}" cy="{y:.2}" r="{r}" fill="{}"/>"#,
                    hex(*fill)
                ),
                Mark::Text {
                    x,
                    y,
                    text,
                    size,
                    anchor,
                    color,
                } => {
                    let anchor = match anchor {
                        Anchor::Start => "start",
                        Anchor::Middle => "middle",
                        Anchor::End => "end",
                    };
                    // The PNG's y is the glyph's top; SVG's is the baseline.
                    writeln!(
                        svg,
                        r#"<text x="{x:.1}" y="{:.1}" font-size="{}" text-anchor="{anchor}" fill="{}">{}</text>"#,
                        y + size * 0.85,
                        size * 1.25,
                        hex(*color),
                        escape(text)
                    )
                }
            };
        }
        svg.push_str("</svg>\n");
        svg
    }

    /// The figure rasterized: RGB pixels, row by row.
    pub fn pixels(&self) -> Vec<u8> {
        let mut canvas = Canvas {
            width: self.width as usize,
            height: self.height as usize,
            rgb: vec![255; self.width as usize * self.height as usize * 3],
        };
        for m in &self.marks {
            match m {
                Mark::Line {
                    points,
                    color,
                    width,
                } => {
                    for seg in points.windows(2) {
                        canvas.segment(seg[0], seg[1], *width, *color);
                    }
                }
                Mark::Rect { x, y, w, h, fill } => canvas.fill_rect(*x, *y, *w, *h, *fill),
                Mark::Dot { x, y, r, fill } => canvas.disc(*x, *y, *r, *fill),
                Mark::Text {
                    x,
                    y,
                    text,
                    size,
                    anchor,
                    color,
                } => canvas.text(*x, *y, text, *size, *anchor, *color),
            }
        }
        canvas.rgb
    }

    /// The figure as a PNG file.
    pub fn png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder
            .write_header()
            .expect("writing to memory does not fail");
        writer
            .write_image_data(&self.pixels())
            .expect("the buffer has the figure's size");
        writer.finish().expect("writing to memory does not fail");
        out
    }

    /// Writes `<stem>.svg` and `<stem>.png` into `dir`.
    pub fn save(&self, dir: &std::path::Path, stem: &str) -> Result<(), String> {
        for (ext, bytes) in [("svg", self.svg().into_bytes()), ("png", self.png())] {
            let path = dir.join(format!("{stem}.{ext}"));
            std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        Ok(())
    }
}

struct Canvas {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    fn put(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = (y as usize * self.width + x as usize) * 3;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    fn fill_rect(&mut self, x: f64, y: f64, w: f64, h: f64, c: Rgb) {
        // Pixel centres inside the rectangle, but never less than one pixel wide: thin bars stay visible.
        let (x0, x1) = (
            x.round() as i64,
            ((x + w).round() as i64).max(x.round() as i64 + 1),
        );
        let (y0, y1) = (
            y.round() as i64,
            ((y + h).round() as i64).max(y.round() as i64 + 1),
        );
        for py in y0..y1 {
            for px in x0..x1 {
                self.put(px, py, c);
            }
        }
    }

    fn disc(&mut self, x: f64, y: f64, r: f64, c: Rgb) {
        let r = r.max(0.5);
        for py in (y - r).floor() as i64..=(y + r).ceil() as i64 {
            for px in (x - r).floor() as i64..=(x + r).ceil() as i64 {
                let (dx, dy) = (px as f64 - x, py as f64 - y);
                if dx * dx + dy * dy <= r * r {
                    self.put(px, py, c);
                }
            }
        }
    }

    fn segment(&mut self, a: [f64; 2], b: [f64; 2], width: f64, c: Rgb) {
        if !(a.iter().chain(&b).all(|v| v.is_finite())) {
            return;
        }
        let steps = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()) * 2.0)
            .ceil()
            .max(1.0) as usize;
        let half = (width / 2.0).max(0.5);
        for k in 0..=steps {
            let s = k as f64 / steps as f64;
            let (x, y) = (a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s);
            if width <= 1.0 {
                self.put(x.round() as i64, y.round() as i64, c);
            } else {
                self.disc(x, y, half, c);
            }
        }
    }

    fn text(&mut self, x: f64, y: f64, text: &str, size: f64, anchor: Anchor, c: Rgb) {
        let scale = ((size / 8.0).round() as i64).max(1);
        let advance = 8 * scale;
        let width = text.chars().count() as i64 * advance;
        let left = x.round() as i64
            - match anchor {
                Anchor::Start => 0,
                Anchor::Middle => width / 2,
                Anchor::End => width,
            };
        let top = y.round() as i64;
        for (i, ch) in text.chars().enumerate() {
            let glyph = glyph(ch);
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits >> col & 1 == 1 {
                        for sy in 0..scale {
                            for sx in 0..scale {
                                self.put(
                                    left + i as i64 * advance + col * scale + sx,
                                    top + row as i64 * scale + sy,
                                    c,
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}

/// The 8×8 bitmap of a character (rows top down, bit 0 leftmost); a box for what the font lacks.
fn glyph(ch: char) -> [u8; 8] {
    match ch {
        '\u{00B0}' => [0x1C, 0x36, 0x36, 0x1C, 0, 0, 0, 0],
        '\u{00D7}' => [0, 0x63, 0x36, 0x1C, 0x36, 0x63, 0, 0],
        c if (c as u32) < 128 => font8x8::legacy::BASIC_LEGACY[c as usize],
        _ => [0x7E, 0x42, 0x42, 0x42, 0x42, 0x42, 0x7E, 0],
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Round tick steps (1, 2, 5 × 10ⁿ) giving about `count` ticks over [lo, hi].
pub fn ticks(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return vec![lo];
    }
    let raw = span / count.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn label(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// A rectangle of the figure with data ranges on it.
struct Axes {
    left: f64,
    top: f64,
    w: f64,
    h: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Axes {
    fn px(&self, x: f64) -> f64 {
        self.left + self.w * (x - self.x.0) / (self.x.1 - self.x.0)
    }

    fn py(&self, y: f64) -> f64 {
        self.top + self.h * (1.0 - (y - self.y.0) / (self.y.1 - self.y.0))
    }

    /// Frame, grid, ticks and axis titles.
    fn draw(&self, fig: &mut Figure, x_title: &str, y_title: &str) {
        for t in ticks(self.y.0, self.y.1, 5) {
            let y = self.py(t);
            fig.line(vec![[self.left, y], [self.left + self.w, y]], GREY, 1.0);
            fig.text(self.left - 4.0, y - 4.0, &label(t), 8.0, Anchor::End);
        }
        for t in ticks(self.x.0, self.x.1, 8) {
            let x = self.px(t);
            fig.line(
                vec![[x, self.top + self.h], [x, self.top + self.h + 4.0]],
                BLACK,
                1.0,
            );
            fig.text(x, self.top + self.h + 7.0, &label(t), 8.0, Anchor::Middle);
        }
        let (l, t, r, b) = (self.left, self.top, self.left + self.w, self.top + self.h);
        fig.line(vec![[l, t], [r, t], [r, b], [l, b], [l, t]], BLACK, 1.0);
        fig.text(r, b + 20.0, x_title, 8.0, Anchor::End);
        fig.text(l, t - 12.0, y_title, 8.0, Anchor::Start);
    }
}

/// The gait diagram: a bar per stance for each leg over time (the convention of Hildebrand and the papers).
pub fn gait_diagram(stances: &[Vec<Stance>; 4], duration: f64, title: &str) -> Figure {
    let (width, height, left, top, row) = (900.0, 240.0, 50.0, 40.0, 40.0);
    let mut fig = Figure::new(width as u32, height as u32);
    let axes = Axes {
        left,
        top,
        w: width - left - 20.0,
        h: 4.0 * row,
        x: (0.0, duration.max(1e-9)),
        y: (0.0, 4.0),
    };
    fig.title(left, title);
    for (i, leg) in LEGS.iter().enumerate() {
        let y = top + i as f64 * row;
        fig.text(10.0, y + row / 2.0 - 4.0, leg, 8.0, Anchor::Start);
        fig.line(
            vec![[left, y + row / 2.0], [left + axes.w, y + row / 2.0]],
            GREY,
            1.0,
        );
        for s in &stances[i] {
            let (a, b) = (
                axes.px(s.touchdown.max(0.0)),
                axes.px(s.liftoff.min(duration)),
            );
            fig.rect(a, y + row * 0.2, (b - a).max(0.5), row * 0.6, DARK);
        }
    }
    let b = top + 4.0 * row;
    fig.line(vec![[left, b], [left + axes.w, b]], BLACK, 1.0);
    for t in ticks(0.0, duration, 10) {
        let x = axes.px(t);
        fig.line(vec![[x, b], [x, b + 4.0]], BLACK, 1.0);
        fig.text(x, b + 7.0, &label(t), 8.0, Anchor::Middle);
    }
    fig.text(left + axes.w, b + 22.0, "time (s)", 8.0, Anchor::End);
    fig
}

/// Lines over time, one per named series, with a legend.
pub fn time_series(
    title: &str,
    y_title: &str,
    time: &[f64],
    series: &[(&str, Vec<f64>)],
) -> Figure {
    let (width, height) = (900.0, 320.0);
    let mut fig = Figure::new(width as u32, height as u32);
    fig.title(60.0, title);
    let finite = series
        .iter()
        .flat_map(|(_, v)| v.iter())
        .filter(|v| v.is_finite());
    let (mut lo, mut hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(*v), b.max(*v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        (lo, hi) = (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        (lo, hi) = (lo - 0.5, hi + 0.5);
    }
    let pad = 0.05 * (hi - lo);
    let t_end = time.last().copied().unwrap_or(1.0).max(1e-9);
    let axes = Axes {
        left: 60.0,
        top: 50.0,
        w: width - 80.0,
        h: height - 90.0,
        x: (
            time.first().copied().unwrap_or(0.0).min(t_end - 1e-9),
            t_end,
        ),
        y: (lo - pad, hi + pad),
    };
    axes.draw(&mut fig, "time (s)", y_title);
    for (k, (name, values)) in series.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let points: Vec<[f64; 2]> = time
            .iter()
            .zip(values)
            .filter(|(_, v)| v.is_finite())
            .map(|(t, v)| [axes.px(*t), axes.py(*v)])
            .collect();
        fig.line(points, color, 1.5);
        let x = width - 20.0 - (series.len() - k) as f64 * 70.0;
        fig.rect(x, 30.0, 14.0, 4.0, color);
        fig.text(x + 18.0, 28.0, name, 8.0, Anchor::Start);
    }
    fig
}

/// Hildebrand's diagram: diagonality (%) against duty factor (%), one dot per run, with the symmetric gaits'
/// places marked.
pub fn hildebrand(title: &str, points: &[(f64, f64)]) -> Figure {
    let (width, height) = (520.0, 520.0);
    let mut fig = Figure::new(width as u32, height as u32);
    fig.title(60.0, title);
    let axes = Axes {
        left: 60.0,
        top: 50.0,
        w: width - 90.0,
        h: height - 100.0,
        x: (0.0, 100.0),
        y: (0.0, 100.0),
    };
    axes.draw(&mut fig, "duty factor (%)", "diagonality (%)");
    // Walks above 50 % duty, runs below; the trot at 50 % diagonality, pace at 0/100.
    let dash =
        |fig: &mut Figure, a: [f64; 2], b: [f64; 2]| fig.line(vec![a, b], [150, 150, 150], 1.0);
    dash(
        &mut fig,
        [axes.px(50.0), axes.py(0.0)],
        [axes.px(50.0), axes.py(100.0)],
    );
    for d in [25.0, 50.0, 75.0] {
        dash(
            &mut fig,
            [axes.px(0.0), axes.py(d)],
            [axes.px(100.0), axes.py(d)],
        );
    }
    for (text, d) in [("LS walk", 25.0), ("trot", 50.0), ("DS walk", 75.0)] {
        fig.text(axes.px(98.0), axes.py(d) - 11.0, text, 8.0, Anchor::End);
    }
    fig.text(axes.px(98.0), axes.py(2.0) - 11.0, "pace", 8.0, Anchor::End);
    for (duty, diag) in points {
        if duty.is_finite() && diag.is_finite() {
            fig.dot(axes.px(100.0 * duty), axes.py(*diag), 4.0, PALETTE[3]);
        }
    }
    fig
}

/// A sweep's outcome as a coloured grid: `values[iy][ix]` in [0, 1] (red 0 → green 1; grey for none), the
/// varied values along the axes.
pub fn success_map(
    title: &str,
    x: (&str, &[f64]),
    y: (&str, &[f64]),
    values: &[Vec<Option<f64>>],
    legend: &str,
) -> Figure {
    let (width, height) = (760.0, 560.0);
    let mut fig = Figure::new(width as u32, height as u32);
    fig.title(60.0, title);
    let (left, top, w, h) = (110.0, 50.0, width - 150.0, height - 120.0);
    let (nx, ny) = (x.1.len().max(1), y.1.len().max(1));
    let (cw, ch) = (w / nx as f64, h / ny as f64);
    for (iy, row) in values.iter().enumerate() {
        for (ix, v) in row.iter().enumerate() {
            let fill = match v {
                Some(v) if v.is_finite() => {
                    let s = v.clamp(0.0, 1.0);
                    [
                        (215.0 * (1.0 - s) + 30.0 * s) as u8,
                        (48.0 * (1.0 - s) + 160.0 * s) as u8,
                        (39.0 * (1.0 - s) + 60.0 * s) as u8,
                    ]
                }
                _ => GREY,
            };
            // Rows from the bottom, as a plot's y axis.
            let (cx, cy) = (left + ix as f64 * cw, top + (ny - 1 - iy) as f64 * ch);
            fig.rect(cx + 1.0, cy + 1.0, cw - 2.0, ch - 2.0, fill);
            if let Some(v) = v
                && cw > 40.0
                && ch > 14.0
            {
                fig.marks.push(Mark::Text {
                    x: cx + cw / 2.0,
                    y: cy + ch / 2.0 - 4.0,
                    text: format!("{v:.2}"),
                    size: 8.0,
                    anchor: Anchor::Middle,
                    color: [255, 255, 255],
                });
            }
        }
    }
    for (ix, v) in x.1.iter().enumerate() {
        fig.text(
            left + (ix as f64 + 0.5) * cw,
            top + h + 6.0,
            &label(*v),
            8.0,
            Anchor::Middle,
        );
    }
    for (iy, v) in y.1.iter().enumerate() {
        let cy = top + (ny - 1 - iy) as f64 * ch + ch / 2.0 - 4.0;
        fig.text(left - 6.0, cy, &label(*v), 8.0, Anchor::End);
    }
    fig.text(left + w, top + h + 22.0, x.0, 8.0, Anchor::End);
    fig.text(left, top - 12.0, y.0, 8.0, Anchor::Start);
    fig.text(left, height - 24.0, legend, 8.0, Anchor::Start);
    fig
}

/// What the run plots need, sampled from the periods of a run at most every `every` periods.
#[derive(Clone, Debug, Default)]
pub struct Traces {
    pub time: Vec<f64>,
    /// y_i = −y_e + y_f per leg.
    pub cpg: [Vec<f64>; 4],
    pub pitch: Vec<f64>,
    pub roll: Vec<f64>,
    pub wsm: Vec<f64>,
    every: usize,
    seen: usize,
    body_width: f64,
}

impl Traces {
    /// About `samples` points over `periods` periods.
    pub fn new(periods: usize, samples: usize, body_width: f64) -> Traces {
        Traces {
            every: periods.div_ceil(samples.max(1)).max(1),
            body_width,
            ..Traces::default()
        }
    }

    pub fn add(&mut self, p: &Period) {
        self.seen += 1;
        if !(self.seen - 1).is_multiple_of(self.every) {
            return;
        }
        self.time.push(p.truth.time);
        for (leg, y) in self.cpg.iter_mut().enumerate() {
            y.push(p.cpg.legs[leg].y);
        }
        let (pitch, roll) = pitch_roll(p.truth.orientation);
        self.pitch.push(pitch);
        self.roll.push(roll);
        self.wsm.push(truth_wsm(&p.truth, self.body_width));
    }
}

/// Every plot of one run, written as SVG and PNG into `dir`: gait, cpg, attitude, wsm, hildebrand.
pub fn save_run_plots(
    dir: &std::path::Path,
    title: &str,
    summary: &crate::Summary,
    traces: &Traces,
) -> Result<Vec<String>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let m = &summary.metrics;
    let duty = m.mean_duty;
    let named = |v: &[Vec<f64>; 4]| -> Vec<(&str, Vec<f64>)> {
        LEGS.iter().zip(v).map(|(l, v)| (*l, v.clone())).collect()
    };
    let figures = [
        (
            "gait",
            gait_diagram(&summary.stances, summary.duration, title),
        ),
        (
            "cpg",
            time_series(
                &format!("{title}: CPG outputs"),
                "y = -y_e + y_f",
                &traces.time,
                &named(&traces.cpg),
            ),
        ),
        (
            "attitude",
            time_series(
                &format!("{title}: body attitude"),
                "rad",
                &traces.time,
                &[
                    ("pitch", traces.pitch.clone()),
                    ("roll", traces.roll.clone()),
                ],
            ),
        ),
        (
            "wsm",
            time_series(
                &format!("{title}: wide stability margin"),
                "WSM (body widths)",
                &traces.time,
                &[("WSM", traces.wsm.iter().map(|w| w.max(-1.0)).collect())],
            ),
        ),
        (
            "hildebrand",
            hildebrand(
                &format!("{title}: Hildebrand"),
                &duty.zip(m.diagonality).map(|p| vec![p]).unwrap_or_default(),
            ),
        ),
    ];
    let mut written = Vec::new();
    for (stem, fig) in figures {
        fig.save(dir, stem)?;
        written.push(stem.to_string());
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_bar_per_stance_on_the_leg_rows() {
        let s = Stance {
            touchdown: 0.1,
            liftoff: 0.4,
        };
        let stances = [
            vec![
                s,
                Stance {
                    touchdown: 0.6,
                    liftoff: 0.9,
                },
            ],
            vec![s],
            vec![],
            vec![s],
        ];
        let svg = gait_diagram(&stances, 1.0, "a <trot>").svg();
        assert_eq!(svg.matches(r##"fill="#333333""##).count(), 4);
        assert!(
            svg.contains("a &lt;trot&gt;")
                && svg.starts_with("<svg")
                && svg.trim_end().ends_with("</svg>")
        );
    }

    #[test]
    fn the_png_decodes_to_the_figure_size_and_shows_the_marks() {
        let s = Stance {
            touchdown: 0.1,
            liftoff: 0.4,
        };
        let fig = gait_diagram(&[vec![s], vec![s], vec![], vec![s]], 1.0, "gait");
        let bytes = fig.png();
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (900, 240));
        let px = |x: u32, y: u32| {
            let i = ((y * info.width + x) * 3) as usize;
            [buf[i], buf[i + 1], buf[i + 2]]
        };
        // A stance bar of LF (row 0) at t = 0.25 s, white before its touchdown.
        let x_mid = (50.0 + 830.0 * 0.25) as u32;
        assert_eq!(px(x_mid, 55), DARK);
        assert_eq!(px(60, 55), [255, 255, 255]);
        // The title's glyphs are drawn: some black in the title band.
        let title_ink = (50..200)
            .flat_map(|x| (8..24).map(move |y| (x, y)))
            .filter(|&(x, y)| px(x, y) == BLACK)
            .count();
        assert!(title_ink > 30, "title pixels {title_ink}");
    }

    #[test]
    fn ticks_are_round_and_inside() {
        assert_eq!(
            ticks(0.0, 10.0, 10),
            (0..=10).map(f64::from).collect::<Vec<_>>()
        );
        assert_eq!(ticks(-0.3, 0.3, 3), vec![-0.2, 0.0, 0.2]);
    }
}
