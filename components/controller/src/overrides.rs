//! Parameters changed by dotted key, the one home of `key = value` overrides: a scenario's `[controller]` table
//! (and its other keys, through the runner), `spinal run --set`, `spinal sweep --vary`, the `switch` events, the
//! FMU's `params.*` rows and the Zenoh nodes' parameter service (`ControllerParams::set`) all come here.
//!
//! A key names a value in the serde form of the thing it changes, the way `--dump-params` prints it:
//! `reflex.spring_damper.fore.knee_c_gain`, `cpg.weights[0][1]` (or `cpg.weights.0.1`). The value replaces the
//! one there as is (a number, a boolean, a string, an array); the result is then read back with the types and
//! checked with the ranges of the original, so an override can never produce a set of parameters that its own file
//! would not be allowed to hold. A refused override is the components' [`KeyError`]: the key at fault and the
//! reason, the same error a parameter table's own check gives.

use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::{ControllerParams, KeyError};

/// One `key = value`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Override {
    pub key: String,
    pub value: Value,
}

impl Override {
    /// `KEY=VALUE` as given on a command line; the value is read as JSON (`20`, `true`, `[1, 2]`, `"text"`),
    /// and taken as a plain string when it is not JSON (`preset=tekken-walk`).
    pub fn parse(arg: &str) -> Result<Override, KeyError> {
        let (key, text) = arg.split_once('=').ok_or_else(|| KeyError {
            key: arg.to_string(),
            reason: "expected KEY=VALUE".into(),
        })?;
        let key = key.trim();
        if key.is_empty() {
            return Err(KeyError {
                key: arg.to_string(),
                reason: "the key is empty".into(),
            });
        }
        Ok(Override::from_text(key, text))
    }

    /// `key` set to `text` read as JSON (`20`, `true`, `[1, 2]`, `"text"`), or as a plain string when it is not
    /// JSON (`tekken-walk`).
    pub fn from_text(key: &str, text: &str) -> Override {
        let text = text.trim();
        let value = serde_json::from_str(text).unwrap_or_else(|_| Value::String(text.to_string()));
        Override {
            key: key.trim().to_string(),
            value,
        }
    }
}

/// The path parts of a dotted key: names and array indices.
fn parts(key: &str) -> Result<Vec<Part<'_>>, String> {
    let mut out = Vec::new();
    for segment in key.split('.') {
        let (name, mut rest) = segment.split_at(segment.find('[').unwrap_or(segment.len()));
        if name.is_empty() && rest.is_empty() {
            return Err("empty part in the key".into());
        }
        if !name.is_empty() {
            out.push(match name.parse::<usize>() {
                Ok(i) => Part::Index(i),
                Err(_) => Part::Name(name),
            });
        }
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| format!("unclosed '[' in '{segment}'"))?;
            let index = rest[1..close]
                .parse::<usize>()
                .map_err(|_| format!("'{}' is not an array index", &rest[1..close]))?;
            out.push(Part::Index(index));
            rest = &rest[close + 1..];
            if !(rest.is_empty() || rest.starts_with('[')) {
                return Err(format!("unexpected '{rest}' after an index"));
            }
        }
    }
    Ok(out)
}

enum Part<'a> {
    Name(&'a str),
    Index(usize),
}

