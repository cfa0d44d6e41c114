//! The one error for "this key is wrong, and why", and the range checks that produce it; shared by the plant and
//! the components (it depends on nothing of either).
//!
//! Every parameter table in `components/` checks its values with these helpers so that an out-of-range value is
//! reported with the full TOML key that holds it, e.g. `cpg.tau: must be > 0, got -0.1`. The plant names its bad
//! inputs (`trunk force`, `plant snapshot`) and terrain keys with the same [`KeyError`], the runner its overrides
//! (`--set`, `[controller]` tables, sweeps) and events; a scenario file's error is a [`KeyError`] plus the file.

use thiserror::Error;

/// The thing at fault and the reason, shown as `key: reason`: a parameter or override named by its dotted TOML
/// key (`reflex.stretch.active_time`), or a named input (`trunk force`). `-` as the key means the whole table
/// or file.
#[derive(Clone, Debug, PartialEq, Error)]
#[error("{key}: {reason}")]
pub struct KeyError {
    pub key: String,
    pub reason: String,
}

impl KeyError {
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            reason: reason.into(),
        }
    }

    /// The same fault named from one table further out: `tau` under `cpg` is `cpg.tau`.
    #[must_use]
    pub fn under(mut self, table: &str) -> Self {
        self.key = format!("{table}.{}", self.key);
        self
    }
}

/// Builds dotted keys (`reflex.stretch.active_time`) while walking nested parameter tables.
#[derive(Clone, Copy, Debug)]
pub struct Key<'a> {
    parent: Option<&'a Key<'a>>,
    name: &'a str,
}

impl<'a> Key<'a> {
    pub const fn root(name: &'a str) -> Self {
        Self { parent: None, name }
    }

    pub fn child(&'a self, name: &'a str) -> Key<'a> {
        Key {
            parent: Some(self),
            name,
        }
    }

    pub fn path(&self) -> String {
        match self.parent {
            Some(p) => {
                let base = p.path();
                if base.is_empty() {
                    self.name.to_string()
                } else {
                    format!("{base}.{}", self.name)
                }
            }
            None => self.name.to_string(),
        }
    }

    fn err(&self, field: &str, reason: String) -> KeyError {
        KeyError::new(self.child(field).path(), reason)
    }

    pub fn finite(&self, field: &str, value: f64) -> Result<(), KeyError> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(self.err(field, format!("must be finite, got {value}")))
        }
    }

    pub fn positive(&self, field: &str, value: f64) -> Result<(), KeyError> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(self.err(field, format!("must be > 0, got {value}")))
        }
    }

    pub fn non_negative(&self, field: &str, value: f64) -> Result<(), KeyError> {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(self.err(field, format!("must be >= 0, got {value}")))
        }
    }

    pub fn in_range(&self, field: &str, value: f64, lo: f64, hi: f64) -> Result<(), KeyError> {
        if value.is_finite() && (lo..=hi).contains(&value) {
            Ok(())
        } else {
            Err(self.err(field, format!("must be in [{lo}, {hi}], got {value}")))
        }
    }

    /// A relation between two fields that no single range expresses.
    pub fn require(
        &self,
        field: &str,
        ok: bool,
        reason: impl Into<String>,
    ) -> Result<(), KeyError> {
        if ok {
            Ok(())
        } else {
            Err(self.err(field, reason.into()))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_full_key() {
        let root = Key::root("");
        let cpg = root.child("cpg");
        let e = cpg.positive("tau", -0.1).unwrap_err();
        assert_eq!(e.to_string(), "cpg.tau: must be > 0, got -0.1");
        let deep = cpg.child("network");
        assert_eq!(
            deep.in_range("w", 9.0, -5.0, 5.0).unwrap_err().key,
            "cpg.network.w"
        );
        assert!(cpg.positive("tau", f64::NAN).is_err());
        assert!(cpg.non_negative("x", 0.0).is_ok());
    }

    #[test]
    fn a_fault_named_from_further_out_keeps_its_reason() {
        let e = KeyError::new("tau", "must be > 0, got -0.1").under("cpg");
        assert_eq!(e, KeyError::new("cpg.tau", "must be > 0, got -0.1"));
        assert_eq!(
            e.under("controller").to_string(),
            "controller.cpg.tau: must be > 0, got -0.1"
        );
    }
}
