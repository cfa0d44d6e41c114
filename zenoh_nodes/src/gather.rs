//! Period assembly without IO: the stage and recorder nodes file each decoded input under its period (the
//! envelope's `seq`) and ask which period is ready to run. Lock-step runs every period in order; real time runs
//! the newest complete one and gives up the older ones. The rules of which inputs make a period complete live
//! here too, so that they can be tested without a zenoh session.

use std::collections::BTreeMap;

use spinal_controller::{CpgOutput, ReflexFeedback};
use spinal_msgs::{Attitude, Commands, Sensors};
use spinal_plant::PlantSnapshot;

use crate::envelope::Decoder;
use crate::nodes::Mode;

/// In real time, the periods kept waiting for their last input before they count as lost.
pub(crate) const MAX_PENDING: usize = 64;

/// The inputs of the periods still being gathered from several keys, in any arrival order.
#[derive(Debug)]
pub(crate) struct Gather<P> {
    pending: BTreeMap<u64, P>,
    /// The first period not yet taken: inputs of earlier ones come too late.
    next: u64,
    in_order: bool,
}

impl<P: Default> Gather<P> {
    pub(crate) fn new(mode: Mode) -> Self {
        Gather {
            pending: BTreeMap::new(),
            next: 0,
            in_order: mode == Mode::Lockstep,
        }
    }

    /// The first period not yet taken.
    pub(crate) fn next(&self) -> u64 {
        self.next
    }

    /// The slot of period `seq`, unless that period is done.
    pub(crate) fn slot(&mut self, seq: u64) -> Option<&mut P> {
        (seq >= self.next).then(|| self.pending.entry(seq).or_default())
    }

    /// Decodes one input and files it in its period's slot (`field` picks the input's place); what does not
    /// decode is the decoder's to count, a period already done drops it.
    pub(crate) fn fill<T: serde::de::DeserializeOwned>(
        &mut self,
        decoder: &mut Decoder,
        key: &str,
        schema: &str,
        bytes: &[u8],
        field: impl FnOnce(&mut P) -> &mut Option<T>,
    ) {
        if let Some(e) = decoder.decode::<T>(key, schema, bytes)
            && let Some(slot) = self.slot(e.seq)
        {
            *field(slot) = Some(e.data);
        }
    }

    /// Lock-step: the next period in order, once `complete`. Real time: the newest complete period; the older
    /// ones are stale and dropped.
    pub(crate) fn take(&mut self, complete: impl Fn(u64, &P) -> bool) -> Option<(u64, P)> {
        let k = if self.in_order {
            let k = self.next;
            self.pending
                .get(&k)
                .is_some_and(|p| complete(k, p))
                .then_some(k)?
        } else {
            while self.pending.len() > MAX_PENDING {
                self.pending.pop_first();
            }
            *self.pending.iter().rev().find(|(k, p)| complete(**k, p))?.0
        };
        let p = self.pending.remove(&k)?;
        self.pending = self.pending.split_off(&(k + 1));
        self.next = k + 1;
        Some((k, p))
    }
}

/// What the cpg stage of one period needs.
#[derive(Debug, Default)]
pub(crate) struct CpgInputs {
    pub sensors: Option<Sensors>,
    pub attitude: Option<Attitude>,
    /// The reflex's feedback of period k − 1.
    pub feedback: Option<ReflexFeedback>,
}

/// The cpg's rule for the reflex's feedback: period k runs on the feedback of period k − 1. Period 0 has no
/// period before it and takes the reflex layer's initial state, as in process. In real time the feedback is not
/// waited for: a period without its own takes the newest there is, so that a restarted cpg, or one whose
/// feedback is late, goes on.
#[derive(Debug)]
pub(crate) struct CpgFeedback {
    initial: ReflexFeedback,
    latest: ReflexFeedback,
    realtime: bool,
}

impl CpgFeedback {
    pub(crate) fn new(initial: ReflexFeedback, mode: Mode) -> Self {
        CpgFeedback {
            initial,
            latest: initial,
            realtime: mode == Mode::Realtime,
        }
    }

    /// The reflex's feedback of period `seq`, filed for period `seq + 1`.
    pub(crate) fn received(
        &mut self,
        periods: &mut Gather<CpgInputs>,
        seq: u64,
        feedback: ReflexFeedback,
    ) {
        self.latest = feedback;
        if let Some(slot) = periods.slot(seq + 1) {
            slot.feedback = Some(feedback);
        }
    }

    pub(crate) fn complete(&self, k: u64, p: &CpgInputs) -> bool {
        p.sensors.is_some()
            && p.attitude.is_some()
            && (k == 0 || self.realtime || p.feedback.is_some())
    }

    /// The feedback period `p` runs on (taken complete).
    pub(crate) fn for_period(&self, p: &CpgInputs) -> ReflexFeedback {
        p.feedback.unwrap_or(if self.realtime {
            self.latest
        } else {
            self.initial
        })
    }
}

/// What the reflex stage of one period needs.
#[derive(Debug, Default)]
pub(crate) struct ReflexInputs {
    pub sensors: Option<Sensors>,
    pub attitude: Option<Attitude>,
    pub cpg: Option<CpgOutput>,
}

impl ReflexInputs {
    pub(crate) fn complete(&self) -> bool {
        self.sensors.is_some() && self.attitude.is_some() && self.cpg.is_some()
    }
}