/// The value at `key` in a serde tree, for [`set_path`] and [`get_path`]: each part a table key or an array index,
/// errors naming the part that is not there and what is.
fn walk<'v>(tree: &'v mut Value, key: &str) -> Result<&'v mut Value, KeyError> {
    let bad = |reason: String| KeyError {
        key: key.to_string(),
        reason,
    };
    let mut node = tree;
    let mut walked = String::new();
    for part in parts(key).map_err(|e| bad(format!("no such parameter: {e}")))? {
        node = match part {
            Part::Name(name) => {
                let Value::Object(map) = node else {
                    return Err(bad(format!("'{walked}' holds a value, not a table")));
                };
                let known: Vec<String> = map.keys().cloned().collect();
                match map.get_mut(name) {
                    Some(next) => next,
                    None => {
                        let place = if walked.is_empty() {
                            "the top level".to_string()
                        } else {
                            format!("'{walked}'")
                        };
                        return Err(bad(format!(
                            "no such parameter: no '{name}' in {place} (there: {})",
                            known.join(", ")
                        )));
                    }
                }
            }
            Part::Index(i) => {
                let Value::Array(items) = node else {
                    return Err(bad(format!("'{walked}' is not an array")));
                };
                let n = items.len();
                items
                    .get_mut(i)
                    .ok_or_else(|| bad(format!("index {i} is out of range ('{walked}' has {n})")))?
            }
        };
        if !walked.is_empty() {
            walked.push('.');
        }
        walked += &match part {
            Part::Name(n) => n.to_string(),
            Part::Index(i) => i.to_string(),
        };
    }
    Ok(node)
}

/// Replaces the value at `key` in a serde tree; the key must already exist there (no new keys by typo).
pub fn set_path(tree: &mut Value, key: &str, value: Value) -> Result<(), KeyError> {
    let node = walk(tree, key)?;
    if node.is_object() && !value.is_object() {
        return Err(KeyError {
            key: key.to_string(),
            reason: format!(
                "is a table ({}); give one of its values",
                node.as_object()
                    .map(|m| m.keys().cloned().collect::<Vec<_>>().join(", "))
                    .unwrap_or_default()
            ),
        });
    }
    *node = value;
    Ok(())
}

/// The value at `key` in the serde form of `base`, read as [`set_path`] reads keys.
pub fn get_path<T: Serialize>(base: &T, key: &str) -> Result<Value, KeyError> {
    let mut tree = serde_json::to_value(base).expect("parameter sets serialize");
    walk(&mut tree, key).map(|v| v.take())
}

