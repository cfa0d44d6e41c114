//! The one message encoding: a JSON envelope with the schema name and version around every payload.
//!
//! ```json
//! {"schema": "spinal.Sensors", "version": 1, "robot": "r1", "seq": 0, "data": { ... }}
//! ```
//! `version` is `spinal_msgs::SCHEMA_VERSION`; `seq` is the control period k. Floats are written shortest
//! round-trip and read back with serde_json's `float_roundtrip`, so a value crosses the wire bit for bit.

use std::collections::BTreeMap;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

pub const SCHEMA_VERSION: u32 = spinal_msgs::SCHEMA_VERSION;

/// Schema names: the trace's own (`spinal_trace::topics`) for the messages a trace records, the wire's only ones
/// here.
pub mod schema {
    use spinal_trace::topics;
    pub const SENSORS: &str = topics::SENSORS.1;
    pub const ATTITUDE: &str = topics::ATTITUDE.1;
    /// `spinal_controller::CpgOutput`: the trace's `spinal.CpgState` and what the reflex stage needs besides.
    pub const CPG: &str = "spinal.CpgOutput";
    pub const FEEDBACK: &str = "spinal.ReflexFeedback";
    pub const COMMANDS: &str = topics::COMMANDS.1;
    pub const PLANT_STATE: &str = "spinal.PlantSnapshot";
    pub const EVENT: &str = "spinal.RunEvent";
    pub const PARAMETER_CHANGE: &str = "spinal.ParameterChange";
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Envelope<T> {
    pub schema: String,
    pub version: u32,
    pub robot: String,
    /// The control period k this message belongs to.
    pub seq: u64,
    pub data: T,
}

impl<T: Serialize> Envelope<T> {
    pub fn new(schema: &str, robot: &str, seq: u64, data: T) -> Envelope<T> {
        Envelope {
            schema: schema.to_string(),
            version: SCHEMA_VERSION,
            robot: robot.to_string(),
            seq,
            data,
        }
    }

    pub fn encode(&self) -> Vec<u8> {
        serde_json::to_vec(self).expect("messages serialize")
    }
}

/// Run events on `spinal/<robot>/events`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RunEvent {
    /// The run is over after `periods` periods; `stopped` says why it ended early, if it did.
    End {
        periods: u64,
        stopped: Option<String>,
        /// What the wall clock did to a real-time run.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        realtime: Option<RealtimeReport>,
    },
    /// Real time: the plant's watchdog holds the joints in the damped standing posture from `period` on.
    SafePosture {
        period: u64,
        time: f64,
        reason: String,
    },
    /// Real time: fresh commands again, from every controller-side node; the plant holds them from `period` on.
    Resumed { period: u64, time: f64 },
}

/// The deadline statistics of a real-time run, counted by the plant.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RealtimeReport {
    /// Periods whose own commands had not arrived by the period's deadline (older ones were held).
    pub late_commands: u64,
    /// Periods the plant itself began after their deadline (its own step overran the clock).
    pub overruns: u64,
    /// Periods in the safe posture.
    pub safe_periods: u64,
    /// The largest lag of the plant behind the wall clock at a period's start, s.
    pub max_lag: f64,
    /// The sensor-to-command latency, from publishing a period's sensors to receiving that period's commands
    /// (the controller's whole round trip: vestibular, cpg and reflex, or the combined node), s: median, 99th
    /// percentile and largest; `None` when no period's commands came back.
    #[serde(default)]
    pub latency_p50: Option<f64>,
    #[serde(default)]
    pub latency_p99: Option<f64>,
    #[serde(default)]
    pub latency_max: Option<f64>,
}

/// Decodes envelopes and keeps count of what it dropped: a malformed or wrong-version payload is counted, logged
/// once per kind and dropped, never a crash.
#[derive(Debug, Default)]
pub struct Decoder {
    pub dropped: BTreeMap<String, u64>,
    node: String,
}

impl Decoder {
    pub fn new(node: &str) -> Decoder {
        Decoder {
            dropped: BTreeMap::new(),
            node: node.to_string(),
        }
    }

    pub fn decode<T: DeserializeOwned>(
        &mut self,
        key: &str,
        schema: &str,
        payload: &[u8],
    ) -> Option<Envelope<T>> {
        let kind = match serde_json::from_slice::<Envelope<serde_json::Value>>(payload) {
            Err(_) => "malformed",
            Ok(e) if e.version != SCHEMA_VERSION => "wrong version",
            Ok(e) if e.schema != schema => "wrong schema",
            Ok(e) => match serde_json::from_value::<T>(e.data) {
                // Decode again from the bytes: going through `Value` would not keep every float's bits.
                Ok(_) => match serde_json::from_slice::<Envelope<T>>(payload) {
                    Ok(e) => return Some(e),
                    Err(_) => "malformed",
                },
                Err(_) => "malformed data",
            },
        };
        self.count_dropped(key, kind, "");
        None
    }

    /// Whether a decoded message passes a check of its content (`checked`); if not, it is dropped and counted
    /// as `bad <what>` like a malformed one.
    pub fn accept(&mut self, key: &str, what: &str, checked: Result<(), String>) -> bool {
        match checked {
            Ok(()) => true,
            Err(why) => {
                self.count_dropped(key, &format!("bad {what}"), &format!(" ({why})"));
                false
            }
        }
    }

    fn count_dropped(&mut self, key: &str, kind: &str, detail: &str) {
        let n = self.dropped.entry(format!("{key}: {kind}")).or_insert(0);
        *n += 1;
        if *n == 1 {
            eprintln!(
                "{}: dropped a {kind} message on {key}{detail} (logged once per kind)",
                self.node
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_cross_bit_for_bit_and_bad_payloads_are_dropped() {
        let values: Vec<f64> = vec![
            0.1,
            -0.0,
            1.0 / 3.0,
            2.2250738585072014e-308,
            1e300,
            -7.123456789012345e-5,
        ];
        let bytes = Envelope::new("x", "r", 3, values.clone()).encode();
        let mut d = Decoder::new("test");
        let back: Envelope<Vec<f64>> = d.decode("k", "x", &bytes).unwrap();
        for (a, b) in values.iter().zip(&back.data) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        assert!(d.decode::<Vec<f64>>("k", "x", b"garbage").is_none());
        assert!(d.decode::<Vec<f64>>("k", "y", &bytes).is_none());
        let mut wrong = Envelope::new("x", "r", 3, values);
        wrong.version += 1;
        assert!(d.decode::<Vec<f64>>("k", "x", &wrong.encode()).is_none());
        assert_eq!(d.dropped.values().sum::<u64>(), 3);
        assert!(d.accept("k", "law", Ok(())));
        assert!(!d.accept("k", "law", Err("rh.knee: limit is NaN".into())));
        assert_eq!(d.dropped.get("k: bad law"), Some(&1));
    }
}