/// What the recorder writes of one period: every signal group, and the plant's state after the period.
#[derive(Debug, Default)]
pub(crate) struct RecordInputs {
    pub sensors: Option<Sensors>,
    pub attitude: Option<Attitude>,
    pub cpg: Option<CpgOutput>,
    pub commands: Option<Commands>,
    pub state: Option<PlantSnapshot>,
}

impl RecordInputs {
    /// A period is recorded only whole: a trace with some signal groups missing at some periods would not
    /// compare with an in-process one.
    pub(crate) fn complete(&self) -> bool {
        self.sensors.is_some()
            && self.attitude.is_some()
            && self.cpg.is_some()
            && self.commands.is_some()
            && self.state.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two inputs per period, `a` and `b`.
    #[derive(Debug, Default, PartialEq)]
    struct Two {
        a: Option<u64>,
        b: Option<u64>,
    }

    fn complete(_: u64, p: &Two) -> bool {
        p.a.is_some() && p.b.is_some()
    }

    fn file(g: &mut Gather<Two>, seq: u64, b: bool) {
        if let Some(slot) = g.slot(seq) {
            if b {
                slot.b = Some(seq);
            } else {
                slot.a = Some(seq);
            }
        }
    }

    fn taken(g: &mut Gather<Two>) -> Vec<u64> {
        std::iter::from_fn(|| g.take(complete).map(|(k, _)| k)).collect()
    }

    /// Lock-step: inputs of later periods that arrive first wait; the periods run in order once each is whole.
    #[test]
    fn lockstep_runs_periods_in_order_whatever_the_arrival_order() {
        let mut g = Gather::new(Mode::Lockstep);
        file(&mut g, 1, false);
        file(&mut g, 1, true);
        file(&mut g, 0, true);
        assert_eq!(taken(&mut g), Vec::<u64>::new(), "period 0 is not whole");
        file(&mut g, 0, false);
        assert_eq!(taken(&mut g), [0, 1]);
        assert_eq!(g.next(), 2);
        // A period already run takes no more inputs.
        assert!(g.slot(1).is_none());
    }

    /// Real time: a period with a missing input is passed over for a newer whole one, and its input that comes
    /// later is dropped, not run.
    #[test]
    fn realtime_runs_the_newest_whole_period_and_drops_the_ones_before() {
        let mut g = Gather::new(Mode::Realtime);
        file(&mut g, 3, false);
        file(&mut g, 4, false);
        file(&mut g, 4, true);
        file(&mut g, 5, true);
        assert_eq!(taken(&mut g), [4]);
        file(&mut g, 3, true);
        assert_eq!(taken(&mut g), Vec::<u64>::new(), "period 3 came too late");
        // Period 5's own input, filed before 4 ran, is kept.
        file(&mut g, 5, false);
        assert_eq!(taken(&mut g), [5]);
    }

    /// Real time: at most MAX_PENDING periods wait for their last input; the oldest are given up first.
    #[test]
    fn realtime_keeps_at_most_max_pending_periods_waiting() {
        let mut g = Gather::new(Mode::Realtime);
        let n = MAX_PENDING as u64 + 10;
        for k in 0..n {
            file(&mut g, k, false);
        }
        assert_eq!(taken(&mut g), Vec::<u64>::new());
        assert_eq!(g.pending.len(), MAX_PENDING);
        assert_eq!(g.pending.keys().next(), Some(&10));
        // An input of a period given up opens it again, as the oldest: the next trim gives it up first.
        file(&mut g, 9, true);
        assert_eq!(taken(&mut g), Vec::<u64>::new());
        file(&mut g, 10, true);
        assert_eq!(taken(&mut g), [10]);
    }

    /// The cpg waits for the feedback of k − 1 in lock-step (but at period 0) and runs on the newest in real time.
    #[test]
    fn the_cpg_runs_on_the_feedback_of_the_period_before_or_the_newest() {
        let held = |legs: [bool; 4]| ReflexFeedback {
            corrective_stepping: legs,
        };
        let initial = held([false; 4]);
        let whole = |feedback| CpgInputs {
            sensors: Some(Sensors::default()),
            attitude: Some(Attitude::default()),
            feedback,
        };
        let lockstep = CpgFeedback::new(initial, Mode::Lockstep);
        assert!(lockstep.complete(0, &whole(None)));
        assert_eq!(lockstep.for_period(&whole(None)), initial);
        assert!(!lockstep.complete(1, &whole(None)));

        let mut realtime = CpgFeedback::new(initial, Mode::Realtime);
        let mut g = Gather::new(Mode::Realtime);
        realtime.received(&mut g, 6, held([true, false, false, false]));
        // Filed for period 7, and the newest for any period without its own.
        assert_eq!(
            g.slot(7).unwrap().feedback,
            Some(held([true, false, false, false]))
        );
        assert!(realtime.complete(9, &whole(None)));
        assert_eq!(
            realtime.for_period(&whole(None)),
            held([true, false, false, false])
        );
        assert_eq!(
            realtime.for_period(&whole(Some(held([false, true, false, false])))),
            held([false, true, false, false])
        );
    }

    #[test]
    fn a_period_is_recorded_only_whole() {
        let mut p = RecordInputs {
            sensors: Some(Sensors::default()),
            attitude: Some(Attitude::default()),
            cpg: Some(CpgOutput::default()),
            commands: Some(Commands::default()),
            state: None,
        };
        assert!(!p.complete());
        p.state = Some(snapshot());
        assert!(p.complete());
        p.cpg = None;
        assert!(!p.complete());
    }

    fn snapshot() -> PlantSnapshot {
        let lp = spinal_runner::Scenario::default_scenario().build().unwrap();
        lp.plant.snapshot()
    }
}
