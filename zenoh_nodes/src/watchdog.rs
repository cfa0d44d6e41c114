//! The real-time plant's watchdog and its safe posture, without IO: the plant node feeds it what arrives and asks
//! it at each deadline what the period holds (DESIGN.md §8: a watchdog puts the joints in a damped safe posture
//! when commands go stale or a node's liveliness is lost).

use std::collections::BTreeSet;
use std::time::Duration;

use spinal_msgs::{Commands, Leg, LegJoint, Sensors, ServoLaw};

use crate::envelope::RunEvent;

/// The settings of the real-time plant's [`Watchdog`]: when the newest commands are older than `stale_after`, or
/// a controller-side node's liveliness token is gone, the joints are held by a damped PD at the robot's standing
/// pose. Commands are as old as the sensors they answer (the start of their period), not as their arrival: a
/// controller that keeps answering, but ever further behind, is as stale as one that stopped.
#[derive(Clone, Copy, Debug)]
pub struct WatchdogConfig {
    pub stale_after: Duration,
    /// Stiffness toward the standing pose, N m/rad (N/m for prismatic joints).
    pub kp: f64,
    /// Damping, N m s/rad.
    pub kd: f64,
}

/// The real-time plant's watchdog, without IO: the plant feeds it the commands that arrive ([`Watchdog::received`])
/// and, at each period's deadline, the wall-clock time and the controller-side nodes whose liveliness is lost;
/// [`Watchdog::decide`] says whether the period's own commands were late, what the period holds, and when the
/// safe posture begins and ends. The plant only publishes and applies that.
#[derive(Debug)]
pub struct Watchdog {
    config: WatchdogConfig,
    /// The control period on the wall clock.
    period: Duration,
    /// The newest commands and the period they answer.
    newest: Option<(u64, Commands)>,
    safe: bool,
}

/// What the watchdog decided at one period's deadline.
#[derive(Debug, PartialEq)]
pub struct Decision {
    /// The period's own commands had not arrived by its deadline.
    pub late: bool,
    /// The safe posture begins (`SafePosture`) or ends (`Resumed`) at this period: the event to publish.
    pub event: Option<RunEvent>,
    /// The newest commands and the period they answer, to hold (as `hold_newest` does); `None`: the safe
    /// posture (also before any commands came, with no event).
    pub hold: Option<(u64, Commands)>,
}

impl Watchdog {
    pub fn new(config: WatchdogConfig, period: Duration) -> Watchdog {
        Watchdog {
            config,
            period,
            newest: None,
            safe: false,
        }
    }

    /// Commands that arrived in period `k`, decoded and accepted, answering period `seq`; older ones than the
    /// newest are ignored. Commands of a period beyond `k` answer no sensors this plant published: refused
    /// (`false`), for held they would never age and the watchdog would never trip.
    pub fn received(&mut self, k: u64, seq: u64, commands: Commands) -> bool {
        if seq > k {
            return false;
        }
        if self
            .newest
            .as_ref()
            .is_none_or(|(newest, _)| seq >= *newest)
        {
            self.newest = Some((seq, commands));
        }
        true
    }

