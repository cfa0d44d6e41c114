//! Sweeps: a scenario run at every point of a grid of values (`--vary key=a:b:n`, the keys of
//! [`Scenario::set`]), the points in parallel on all cores (rayon; `RAYON_NUM_THREADS` limits them), every summary
//! figure per point as CSV and JSON, and a success map.
//!
//! Each point is an ordinary deterministic run, so a point's row is what `spinal run --set key=value` prints for it.

use rayon::prelude::*;
use serde::Serialize;
use serde_json::Value;

use crate::overrides::Override;
use crate::{Scenario, Summary, run};
use spinal_controller::KeyError;

/// One varied key and its values.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Vary {
    pub key: String,
    pub values: Vec<f64>,
}

impl Vary {
    /// `KEY=A:B:N`: N values evenly from A to B (N = 1 is A alone).
    pub fn parse(arg: &str) -> Result<Vary, KeyError> {
        let bad = |reason: &str| KeyError {
            key: arg.to_string(),
            reason: reason.to_string(),
        };
        let (key, range) = arg
            .split_once('=')
            .ok_or_else(|| bad("expected KEY=A:B:N"))?;
        let parts: Vec<&str> = range.split(':').collect();
        let [a, b, n] = parts[..] else {
            return Err(bad("expected KEY=A:B:N"));
        };
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(&format!("'{s}' is not a finite number")))
        };
        let (a, b) = (num(a)?, num(b)?);
        let n: usize = n
            .trim()
            .parse()
            .ok()
            .filter(|n| *n >= 1)
            .ok_or_else(|| bad(&format!("'{n}' is not a count >= 1")))?;
        let values = (0..n)
            .map(|i| {
                if n == 1 {
                    a
                } else {
                    a + (b - a) * i as f64 / (n - 1) as f64
                }
            })
            .collect();
        Ok(Vary {
            key: key.trim().to_string(),
            values,
        })
    }
}

/// The outcome at one grid point.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    /// The varied values, in the order of the keys.
    pub values: Vec<f64>,
    /// The run's figures, or why it could not run.
    pub summary: Option<Summary>,
    pub error: Option<String>,
}

impl Point {
    /// The share of the duration the robot stayed up (1 = no fall, no early stop), for the success map.
    pub fn survived(&self, duration: f64) -> Option<f64> {
        let s = self.summary.as_ref()?;
        let end = s.metrics.fell_at.unwrap_or(if s.stopped.is_some() {
            s.duration
        } else {
            duration
        });
        Some(end / duration)
    }
}

/// Every point of the grid, the first key varying slowest.
pub fn grid(varies: &[Vary]) -> Vec<Vec<f64>> {
    varies.iter().fold(vec![vec![]], |points, v| {
        points
            .iter()
            .flat_map(|p| {
                v.values.iter().map(move |x| {
                    let mut q = p.clone();
                    q.push(*x);
                    q
                })
            })
            .collect()
    })
}

/// The scenario at one point; a bad key or value is reported before anything runs.
pub fn scenario_at(base: &Scenario, varies: &[Vary], values: &[f64]) -> Result<Scenario, String> {
    let mut s = base.clone();
    for (v, x) in varies.iter().zip(values) {
        // Integers stay integers, so keys holding counts or seeds take them.
        let value = if x.fract() == 0.0 && x.abs() < 9e15 {
            Value::from(*x as i64)
        } else {
            Value::from(*x)
        };
        s.set(&Override {
            key: v.key.clone(),
            value,
        })
        .map_err(|e| format!("--vary {}={x}: {}", v.key, e.fault))?;
    }
    Ok(s)
}

/// Runs every point (in parallel), calling `done` after each. Every point's scenario is checked first, so a bad
/// `--vary` fails at once, not after hours.
pub fn sweep(
    base: &Scenario,
    varies: &[Vary],
    done: impl Fn() + Sync,
) -> Result<Vec<Point>, String> {
    let points = grid(varies);
    let scenarios: Vec<Scenario> = points
        .iter()
        .map(|p| scenario_at(base, varies, p))
        .collect::<Result<_, _>>()?;
    Ok(points
        .into_par_iter()
        .zip(scenarios)
        .map(|(values, s)| {
            let out = run(&s, |_, _| {});
            done();
            match out {
                Ok(summary) => Point {
                    values,
                    summary: Some(summary),
                    error: None,
                },
                Err(e) => Point {
                    values,
                    summary: None,
                    error: Some(e.to_string()),
                },
            }
        })
        .collect())
}

