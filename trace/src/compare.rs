//! Signal-by-signal comparison of two traces (`spinal compare`).
//!
//! Every number (and boolean, as 0/1) of every message is a signal named `topic/path` (`/sensors/legs/0/knee/angle`).
//! Topics whose messages sit on identical time stamps in both traces are aligned sample by sample (fixed-step
//! runs); otherwise the second trace is resampled onto the first's stamps by linear interpolation (real-time runs).
//! A sample is outside the tolerance tube when |a − b| > abs + rel·|a|; strings must match exactly.
//!
//! A comparison passes only when it is complete: both traces cover the same times on every compared topic, and
//! every topic and signal is in both. A trace cut short (a killed recorder, a run that stopped early), one with a
//! hole (a stamp spacing over [`GAP_FACTOR`] times the topic's median: periods a real-time run did not record) or
//! missing a channel fails, whatever its common part says; nothing is interpolated across a hole.
//! [`Report::allow_partial`] judges the common part alone, and the report still lists what was left out.
//!
//! A JSON `null` is compared as NaN: serde_json writes NaN and ±∞ as `null` (and an absent `Option` is `null`
//! too), so a value that diverged in one run and not in the other is an infinite error, not a missing signal.

use std::collections::{BTreeMap, BTreeSet};

use serde::Serialize;
use serde_json::Value;