/// `T` with the overrides applied over its serde form, read back with its types (errors name the key at fault).
pub fn apply_to<T: Serialize + DeserializeOwned>(
    base: &T,
    overrides: &[Override],
) -> Result<T, KeyError> {
    let mut tree = serde_json::to_value(base).expect("parameter sets serialize");
    for o in overrides {
        set_path(&mut tree, &o.key, o.value.clone())?;
    }
    serde_path_to_error::deserialize(tree).map_err(|e| {
        let key = e.path().to_string();
        KeyError {
            key: if key == "." {
                overrides
                    .iter()
                    .map(|o| o.key.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            } else {
                key
            },
            reason: e.into_inner().to_string(),
        }
    })
}

/// A controller's parameters with the overrides applied, validated like a preset.
pub fn apply(
    base: &ControllerParams,
    overrides: &[Override],
) -> Result<ControllerParams, KeyError> {
    let params = apply_to(base, overrides)?;
    // Checked on the result, so a list that also changes the speed command is judged by the command it sets.
    for o in overrides {
        params.refuse_replaced_key(&o.key)?;
    }
    params.validate()?;
    Ok(params)
}

/// Flattens a nested table (as TOML reads `a.b.c = 1` under `[controller]`) into dotted keys, in order.
pub fn flatten(table: &serde_json::Map<String, Value>) -> Vec<Override> {
    fn walk(prefix: &str, table: &serde_json::Map<String, Value>, out: &mut Vec<Override>) {
        for (k, v) in table {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                Value::Object(inner) => walk(&key, inner, out),
                _ => out.push(Override {
                    key,
                    value: v.clone(),
                }),
            }
        }
    }
    let mut out = Vec::new();
    walk("", table, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trot() -> ControllerParams {
        crate::preset("tekken2-trot").unwrap()
    }

    #[test]
    fn a_dotted_key_changes_that_value_only() {
        let base = trot();
        let set = Override::parse("reflex.spring_damper.fore.knee_c_gain=20").unwrap();
        let p = apply(&base, &[set]).unwrap();
        let (mut a, b) = (
            serde_json::to_value(&p).unwrap(),
            serde_json::to_value(&base).unwrap(),
        );
        let pointer = "/reflex/spring_damper/fore/knee_c_gain";
        assert_eq!(a.pointer(pointer), Some(&Value::from(20.0)));
        *a.pointer_mut(pointer).unwrap() = b.pointer(pointer).unwrap().clone();
        assert_eq!(a, b, "nothing else changed");
        let w = base.cpg.as_ref().unwrap().weights;
        let p = apply(
            &base,
            &[Override::parse("cpg.weights[0][1]=-0.25").unwrap()],
        )
        .unwrap();
        let q = apply(&base, &[Override::parse("cpg.weights.0.1=-0.25").unwrap()]).unwrap();
        assert_eq!(p, q, "both index spellings");
        assert_ne!(p.cpg.unwrap().weights, w);
    }

    #[test]
    fn bad_overrides_name_the_key_and_the_reason() {
        let base = trot();
        let e = apply(
            &base,
            &[Override::parse("reflex.spring_damper.fore.knee_c_gian=20").unwrap()],
        )
        .unwrap_err();
        assert_eq!(e.key, "reflex.spring_damper.fore.knee_c_gian");
        assert!(
            e.reason.contains("no 'knee_c_gian'") && e.reason.contains("knee_c_gain"),
            "{e}"
        );
        let e = apply(
            &base,
            &[Override::parse("reflex.stretch_reflex.enabled=maybe").unwrap()],
        )
        .unwrap_err();
        assert_eq!(e.key, "reflex.stretch_reflex.enabled", "{e}");
        assert!(e.reason.contains("expected a boolean"), "{e}");
        let e = apply(&base, &[Override::parse("upper.turn=3").unwrap()]).unwrap_err();
        assert_eq!(e.key, "upper.turn", "{e}");
        let e = apply(
            &base,
            &[Override::parse("reflex.stretch_reflex=1").unwrap()],
        )
        .unwrap_err();
        assert!(e.reason.contains("is a table"), "{e}");
        let e = apply(&base, &[Override::parse("cpg.weights[9][0]=1").unwrap()]).unwrap_err();
        assert!(e.reason.contains("out of range"), "{e}");
        assert!(Override::parse("knee").is_err());
        let owaki = crate::preset("owaki-walk").unwrap();
        let e = apply(
            &owaki,
            &[Override::parse("reflex.stretch_reflex.enabled=false").unwrap()],
        )
        .unwrap_err();
        assert!(e.reason.contains("no 'reflex'"), "{e}");
    }

    /// tekken-walk's θ_stance comes from `upper.speed` every period: its girdle target given as a key would be
    /// accepted and do nothing, so it is refused as `ControllerParams::set` refuses it; with the speed command
    /// switched off in the same list, the key counts again.
    #[test]
    fn a_key_the_speed_command_replaces_is_refused() {
        let walk = crate::preset("tekken-walk").unwrap();
        let key = "reflex.spring_damper.fore.hip_c_target";
        let e = apply(&walk, &[Override::parse(&format!("{key}=-0.9")).unwrap()]).unwrap_err();
        assert_eq!(e.key, key);
        assert!(e.reason.contains("upper.speed"), "{e}");
        let p = apply(
            &walk,
            &[
                Override::parse("reflex.spring_damper.speed_command=none").unwrap(),
                Override::parse(&format!("{key}=-0.9")).unwrap(),
            ],
        )
        .unwrap();
        assert_eq!(
            p.reflex.unwrap().spring_damper.unwrap().fore.hip_c_target,
            -0.9
        );
    }

    #[test]
    fn nested_tables_flatten_to_dotted_keys() {
        let table: serde_json::Map<String, Value> = toml::from_str(
            "reflex.stretch_reflex.enabled = false\n\"cpg.oscillator.tau\" = 0.05\n",
        )
        .unwrap();
        let keys: Vec<String> = flatten(&table).into_iter().map(|o| o.key).collect();
        assert_eq!(
            keys,
            ["cpg.oscillator.tau", "reflex.stretch_reflex.enabled"]
        );
    }
}