/// A summary's figures as flat `name → value` columns (arrays indexed: `duty_factors[0]`), in a fixed order.
pub fn columns(summary: &Summary) -> Vec<(String, Value)> {
    fn walk(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
        match v {
            Value::Object(map) => {
                for (k, v) in map {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, v, out);
                }
            }
            Value::Array(items) => {
                for (i, v) in items.iter().enumerate() {
                    walk(&format!("{prefix}[{i}]"), v, out);
                }
            }
            _ => out.push((prefix.to_string(), v.clone())),
        }
    }
    let mut out = Vec::new();
    walk(
        "",
        &serde_json::to_value(summary).expect("summaries serialize"),
        &mut out,
    );
    out
}

fn csv_field(v: &Value) -> String {
    let text = match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text
    }
}

/// The outcomes as CSV: the varied keys, then every summary figure, then the error (if a point could not run).
pub fn csv(varies: &[Vary], points: &[Point]) -> String {
    let names: Vec<String> = points
        .iter()
        .find_map(|p| p.summary.as_ref())
        .map(|s| columns(s).into_iter().map(|(k, _)| k).collect())
        .unwrap_or_default();
    let mut out = String::new();
    let header: Vec<String> = varies
        .iter()
        .map(|v| v.key.clone())
        .chain(names.iter().cloned())
        .chain(["error".to_string()])
        .map(|h| csv_field(&Value::String(h)))
        .collect();
    out += &header.join(",");
    out.push('\n');
    for p in points {
        let mut row: Vec<String> = p.values.iter().map(|v| v.to_string()).collect();
        let figures = p.summary.as_ref().map(columns).unwrap_or_default();
        row.extend(names.iter().map(|n| {
            figures
                .iter()
                .find(|(k, _)| k == n)
                .map_or(String::new(), |(_, v)| csv_field(v))
        }));
        row.push(csv_field(
            &p.error.clone().map(Value::String).unwrap_or(Value::Null),
        ));
        out += &row.join(",");
        out.push('\n');
    }
    out
}

/// The outcomes as JSON: the keys and, per point, its values, summary and error.
pub fn json(varies: &[Vary], points: &[Point]) -> String {
    serde_json::to_string_pretty(&serde_json::json!({
        "vary": varies,
        "points": points,
    }))
    .expect("outcomes serialize")
}

/// The success map: survived share of the duration over the first two keys (one key: a single row).
pub fn success_figure(
    title: &str,
    varies: &[Vary],
    points: &[Point],
    duration: f64,
) -> crate::plot::Figure {
    let single = [0.0];
    let (xs, ys): (&[f64], &[f64]) = match varies {
        [x] => (&x.values, &single),
        [x, y, ..] => (&x.values, &y.values),
        [] => (&single, &single),
    };
    let mut grid = vec![vec![None; xs.len()]; ys.len()];
    for p in points {
        let ix = xs.iter().position(|v| p.values.first() == Some(v));
        let iy = if varies.len() >= 2 {
            ys.iter().position(|v| p.values.get(1) == Some(v))
        } else {
            Some(0)
        };
        if let (Some(ix), Some(iy)) = (ix, iy) {
            // With more than two keys, a cell shows the worst of the points behind it.
            let s = p.survived(duration);
            let cell: &mut Option<f64> = &mut grid[iy][ix];
            *cell = match (*cell, s) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
        }
    }
    let y_name = varies.get(1).map_or("", |v| v.key.as_str());
    crate::plot::success_map(
        title,
        (varies.first().map_or("", |v| v.key.as_str()), xs),
        (y_name, ys),
        &grid,
        "share of the duration without a fall: red 0, green 1",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vary_gives_evenly_spaced_values_and_names_its_faults() {
        let v = Vary::parse("reflex.x=0:1:5").unwrap();
        assert_eq!(v.values, vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(Vary::parse("k=2:9:1").unwrap().values, vec![2.0]);
        for bad in ["k=0:1", "k=0:x:3", "k=0:1:0", "k"] {
            let e = Vary::parse(bad).unwrap_err();
            assert_eq!(e.key, bad);
        }
    }

    #[test]
    fn the_grid_is_the_product_first_key_slowest() {
        let a = Vary::parse("a=0:1:2").unwrap();
        let b = Vary::parse("b=10:30:3").unwrap();
        let g = grid(&[a, b]);
        assert_eq!(g.len(), 6);
        assert_eq!(g[0], vec![0.0, 10.0]);
        assert_eq!(g[2], vec![0.0, 30.0]);
        assert_eq!(g[3], vec![1.0, 10.0]);
    }

    #[test]
    fn csv_quotes_what_needs_it() {
        assert_eq!(csv_field(&Value::String("a,b".into())), "\"a,b\"");
        assert_eq!(
            csv_field(&Value::String("say \"x\"".into())),
            "\"say \"\"x\"\"\""
        );
        assert_eq!(csv_field(&Value::Null), "");
        assert_eq!(csv_field(&Value::from(0.5)), "0.5");
    }
}