use crate::Trace;

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Tolerance {
    pub abs: f64,
    pub rel: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Alignment {
    ExactTime,
    Resampled,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SignalReport {
    pub signal: String,
    pub alignment: Alignment,
    pub samples: usize,
    pub max_abs_error: f64,
    /// Time of the largest error, s.
    pub time_of_max: f64,
    pub rms_error: f64,
    /// Share of samples outside the tolerance tube.
    pub share_outside: f64,
    /// First time a sample leaves the tube, s.
    pub first_divergence: Option<f64>,
}

/// How much of one topic was compared.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TopicCoverage {
    pub topic: String,
    pub alignment: Alignment,
    /// Messages of the first trace on this topic, and how many of them were compared.
    pub first_messages: usize,
    pub compared: usize,
    /// Time spans [from, to] (s) of the first trace's messages that were not compared: those outside the
    /// second trace's time range on this topic, or inside a hole of it.
    pub first_not_compared: Vec<(f64, f64)>,
    /// Messages of the second trace, and the spans of them outside the first trace's time range or inside a
    /// hole of it.
    pub second_messages: usize,
    pub second_not_compared: Vec<(f64, f64)>,
}

impl TopicCoverage {
    /// Both traces cover the same times on this topic.
    pub fn complete(&self) -> bool {
        self.first_not_compared.is_empty() && self.second_not_compared.is_empty()
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    pub tolerance: Tolerance,
    /// The verdict: `agrees`, and `complete` unless `allow_partial`.
    pub pass: bool,
    /// Every compared sample is inside the tube, with at least one signal compared.
    pub agrees: bool,
    /// Nothing was left out: same time ranges on every common topic, no topic or signal in one trace only,
    /// every requested topic found.
    pub complete: bool,
    /// The verdict ignores what was left out ([`Report::allow_partial`]).
    pub allow_partial: bool,
    /// Share of the first trace's messages (on the requested topics) that were compared.
    pub compared_share: f64,
    pub signals: Vec<SignalReport>,
    /// Per common topic, what was compared.
    pub topics: Vec<TopicCoverage>,
    /// Requested topics (`only`) that neither trace has.
    pub not_found: Vec<String>,
    /// Topics present in only one of the traces (not compared).
    pub only_in_first: Vec<String>,
    pub only_in_second: Vec<String>,
    /// Signals present in one trace's messages but not the other's, for common topics.
    pub mismatched_signals: Vec<String>,
}

impl Report {
    /// Judges the common part alone: passes when it agrees, whatever was left out (still listed).
    pub fn allow_partial(mut self) -> Report {
        self.allow_partial = true;
        self.pass = self.agrees;
        self
    }

    /// What was left out of the comparison, one line per topic or signal with the reason (empty when complete).
    pub fn left_out(&self, first: &str, second: &str) -> Vec<String> {
        let spans = |v: &[(f64, f64)]| {
            v.iter()
                .map(|(a, b)| format!("{a:.6}–{b:.6} s"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut out = Vec::new();
        for t in &self.only_in_first {
            out.push(format!("{t}: channel only in {first}"));
        }
        for t in &self.only_in_second {
            out.push(format!("{t}: channel only in {second}"));
        }
        for t in &self.not_found {
            out.push(format!("{t}: channel in neither trace"));
        }
        for c in self.topics.iter().filter(|c| !c.complete()) {
            let mut line = format!(
                "{}: the traces cover different times; {} of {}'s {} messages compared ({:.1}%)",
                c.topic,
                c.compared,
                first,
                c.first_messages,
                100.0 * c.compared as f64 / c.first_messages.max(1) as f64
            );
            if !c.first_not_compared.is_empty() {
                line += &format!(
                    "; not compared, in {first} only: {}",
                    spans(&c.first_not_compared)
                );
            }
            if !c.second_not_compared.is_empty() {
                line += &format!(
                    "; not compared, in {second} only: {}",
                    spans(&c.second_not_compared)
                );
            }
            out.push(line);
        }
        for s in &self.mismatched_signals {
            out.push(format!("{s}: signal in one trace's messages only"));
        }
        out
    }

    /// The earliest divergence over all signals, with its signal.
    pub fn first_divergence(&self) -> Option<(&str, f64)> {
        self.signals
            .iter()
            .filter_map(|s| s.first_divergence.map(|t| (s.signal.as_str(), t)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Leaf {
    Number(f64),
    Text(String),
}

fn flatten(prefix: &str, value: &Value, out: &mut BTreeMap<String, Leaf>) {
    match value {
        Value::Number(n) => {
            out.insert(
                prefix.to_string(),
                Leaf::Number(n.as_f64().unwrap_or(f64::NAN)),
            );
        }
        Value::Bool(b) => {
            out.insert(prefix.to_string(), Leaf::Number(if *b { 1.0 } else { 0.0 }));
        }
        Value::String(s) => {
            out.insert(prefix.to_string(), Leaf::Text(s.clone()));
        }
        Value::Array(items) => items
            .iter()
            .enumerate()
            .for_each(|(i, v)| flatten(&format!("{prefix}/{i}"), v, out)),
        Value::Object(fields) => fields
            .iter()
            .for_each(|(k, v)| flatten(&format!("{prefix}/{k}"), v, out)),
        Value::Null => {
            out.insert(prefix.to_string(), Leaf::Number(f64::NAN));
        }
    }
}

struct Accumulator {
    alignment: Alignment,
    samples: usize,
    max: f64,
    time_of_max: f64,
    sum_sq: f64,
    outside: usize,
    first: Option<f64>,
}

impl Accumulator {
    fn new(alignment: Alignment) -> Self {
        Accumulator {
            alignment,
            samples: 0,
            max: 0.0,
            time_of_max: 0.0,
            sum_sq: 0.0,
            outside: 0,
            first: None,
        }
    }

    fn add(&mut self, time: f64, a: &Leaf, b: &Leaf, tol: &Tolerance) {
        let (error, out) = match (a, b) {
            // NaN equals only NaN (the tube around a NaN would be NaN wide, and compare false).
            (Leaf::Number(x), Leaf::Number(y)) => match (x.is_nan(), y.is_nan()) {
                (true, true) => (0.0, false),
                (true, false) | (false, true) => (f64::INFINITY, true),
                (false, false) => {
                    let e = (x - y).abs();
                    (e, e > tol.abs + tol.rel * x.abs())
                }
            },
            (Leaf::Text(x), Leaf::Text(y)) => (if x == y { 0.0 } else { 1.0 }, x != y),
            _ => (1.0, true),
        };
        self.samples += 1;
        if error > self.max {
            self.max = error;
            self.time_of_max = time;
        }
        self.sum_sq += if error.is_finite() {
            error * error
        } else {
            0.0
        };
        if out {
            self.outside += 1;
            self.first.get_or_insert(time);
        }
    }
}

/// Linear interpolation between two leaves (the earlier one for text).
fn interpolate(a: &Leaf, b: &Leaf, w: f64) -> Leaf {
    match (a, b) {
        (Leaf::Number(x), Leaf::Number(y)) => Leaf::Number(x + (y - x) * w),
        _ => a.clone(),
    }
}

/// The messages of `msgs` (sorted by time) stamped within [lo, hi].
fn within<T>(msgs: &[(u64, T)], lo: u64, hi: u64) -> std::ops::Range<usize> {
    msgs.partition_point(|(t, _)| *t < lo)..msgs.partition_point(|(t, _)| *t <= hi)
}

/// The spans (s) of `msgs` outside `kept`: before it and after it.
fn spans_outside<T>(msgs: &[(u64, T)], kept: &std::ops::Range<usize>) -> Vec<(f64, f64)> {
    let s = |i: usize| msgs[i].0 as f64 * 1e-9;
    let mut spans = Vec::new();
    if kept.start > 0 {
        spans.push((s(0), s(kept.start.min(msgs.len()) - 1)));
    }
    if kept.end < msgs.len() {
        spans.push((s(kept.end.max(kept.start)), s(msgs.len() - 1)));
    }
    spans
}

/// A spacing of a topic's stamps this many times its median is a hole: periods the recorder did not get (a
/// real-time run's skipped or incomplete periods), not a slower rate.
pub const GAP_FACTOR: f64 = 3.0;

/// The holes of a topic (sorted by time): the open spans between consecutive stamps spaced more than
/// [`GAP_FACTOR`] times the median spacing (of distinct stamps: several messages may share one). A topic of fewer
/// than three distinct stamps has no rate to judge by.
fn holes<T>(msgs: &[(u64, T)]) -> Vec<(u64, u64)> {
    let mut spacing: Vec<u64> = msgs
        .windows(2)
        .map(|w| w[1].0 - w[0].0)
        .filter(|&d| d > 0)
        .collect();
    if spacing.len() < 2 {
        return Vec::new();
    }
    spacing.sort_unstable();
    let limit = GAP_FACTOR * spacing[spacing.len() / 2] as f64;
    msgs.windows(2)
        .filter(|w| (w[1].0 - w[0].0) as f64 > limit)
        .map(|w| (w[0].0, w[1].0))
        .collect()
}

/// Which of `msgs[kept]` lie strictly inside one of `holes`, and the spans (s) they cover, one per hole.
fn inside_holes<T>(
    msgs: &[(u64, T)],
    kept: &std::ops::Range<usize>,
    holes: &[(u64, u64)],
) -> (Vec<bool>, Vec<(f64, f64)>) {
    let mut inside = vec![false; kept.len()];
    let mut spans = Vec::new();
    let part = &msgs[kept.clone()];
    for (lo, hi) in holes {
        let r = part.partition_point(|(t, _)| *t <= *lo)..part.partition_point(|(t, _)| *t < *hi);
        if !r.is_empty() {
            spans.push((
                part[r.start].0 as f64 * 1e-9,
                part[r.end - 1].0 as f64 * 1e-9,
            ));
            inside[r].iter_mut().for_each(|x| *x = true);
        }
    }
    (inside, spans)
}

type Flat = Vec<(u64, BTreeMap<String, Leaf>)>;

/// Compares the topics common to both traces (all of them, or those listed in `only`). `pass` needs the
/// comparison complete (same time ranges, same topics and signals); [`Report::allow_partial`] relaxes that.
pub fn compare(first: &Trace, second: &Trace, tol: Tolerance, only: Option<&[String]>) -> Report {
    let wanted = |t: &String| only.is_none_or(|list| list.iter().any(|w| w == t));
    let a_topics: BTreeSet<&String> = first.topics.keys().filter(|t| wanted(t)).collect();
    let b_topics: BTreeSet<&String> = second.topics.keys().filter(|t| wanted(t)).collect();
    let mut signals: BTreeMap<String, Accumulator> = BTreeMap::new();
    let mut mismatched = BTreeSet::new();
    let mut coverage = Vec::new();
    for topic in a_topics.intersection(&b_topics) {
        let (ma, mb) = (&first.topics[*topic], &second.topics[*topic]);
        let flat = |msgs: &Vec<(u64, Value)>| -> Flat {
            msgs.iter()
                .map(|(t, v)| {
                    let mut m = BTreeMap::new();
                    flatten(topic, v, &mut m);
                    (*t, m)
                })
                .collect()
        };
        let (fa, fb) = (flat(ma), flat(mb));
        // Only the overlap of the two time ranges is compared: the first's messages inside the second's range,
        // the second's inside the first's. The rest is reported, and fails the comparison.
        let range = |f: &Flat| f.first().zip(f.last()).map(|(x, y)| (x.0, y.0));
        let (ra, rb) = match (range(&fa), range(&fb)) {
            (Some((a0, an)), Some((b0, bn))) => (within(&fa, b0, bn), within(&fb, a0, an)),
            _ => (0..0, 0..0),
        };
        let (oa, ob) = (&fa[ra.clone()], &fb[rb.clone()]);
        // Each trace's messages inside the other's holes are not compared (the other has nothing there to
        // interpolate between), and are reported like the ends.
        let (a_in_hole, a_hole_spans) = inside_holes(&fa, &ra, &holes(&fb));
        let (_, b_hole_spans) = inside_holes(&fb, &rb, &holes(&fa));
        // Identical stamps over the overlap (fixed-step runs, one of them perhaps cut short): sample by sample.
        let exact = oa.len() == ob.len() && oa.iter().zip(ob).all(|(x, y)| x.0 == y.0);
        let alignment = if exact {
            Alignment::ExactTime
        } else {
            Alignment::Resampled
        };
        let mut k = 0;
        let mut compared = 0;
        for (i, (t, leaves_a)) in oa.iter().enumerate() {
            if a_in_hole[i] {
                continue;
            }
            compared += 1;
            let time = *t as f64 * 1e-9;
            let resampled;
            let leaves_b: &BTreeMap<String, Leaf> = if exact {
                &ob[i].1
            } else {
                // Linear interpolation of the second trace at this stamp (inside its range by construction).
                while k + 1 < fb.len() && fb[k + 1].0 <= *t {
                    k += 1;
                }
                let (t0, l0) = &fb[k];
                resampled = match fb.get(k + 1) {
                    Some((t1, l1)) if *t1 > *t0 => {
                        let w = (*t - *t0) as f64 / (*t1 - *t0) as f64;
                        l0.iter()
                            .filter_map(|(name, x)| {
                                l1.get(name).map(|y| (name.clone(), interpolate(x, y, w)))
                            })
                            .collect()
                    }
                    _ => l0.clone(),
                };
                &resampled
            };
            for (name, a) in leaves_a {
                match leaves_b.get(name) {
                    Some(b) => signals
                        .entry(name.clone())
                        .or_insert_with(|| Accumulator::new(alignment))
                        .add(time, a, b, &tol),
                    None => {
                        mismatched.insert(name.clone());
                    }
                }
            }
            for name in leaves_b.keys().filter(|n| !leaves_a.contains_key(*n)) {
                mismatched.insert(name.clone());
            }
        }
        let by_time = |mut v: Vec<(f64, f64)>| {
            v.sort_by(|x, y| x.0.total_cmp(&y.0));
            v
        };
        coverage.push(TopicCoverage {
            topic: topic.to_string(),
            alignment,
            first_messages: fa.len(),
            compared,
            first_not_compared: by_time([spans_outside(&fa, &ra), a_hole_spans].concat()),
            second_messages: fb.len(),
            second_not_compared: by_time([spans_outside(&fb, &rb), b_hole_spans].concat()),
        });
    }
    let reports: Vec<SignalReport> = signals
        .into_iter()
        .map(|(signal, acc)| SignalReport {
            signal,
            alignment: acc.alignment,
            samples: acc.samples,
            max_abs_error: acc.max,
            time_of_max: acc.time_of_max,
            rms_error: if acc.samples > 0 {
                (acc.sum_sq / acc.samples as f64).sqrt()
            } else {
                0.0
            },
            share_outside: if acc.samples > 0 {
                acc.outside as f64 / acc.samples as f64
            } else {
                0.0
            },
            first_divergence: acc.first,
        })
        .collect();
    let only_in_first: Vec<String> = a_topics
        .difference(&b_topics)
        .map(|t| t.to_string())
        .collect();
    let only_in_second: Vec<String> = b_topics
        .difference(&a_topics)
        .map(|t| t.to_string())
        .collect();
    let not_found: Vec<String> = only
        .unwrap_or_default()
        .iter()
        .filter(|t| !first.topics.contains_key(*t) && !second.topics.contains_key(*t))
        .cloned()
        .collect();
    let first_messages: usize = a_topics.iter().map(|t| first.topics[*t].len()).sum();
    let compared: usize = coverage.iter().map(|c| c.compared).sum();
    let agrees = !reports.is_empty() && reports.iter().all(|s| s.first_divergence.is_none());
    let complete = only_in_first.is_empty()
        && only_in_second.is_empty()
        && not_found.is_empty()
        && mismatched.is_empty()
        && coverage.iter().all(TopicCoverage::complete);
    Report {
        tolerance: tol,
        pass: agrees && complete,
        agrees,
        complete,
        allow_partial: false,
        compared_share: if first_messages > 0 {
            compared as f64 / first_messages as f64
        } else {
            0.0
        },
        signals: reports,
        topics: coverage,
        not_found,
        only_in_first,
        only_in_second,
        mismatched_signals: mismatched.into_iter().collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn trace(topic: &str, samples: &[(u64, f64)]) -> Trace {
        let mut t = Trace::default();
        t.topics.insert(
            topic.into(),
            samples
                .iter()
                .map(|(s, x)| (*s, json!({ "x": x, "ok": true })))
                .collect(),
        );
        t
    }

    #[test]
    fn identical_traces_pass_and_a_small_change_is_named_with_its_time() {
        let a = trace("/s", &[(0, 1.0), (1_000_000, 2.0), (2_000_000, 3.0)]);
        let exact = Tolerance { abs: 0.0, rel: 0.0 };
        assert!(compare(&a, &a, exact, None).pass);
        let b = trace("/s", &[(0, 1.0), (1_000_000, 2.0 + 1e-6), (2_000_000, 3.0)]);
        let r = compare(&a, &b, exact, None);
        assert!(!r.pass);
        assert_eq!(r.first_divergence(), Some(("/s/x", 0.001)));
        let x = r.signals.iter().find(|s| s.signal == "/s/x").unwrap();
        assert!(
            (x.max_abs_error - 1e-6).abs() < 1e-12 && (x.share_outside - 1.0 / 3.0).abs() < 1e-12
        );
        assert!(
            compare(
                &a,
                &b,
                Tolerance {
                    abs: 1e-5,
                    rel: 0.0
                },
                None
            )
            .pass
        );
    }

    #[test]
    fn different_stamps_are_resampled() {
        let a = trace("/s", &[(0, 0.0), (1_000, 1.0), (2_000, 2.0)]);
        let b = trace("/s", &[(0, 0.0), (1_500, 1.5), (2_000, 2.0)]);
        let r = compare(
            &a,
            &b,
            Tolerance {
                abs: 1e-12,
                rel: 0.0,
            },
            None,
        );
        assert!(r.pass, "{r:?}");
        assert_eq!(r.signals[0].alignment, Alignment::Resampled);
    }

    #[test]
    fn topics_in_one_trace_only_are_listed_and_nothing_common_fails() {
        let a = trace("/a", &[(0, 1.0)]);
        let b = trace("/b", &[(0, 1.0)]);
        let r = compare(&a, &b, Tolerance { abs: 0.0, rel: 0.0 }, None);
        assert!(!r.pass);
        assert_eq!(r.only_in_first, vec!["/a"]);
        assert_eq!(r.only_in_second, vec!["/b"]);
        assert!(
            !r.allow_partial().pass,
            "nothing common fails even when partial is allowed"
        );
    }

    fn ms(range: std::ops::RangeInclusive<u64>) -> Vec<(u64, f64)> {
        range.map(|k| (k * 1_000_000, k as f64)).collect()
    }

    const EXACT: Tolerance = Tolerance { abs: 0.0, rel: 0.0 };

    #[test]
    fn a_trace_that_stops_early_fails_and_says_which_times_were_not_compared() {
        // A fixed-step run and the same run stopped (or its recorder killed) after 5 ms: equal where both exist.
        let full = trace("/s", &ms(0..=10));
        let early = trace("/s", &ms(0..=5));
        let r = compare(&full, &early, EXACT, None);
        assert!(r.agrees && !r.complete && !r.pass, "{r:?}");
        let c = &r.topics[0];
        assert_eq!(
            c.alignment,
            Alignment::ExactTime,
            "identical stamps on the overlap"
        );
        assert_eq!((c.first_messages, c.compared), (11, 6));
        assert_eq!(c.first_not_compared, vec![(0.006, 0.010)]);
        assert!(c.second_not_compared.is_empty());
        assert!((r.compared_share - 6.0 / 11.0).abs() < 1e-12);
        let left = r.left_out("A", "B");
        assert_eq!(left.len(), 1, "{left:?}");
        assert!(
            left[0].starts_with("/s: the traces cover different times; 6 of A's 11 messages")
                && left[0].contains("in A only: 0.006000–0.010000 s"),
            "{}",
            left[0]
        );
        // The other way round: the second trace's extra times are named.
        let r = compare(&early, &full, EXACT, None);
        assert!(!r.pass && r.topics[0].second_not_compared == vec![(0.006, 0.010)]);
        assert!(r.left_out("A", "B")[0].contains("in B only: 0.006000–0.010000 s"));
        // Resampled (different stamps), one trace starting late: the first's early samples are not compared.
        let late = trace(
            "/s",
            &[(2_500_000, 2.5), (7_500_000, 7.5), (10_000_000, 10.0)],
        );
        let r = compare(&full, &late, EXACT, None);
        assert_eq!(r.topics[0].alignment, Alignment::Resampled);
        assert!(r.agrees && !r.pass);
        assert_eq!(r.topics[0].first_not_compared, vec![(0.0, 0.002)]);
        // Asked for explicitly, the common part alone decides, and what was left out is still listed.
        let r = compare(&full, &early, EXACT, None).allow_partial();
        assert!(r.pass && r.allow_partial && !r.left_out("A", "B").is_empty());
        let wrong = trace("/s", &[(0, 0.0), (1_000_000, 1.5)]);
        assert!(!compare(&full, &wrong, EXACT, None).allow_partial().pass);
    }

    #[test]
    fn a_channel_or_signal_in_one_trace_only_fails_unless_partial_is_allowed() {
        let a = trace("/s", &ms(0..=3));
        let mut with_commands = a.clone();
        with_commands
            .topics
            .insert("/commands".into(), a.topics["/s"].clone());
        let r = compare(&with_commands, &a, EXACT, None);
        assert!(r.agrees && !r.pass);
        assert_eq!(r.left_out("A", "B"), vec!["/commands: channel only in A"]);
        assert!((r.compared_share - 0.5).abs() < 1e-12);
        assert!(r.allow_partial().pass);
        let r = compare(&a, &with_commands, EXACT, None);
        assert_eq!(r.left_out("A", "B"), vec!["/commands: channel only in B"]);
        // A field missing from the second trace's messages.
        let mut fewer = a.clone();
        for (_, m) in fewer.topics.get_mut("/s").unwrap() {
            m.as_object_mut().unwrap().remove("ok");
        }
        let r = compare(&a, &fewer, EXACT, None);
        assert!(!r.pass);
        assert_eq!(
            r.left_out("A", "B"),
            vec!["/s/ok: signal in one trace's messages only"]
        );
        // A requested topic that neither trace has.
        let only = ["/s".to_string(), "/cpg".to_string()];
        let r = compare(&a, &a, EXACT, Some(&only));
        assert!(!r.pass);
        assert_eq!(r.left_out("A", "B"), vec!["/cpg: channel in neither trace"]);
        assert!(compare(&a, &a, EXACT, Some(&only[..1])).pass);
    }

    #[test]
    fn a_nan_written_as_null_diverges_from_a_number_and_equals_another_nan() {
        // serde_json writes NaN as null, which is how a diverged value reaches a trace.
        let a = trace("/s", &ms(0..=4));
        let mut samples = ms(0..=4);
        samples[2].1 = f64::NAN;
        let b = trace("/s", &samples);
        assert!(b.topics["/s"][2].1["x"].is_null());
        for (first, second) in [(&a, &b), (&b, &a)] {
            let r = compare(first, second, EXACT, None);
            assert!(r.complete && !r.agrees && !r.pass, "{r:?}");
            assert_eq!(r.first_divergence(), Some(("/s/x", 0.002)));
            let x = r.signals.iter().find(|s| s.signal == "/s/x").unwrap();
            assert_eq!(x.max_abs_error, f64::INFINITY);
            assert!(!compare(first, second, EXACT, None).allow_partial().pass);
        }
        assert!(compare(&b, &b, EXACT, None).pass, "NaN where both have NaN");
    }

    #[test]
    fn a_hole_inside_a_trace_is_reported_and_not_interpolated_across() {
        // The second trace lost 4–6 ms (a real-time run's unrecorded periods); the first has other values there,
        // which an interpolation across the hole (3 → 7 ms) would have flagged.
        let mut values = ms(0..=10);
        for v in &mut values[4..=6] {
            v.1 = 100.0;
        }
        let full = trace("/s", &values);
        let holed: Vec<_> = ms(0..=10)
            .into_iter()
            .filter(|(t, _)| !(4_000_000..=6_000_000).contains(t))
            .collect();
        let holed = trace("/s", &holed);
        let r = compare(&full, &holed, EXACT, None);
        assert!(r.agrees && !r.complete && !r.pass, "{r:?}");
        let c = &r.topics[0];
        assert_eq!(c.alignment, Alignment::Resampled);
        assert_eq!((c.first_messages, c.compared), (11, 8));
        assert_eq!(c.first_not_compared, vec![(0.004, 0.006)]);
        assert!(c.second_not_compared.is_empty());
        assert!(r.left_out("A", "B")[0].contains("in A only: 0.004000–0.006000 s"));
        assert!(compare(&full, &holed, EXACT, None).allow_partial().pass);
        // The other way round, the first trace's hole holds the second's messages.
        let r = compare(&holed, &full, EXACT, None);
        assert!(!r.complete && r.topics[0].second_not_compared == vec![(0.004, 0.006)]);
        // Messages sharing a stamp are one sample time, not a rate of zero: no hole anywhere.
        let mut twice = ms(0..=10);
        twice.extend(ms(0..=10));
        twice.sort_by_key(|(t, _)| *t);
        assert!(holes(&trace("/s", &twice).topics["/s"]).is_empty());
        // A slower but regular rate is no hole: every 2 ms against every 1 ms compares whole.
        let half = trace("/s", &ms(0..=10).into_iter().step_by(2).collect::<Vec<_>>());
        assert!(compare(&half, &trace("/s", &ms(0..=10)), EXACT, None).pass);
    }
}
