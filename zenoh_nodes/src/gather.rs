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
///
/// `seq` comes from the wire, so it is bounded before it moves anything: a period far beyond the newest one
/// seen is refused (one stray envelope, say from another deployment under the same robot id, would otherwise
/// carry `next` past every real period), unless the next message beyond confirms the jump (a node that was
/// descheduled and reads only its newest samples jumps for real). A key whose periods go far back, below `next`,
/// has a new sender (the plant restarted from period 0): the gathering starts over there, rather than dropping
/// every period until the new run catches up with the old one.
#[derive(Debug)]
pub(crate) struct Gather<P> {
    pending: BTreeMap<u64, P>,
    /// The first period not yet taken: inputs of earlier ones come too late.
    next: u64,
    in_order: bool,
    /// The newest period an input was filed for.
    newest: Option<u64>,
    /// The last period filed per input key: a key's messages come in order (one publisher, reliable), so going
    /// back is a new publisher, not a late message.
    last: BTreeMap<String, u64>,
    /// The jump ahead refused last: a second one near it confirms it.
    jumped: Option<u64>,
}

/// Why an input was not filed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Refused {
    /// Its period was taken or given up already.
    Late,
    /// Its period is more than [`MAX_PENDING`] beyond the newest one seen, and no other input confirms the jump.
    Ahead,
}

impl Refused {
    /// The drop's kind in the node's counts.
    pub(crate) fn kind(self) -> &'static str {
        match self {
            Refused::Late => "late period",
            Refused::Ahead => "future period",
        }
    }
}

impl<P: Default> Gather<P> {
    pub(crate) fn new(mode: Mode) -> Self {
        Gather {
            pending: BTreeMap::new(),
            next: 0,
            in_order: mode == Mode::Lockstep,
            newest: None,
            last: BTreeMap::new(),
            jumped: None,
        }
    }

    /// The first period not yet taken.
    pub(crate) fn next(&self) -> u64 {
        self.next
    }

    /// The slot of period `seq` for an input on `key`, or why it is refused; a key gone far back starts the
    /// gathering over ([`Gather::restart`]) and is filed.
    pub(crate) fn slot(&mut self, key: &str, seq: u64) -> Result<&mut P, Refused> {
        let far = MAX_PENDING as u64;
        let went_back = self
            .last
            .get(key)
            .is_some_and(|&last| seq.saturating_add(far) < last);
        if went_back && seq.saturating_add(far) < self.next {
            self.restart(seq);
        }
        if seq < self.next {
            return Err(Refused::Late);
        }
        if let Some(newest) = self.newest
            && seq > newest.saturating_add(far)
        {
            let confirmed = self.jumped.is_some_and(|j| seq.abs_diff(j) <= far);
            self.jumped = Some(seq);
            if !confirmed {
                return Err(Refused::Ahead);
            }
        }
        self.newest = Some(self.newest.map_or(seq, |n| n.max(seq)));
        self.last.insert(key.to_string(), seq);
        Ok(self.pending.entry(seq).or_default())
    }

    /// Forgets every period gathered: the run goes on from period `seq`.
    fn restart(&mut self, seq: u64) {
        self.pending.clear();
        self.next = seq;
        self.newest = None;
        self.last.clear();
        self.jumped = None;
    }