    /// Period `k` at its deadline: `elapsed` is the wall-clock time since period 0 began, `time` the period's
    /// simulated time (for the event), `lost` the controller-side nodes whose liveliness is gone.
    pub fn decide(
        &mut self,
        k: u64,
        time: f64,
        elapsed: Duration,
        lost: &BTreeSet<String>,
    ) -> Decision {
        let late = self.newest.as_ref().is_none_or(|(seq, _)| *seq != k);
        // Commands are as old as the sensors they answer, which went out when their period began; before any
        // commands, as old as the run.
        let answered = self
            .newest
            .as_ref()
            .map_or(Duration::ZERO, |(seq, _)| self.period * *seq as u32);
        let age = elapsed.saturating_sub(answered);
        let stale_after = self.config.stale_after;
        let reason = if !lost.is_empty() {
            Some(format!(
                "the liveliness of {} is lost",
                lost.iter().cloned().collect::<Vec<_>>().join(", ")
            ))
        } else if age > stale_after {
            Some(format!(
                "the newest commands are {:.1} ms old, from the sensors they answer (> {:.1} ms)",
                age.as_secs_f64() * 1e3,
                stale_after.as_secs_f64() * 1e3
            ))
        } else {
            None
        };
        let mut event = None;
        if reason.is_some() != self.safe {
            self.safe = reason.is_some();
            event = Some(match reason {
                Some(reason) => RunEvent::SafePosture {
                    period: k,
                    time,
                    reason,
                },
                None => RunEvent::Resumed { period: k, time },
            });
        }
        Decision {
            late,
            event,
            hold: if self.safe { None } else { self.newest },
        }
    }
}

/// The damped safe posture: a PD on every actuated leg joint toward the robot's standing pose, from the sensors
/// (what a real robot's bridge has too).
pub fn safe_posture(
    robot: &spinal_plant::robot::Robot,
    sensors: &Sensors,
    w: &WatchdogConfig,
) -> Commands {
    let mut c = Commands {
        time: sensors.time,
        ..Default::default()
    };
    for leg in Leg::ALL {
        for slot in LegJoint::ALL {
            if let Some(j) = robot.leg_joint(leg, slot)
                && robot.model.joint(j).actuated
            {
                let law = ServoLaw {
                    feedforward: 0.0,
                    target: robot.standing_pose[j],
                    stiffness: w.kp,
                    damping: w.kd,
                    limit: ServoLaw::UNLIMITED,
                };
                c.legs[leg.index()].set(slot, law, sensors.leg(leg).joint(slot));
            }
        }
    }
    c
}

