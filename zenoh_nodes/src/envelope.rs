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
    pub const SENSORS: &str = topics::SENSORS.schema;
    pub const ATTITUDE: &str = topics::ATTITUDE.schema;
    /// `spinal_controller::CpgOutput`: the trace's `spinal.CpgState` and what the reflex stage needs besides.
    pub const CPG: &str = "spinal.CpgOutput";
    pub const FEEDBACK: &str = "spinal.ReflexFeedback";
    pub const COMMANDS: &str = topics::COMMANDS.schema;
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

/// Why [`Decoder::try_decode`] dropped a message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Dropped {
    /// `malformed`, `wrong version`, `wrong schema`, `wrong robot` or `malformed data`.
    pub kind: &'static str,
    /// The period of a message whose header was this key's own (schema, version and robot) and only whose data
    /// did not decode: it was that period's message. `None` when the header itself was not this key's.
    pub seq: Option<u64>,
    /// The JSON error, if there was one.
    pub reason: String,
}

/// The envelope with its data left as text: the header is read once, and the data decodes straight from its own
/// bytes into the message type (through `serde_json::Value` a float would not keep its bits).
#[derive(Deserialize)]
struct Raw<'a> {
    schema: String,
    version: u32,
    robot: String,
    seq: u64,
    #[serde(borrow)]
    data: &'a serde_json::value::RawValue,
}

/// Decodes envelopes and keeps count of what it dropped: a malformed or wrong-version payload, another schema's
/// or another robot's, is counted, logged once per kind and dropped, never a crash.
#[derive(Debug, Default)]
pub struct Decoder {
    pub dropped: BTreeMap<String, u64>,
    node: String,
    /// The robot of the keys this node subscribes to: an envelope must name the same.
    robot: String,
}

impl Decoder {
    pub fn new(node: &str, robot: &str) -> Decoder {
        Decoder {
            dropped: BTreeMap::new(),
            node: node.to_string(),
            robot: robot.to_string(),
        }
    }

    /// The envelope on `key`, if it decodes as `schema`; what does not is counted and logged as [`Dropped`].
    pub fn decode<T: DeserializeOwned>(
        &mut self,
        key: &str,
        schema: &str,
        payload: &[u8],
    ) -> Option<Envelope<T>> {
        self.try_decode(key, schema, payload).ok()
    }

    /// [`Decoder::decode`] that says why it dropped a message.
    pub fn try_decode<T: DeserializeOwned>(
        &mut self,
        key: &str,
        schema: &str,
        payload: &[u8],
    ) -> Result<Envelope<T>, Dropped> {
        let dropped = match serde_json::from_slice::<Raw>(payload) {
            Err(e) => Dropped {
                kind: "malformed",
                seq: None,
                reason: e.to_string(),
            },
            Ok(e) if e.version != SCHEMA_VERSION => Dropped {
                kind: "wrong version",
                seq: None,
                reason: format!("version {}, not {SCHEMA_VERSION}", e.version),
            },
            Ok(e) if e.schema != schema => Dropped {
                kind: "wrong schema",
                seq: None,
                reason: format!("{}, not {schema}", e.schema),
            },
            Ok(e) if e.robot != self.robot => Dropped {
                kind: "wrong robot",
                seq: None,
                reason: format!("robot '{}', not '{}'", e.robot, self.robot),
            },
            Ok(e) => match serde_json::from_str::<T>(e.data.get()) {
                Ok(data) => {
                    return Ok(Envelope {
                        schema: e.schema,
                        version: e.version,
                        robot: e.robot,
                        seq: e.seq,
                        data,
                    });
                }
                Err(why) => Dropped {
                    kind: "malformed data",
                    seq: Some(e.seq),
                    reason: why.to_string(),
                },
            },
        };
        self.count_dropped(key, dropped.kind, &format!(" ({})", dropped.reason));
        Err(dropped)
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

    pub(crate) fn count_dropped(&mut self, key: &str, kind: &str, detail: &str) {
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
        let mut d = Decoder::new("test", "r");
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
        assert_eq!(d.dropped.get("k: wrong version"), Some(&1));
        assert!(d.accept("k", "law", Ok(())));
        assert!(!d.accept("k", "law", Err("rh.knee: limit is NaN".into())));
        assert_eq!(d.dropped.get("k: bad law"), Some(&1));
    }

    fn kind_of(d: &mut Decoder, payload: &[u8]) -> Result<Envelope<Vec<f64>>, Dropped> {
        d.try_decode::<Vec<f64>>("k", "x", payload)
    }

    /// The robot field is checked against the key's robot, and only a message whose header is the key's own
    /// carries its period in the drop (lock-step's plant ends the run on that).
    #[test]
    fn drops_say_their_kind_and_only_the_data_drop_names_its_period() {
        let mut d = Decoder::new("test", "r1");
        let other = Envelope::new("x", "r2", 4, vec![1.0]).encode();
        let e = kind_of(&mut d, &other).unwrap_err();
        assert_eq!((e.kind, e.seq), ("wrong robot", None));
        assert_eq!(e.reason, "robot 'r2', not 'r1'");
        assert_eq!(d.dropped.get("k: wrong robot"), Some(&1));

        let v = SCHEMA_VERSION;
        let bad_data = format!(
            r#"{{"schema": "x", "version": {v}, "robot": "r1", "seq": 7, "data": {{"no": 1}}}}"#
        );
        let e = kind_of(&mut d, bad_data.as_bytes()).unwrap_err();
        assert_eq!((e.kind, e.seq), ("malformed data", Some(7)));
        assert!(e.reason.contains("expected a sequence"), "{}", e.reason);

        // A NaN is written as null, which no f64 decodes from: a producer's bad number is its period's drop.
        let nan = Envelope::new("x", "r1", 9, vec![f64::NAN]).encode();
        let e = kind_of(&mut d, &nan).unwrap_err();
        assert_eq!((e.kind, e.seq), ("malformed data", Some(9)));
        assert!(e.reason.contains("null"), "{}", e.reason);

        // No seq at all: not any period's message.
        let no_seq = format!(r#"{{"schema": "x", "version": {v}, "robot": "r1", "data": []}}"#);
        let e = kind_of(&mut d, no_seq.as_bytes()).unwrap_err();
        assert_eq!((e.kind, e.seq), ("malformed", None));
        let e = kind_of(&mut d, b"\x00garbage{").unwrap_err();
        assert_eq!((e.kind, e.seq), ("malformed", None));

        // Fields in another order, and escapes in the header, still decode.
        let reordered = format!(
            r#"{{"data": [0.1, -0.0], "seq": 2, "robot": "r\u0031", "version": {v}, "schema": "x"}}"#
        );
        let e = kind_of(&mut d, reordered.as_bytes()).unwrap();
        assert_eq!((e.seq, e.robot.as_str()), (2, "r1"));
        assert_eq!(e.data[1].to_bits(), (-0.0f64).to_bits());
    }
}