    /// Decodes one input and files it in its period's slot (`field` picks the input's place); what does not
    /// decode, or is refused, is counted as dropped.
    pub(crate) fn fill<T: serde::de::DeserializeOwned>(
        &mut self,
        decoder: &mut Decoder,
        key: &str,
        schema: &str,
        bytes: &[u8],
        field: impl FnOnce(&mut P) -> &mut Option<T>,
    ) {
        if let Some(e) = decoder.decode::<T>(key, schema, bytes) {
            match self.slot(key, e.seq) {
                Ok(slot) => *field(slot) = Some(e.data),
                Err(refused) => {
                    decoder.count_dropped(key, refused.kind(), &format!(" (period {})", e.seq))
                }
            }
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

    /// The reflex's feedback of period `seq`, filed for period `seq + 1`. Late feedback is no drop: it is still
    /// the newest (real time runs on it); feedback of a refused jump ahead is not.
    pub(crate) fn received(
        &mut self,
        periods: &mut Gather<CpgInputs>,
        decoder: &mut Decoder,
        key: &str,
        seq: u64,
        feedback: ReflexFeedback,
    ) {
        match periods.slot(key, seq.saturating_add(1)) {
            Ok(slot) => slot.feedback = Some(feedback),
            Err(Refused::Late) => {}
            Err(refused @ Refused::Ahead) => {
                decoder.count_dropped(key, refused.kind(), &format!(" (period {seq})"));
                return;
            }
        }
        self.latest = feedback;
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

/// The plant's state after each period, filed as it arrives whether or not its period is recorded: period k's
/// ground truth is the state at t_k, the snapshot of period k − 1, which in real time may belong to a period that
/// was never recorded (an input missing, or skipped by a node catching up).
#[derive(Debug, Default)]
pub(crate) struct Snapshots {
    by_period: BTreeMap<u64, PlantSnapshot>,
}

impl Snapshots {
    /// Files the state after period `seq`. A period far below the newest filed is a new run (the plant
    /// restarted): the old run's states are forgotten. Only the newest [`MAX_PENDING`] + 1 are kept.
    pub(crate) fn file(&mut self, seq: u64, state: PlantSnapshot) {
        if self
            .by_period
            .last_key_value()
            .is_some_and(|(&newest, _)| seq.saturating_add(MAX_PENDING as u64) < newest)
        {
            self.by_period.clear();
        }
        self.by_period.insert(seq, state);
        while self.by_period.len() > MAX_PENDING + 1 {
            self.by_period.pop_first();
        }
    }

    /// Whether period `k`'s ground truth is known: the state before it (period 0 starts from the initial one).
    pub(crate) fn ready(&self, k: u64) -> bool {
        k == 0 || self.by_period.contains_key(&(k - 1))
    }

    /// The state at t_k, after period k − 1; `None` for period 0 (the initial state).
    pub(crate) fn before(&self, k: u64) -> Option<&PlantSnapshot> {
        k.checked_sub(1).and_then(|j| self.by_period.get(&j))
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
        if let Ok(slot) = g.slot(if b { "b" } else { "a" }, seq) {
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
        assert_eq!(g.slot("a", 1).err(), Some(Refused::Late));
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

    /// One envelope claiming a far future period is refused and counted, and the real periods go on; a jump
    /// that the next input confirms (a node that slept and reads only its newest samples) is followed.
    #[test]
    fn a_jump_ahead_is_refused_unless_the_next_input_confirms_it() {
        for mode in [Mode::Lockstep, Mode::Realtime] {
            let mut g = Gather::new(mode);
            let mut d = Decoder::new("test", "r1");
            let fill = |g: &mut Gather<Two>, d: &mut Decoder, key: &str, seq: u64| {
                let bytes = crate::Envelope::new("x", "r1", seq, seq).encode();
                g.fill(d, key, "x", &bytes, |p| {
                    if key == "a" { &mut p.a } else { &mut p.b }
                });
            };
            fill(&mut g, &mut d, "a", 0);
            fill(&mut g, &mut d, "b", 0);
            assert_eq!(taken(&mut g), [0]);
            fill(&mut g, &mut d, "a", 1_000_000);
            fill(&mut g, &mut d, "a", 1);
            fill(&mut g, &mut d, "b", 1);
            assert_eq!(taken(&mut g), [1], "{mode:?}");
            assert_eq!(d.dropped.get("a: future period"), Some(&1), "{mode:?}");
            if mode == Mode::Realtime {
                fill(&mut g, &mut d, "a", 5_000);
                fill(&mut g, &mut d, "b", 5_000);
                fill(&mut g, &mut d, "a", 5_001);
                fill(&mut g, &mut d, "b", 5_001);
                assert_eq!(taken(&mut g), [5_001]);
                assert_eq!(d.dropped.get("a: future period"), Some(&2));
            }
        }
    }

    /// A key whose periods go back far below the next period has a new sender (the plant restarted from 0): the
    /// periods are gathered anew from there, not dropped until the new run passes the old one. A key merely
    /// behind the others (the cpg's feedback in real time) starts nothing over.
    #[test]
    fn a_restart_from_zero_gathers_anew() {
        for mode in [Mode::Lockstep, Mode::Realtime] {
            let mut g = Gather::new(mode);
            for k in 0..200 {
                file(&mut g, k, false);
                file(&mut g, k, true);
            }
            assert_eq!(taken(&mut g).last(), Some(&199), "{mode:?}");
            file(&mut g, 0, false);
            file(&mut g, 0, true);
            assert_eq!(taken(&mut g), [0], "{mode:?}");
            file(&mut g, 1, true);
            file(&mut g, 1, false);
            assert_eq!(taken(&mut g), [1], "{mode:?}");
            assert_eq!(g.next(), 2);
        }
        // Key c only lags behind the others (its 90, then its 100): late, no restart.
        let mut g = Gather::new(Mode::Realtime);
        for k in 0..200 {
            file(&mut g, k, false);
        }
        g.slot("c", 90).unwrap();
        file(&mut g, 199, true);
        assert_eq!(taken(&mut g), [199]);
        assert_eq!(g.slot("c", 100).err(), Some(Refused::Late));
        assert_eq!(g.next(), 200);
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
        let mut d = Decoder::new("cpg", "r1");
        realtime.received(
            &mut g,
            &mut d,
            "feedback",
            6,
            held([true, false, false, false]),
        );
        // Filed for period 7, and the newest for any period without its own.
        assert_eq!(
            g.slot("sensors", 7).unwrap().feedback,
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

    /// Period k is recorded only with the state of k − 1 at hand, which may be of a period never recorded; a
    /// restart of the plant forgets the old run's states.
    #[test]
    fn the_truth_of_a_period_is_the_state_of_the_one_before() {
        let mut s = Snapshots::default();
        let a = snapshot();
        assert!(s.ready(0));
        assert_eq!(s.before(0), None);
        assert!(!s.ready(8));
        s.file(7, a.clone());
        assert!(s.ready(8));
        assert_eq!(s.before(8), Some(&a));
        assert!(!s.ready(7));
        for k in 8..8 + MAX_PENDING as u64 + 5 {
            s.file(k, a.clone());
        }
        assert!(!s.ready(8), "the oldest are trimmed");
        s.file(0, a.clone());
        assert!(s.ready(1));
        assert!(!s.ready(100), "a restart forgets the old run");
    }

    fn snapshot() -> PlantSnapshot {
        let lp = spinal_runner::Scenario::default_scenario().build().unwrap();
        lp.plant.snapshot()
    }
}