/// What the real-time plant holds over period k from the newest commands it has, those answering period `seq`:
/// `Commands_k` as they came; after a missed deadline (seq < k) the older commands' servo laws closed on this
/// period's `Sensors_k` ([`Commands::evaluated_on`]), as a robot's servo loops at its motors would, not the torques
/// they gave on the sensors they answered.
/// (`seq` is at most `k`: [`Watchdog::received`] refuses commands of later periods.)
pub(crate) fn hold_newest(seq: u64, newest: &Commands, k: u64, sensors: &Sensors) -> Commands {
    if seq == k {
        *newest
    } else {
        newest.evaluated_on(sensors)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn watchdog() -> Watchdog {
        let config = WatchdogConfig {
            stale_after: Duration::from_millis(100),
            kp: 30.0,
            kd: 0.25,
        };
        Watchdog::new(config, Duration::from_millis(1))
    }

    fn millis(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    /// Commands that keep their period hold; commands answering ever older sensors go stale by their period, not
    /// their arrival: the safe posture begins once (one event), holds without more events, and ends with one
    /// `resumed` when commands of the current period come again.
    #[test]
    fn the_watchdog_enters_the_safe_posture_on_stale_commands_and_resumes() {
        let mut w = watchdog();
        let none = BTreeSet::new();
        // Before any commands: the safe posture, late, and no event (nothing was resumed from).
        let d = w.decide(0, 0.0, millis(0), &none);
        assert_eq!((d.late, &d.event, d.hold), (true, &None, None));
        let c = Commands::default();
        for k in 1..=5 {
            w.received(k, k, c);
            let d = w.decide(k, 0.0, millis(k), &none);
            assert_eq!((d.late, &d.event, d.hold), (false, &None, Some((k, c))));
        }
        // Period 5's commands held on: late, but not stale until 100 ms after period 5 began.
        let d = w.decide(105, 0.105, millis(105), &none);
        assert_eq!((d.late, &d.event, d.hold), (true, &None, Some((5, c))));
        // A late arrival of an older period does not replace the newest.
        w.received(106, 3, c);
        let d = w.decide(106, 0.106, millis(106), &none);
        assert!(matches!(
            d.event,
            Some(RunEvent::SafePosture { period: 106, ref reason, .. })
                if reason.starts_with("the newest commands are 101.0 ms old")
        ));
        assert_eq!(d.hold, None);
        let d = w.decide(107, 0.107, millis(107), &none);
        assert_eq!((&d.event, d.hold), (&None, None));
        w.received(108, 108, c);
        let d = w.decide(108, 0.108, millis(108), &none);
        assert_eq!(
            (d.late, &d.event, d.hold),
            (
                false,
                &Some(RunEvent::Resumed {
                    period: 108,
                    time: 0.108
                }),
                Some((108, c))
            )
        );
    }

    /// Commands claiming a period the plant has not reached (another run's) are refused: they are never held,
    /// so they cannot keep the watchdog from tripping, and the plant's own commands still count.
    #[test]
    fn commands_of_a_future_period_are_refused() {
        let mut w = watchdog();
        let none = BTreeSet::new();
        let c = Commands::default();
        assert!(w.received(4, 4, c));
        assert!(!w.received(5, 5_000, c), "a period beyond the current one");
        let d = w.decide(5, 0.005, millis(5), &none);
        assert_eq!((d.late, d.hold), (true, Some((4, c))));
        // Still not held once stale: the watchdog trips on the plant's own newest commands.
        assert!(!w.received(200, 5_000, c));
        let d = w.decide(200, 0.2, millis(200), &none);
        assert!(
            matches!(d.event, Some(RunEvent::SafePosture { .. })),
            "{d:?}"
        );
        assert_eq!(d.hold, None);
    }

    /// A lost liveliness token takes over even from fresh commands, and its return resumes.
    #[test]
    fn the_watchdog_enters_the_safe_posture_on_lost_liveliness() {
        let mut w = watchdog();
        let c = Commands::default();
        let lost = BTreeSet::from(["cpg".to_string(), "reflex".to_string()]);
        w.received(0, 0, c);
        let d = w.decide(0, 0.0, millis(0), &lost);
        assert_eq!(
            d.event,
            Some(RunEvent::SafePosture {
                period: 0,
                time: 0.0,
                reason: "the liveliness of cpg, reflex is lost".into()
            })
        );
        assert_eq!((d.late, d.hold), (false, None));
        w.received(1, 1, c);
        let d = w.decide(1, 0.001, millis(1), &BTreeSet::new());
        assert!(matches!(d.event, Some(RunEvent::Resumed { period: 1, .. })));
        assert_eq!(d.hold, Some((1, c)));
    }

    /// The period's own commands are held as they came; older ones are their knee law on the fresh knee reading,
    /// which a replay of their torque would not be.
    #[test]
    fn a_late_period_closes_the_newest_laws_on_its_own_sensors() {
        use spinal_msgs::JointReading;
        let law = ServoLaw {
            feedforward: -0.3,
            target: 0.4,
            stiffness: 6.0,
            damping: 0.2,
            limit: 4.0,
        };
        let mut answered = Sensors::default();
        answered.legs[2].knee = JointReading {
            angle: 0.1,
            rate: 0.0,
        };
        let mut newest = Commands::default();
        newest.legs[2].set(LegJoint::Knee, law, &answered.legs[2].knee);
        assert!((newest.legs[2].knee - 1.5).abs() < 1e-12);
        let mut now = answered;
        now.legs[2].knee = JointReading {
            angle: 0.5,
            rate: 1.0,
        };
        assert_eq!(hold_newest(7, &newest, 7, &now), newest, "its own period's");
        // 6·(0.4 − 0.5) − 0.2·1 − 0.3 = −1.1, where the replayed torque would push the other way (1.5).
        let held = hold_newest(6, &newest, 7, &now);
        assert!(
            (held.legs[2].knee - -1.1).abs() < 1e-12,
            "{}",
            held.legs[2].knee
        );
    }
}
