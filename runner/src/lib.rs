//! # spinal-runner
//!
//! The in-process closed loop. [`ClosedLoop::step`] is **the one schedule** of DESIGN.md §3, written down once:
//! every other deployment (FMU pair under a master, Zenoh lock-step) must reproduce its order.
//!
//! - [`Scenario`]: the scenario file — robot, preset, `[controller]` overrides, terrain, plant, `seed`, `[[event]]`s;
//!   [`Scenario::set`] changes one value by dotted key (`spinal run --set`, `spinal sweep --vary`).
//! - [`overrides`]: the one home of `key = value` changes of serde parameter trees, validated after.
//! - [`schedule`]: the upper level's timed events, applied by [`ClosedLoop::step`] at communication points.
//! - [`operator`]: the person steering the robot's turn command along its course, as seed 001's outdoor walk was.
//! - [`metrics`]: every locomotion figure (DESIGN.md §7); [`run`] summarizes a run with them.
//! - [`criteria`]: expected outcomes written as criteria on those figures (`distance > 1.0`).
//! - [`experiments`]: the paper experiments E1–E22, each run with and without its mechanism, as table rows.
//! - [`plot`]: gait diagram, time series, Hildebrand diagram, success map, as SVG and PNG with a built-in font.
//! - [`sweep`]: a scenario over a grid of values, in parallel, with CSV and JSON outcomes.
//! - [`record`]: the MCAP trace of a run.

pub mod criteria;
pub mod experiments;
pub mod metrics;
pub mod operator;
/// Parameters changed by dotted key: the controller's one home of `key = value` overrides, which scenarios use too.
pub use spinal_controller::overrides;
pub mod plot;
pub mod record;
mod scenario;
pub mod schedule;
pub mod sweep;

pub use operator::Operator;
pub use overrides::Override;
pub use record::RunRecorder;
pub use scenario::{DEFAULT_SCENARIO, Scenario};
pub use schedule::Schedule;

use spinal_controller::Controller;
use spinal_msgs::{Attitude, Commands, CpgState, Sensors};
use spinal_plant::{GroundTruth, Plant, PlantError};

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Scenario(#[from] spinal_plant::ScenarioError),
    #[error("{0}")]
    Setup(String),
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// A scheduled event could not be applied.
    #[error("{0}")]
    Event(String),
}

/// What one control period produced, for traces and metrics.
#[derive(Clone, Debug)]
pub struct Period {
    pub sensors: Sensors,
    /// The controller's attitude estimate and CPG state of this period.
    pub attitude: Attitude,
    pub cpg: CpgState,
    /// The controller's `Commands_k` (in a late period the plant held older ones: `schedule::LateCommands`).
    pub commands: Commands,
    pub truth: GroundTruth,
}

/// Controller and plant, stepped together.
pub struct ClosedLoop {
    pub plant: Plant,
    pub controller: Controller,
    /// Control period h, s.
    pub period: f64,
    /// The scenario's timed events (empty for none).
    pub schedule: Schedule,
    /// The scenario's `late_commands`: the periods whose commands miss their deadline (none by default).
    pub late: Option<schedule::CommandDelay>,
    /// The scenario's operator, who steers the turn command to keep the trunk on its course (none by default).
    pub operator: Option<Operator>,
}

impl ClosedLoop {
    /// One communication point t_k → t_k + h:
    /// 0. the upper level: the scheduled events due at t_k take effect (upper-level inputs, switched parameters,
    ///    a load, a push), and the operator, if the scenario has one, sets the turn command from the trunk's
    ///    pose at t_k, before the controller reads t_k;
    /// 1. the plant outputs `Sensors_k` (ground truth at t_k beside it, for the trace);
    /// 2. the controller computes `Attitude_k`, advances its CPG over [t_k, t_k + h] and emits `Commands_k`
    ///    (its internal order: vestibular → cpg → reflex, `Controller::step`);
    /// 3. the plant holds `Commands_k` over [t_k, t_k + h], integrating with its own internal step (or, in a period
    ///    the scenario's `late_commands` makes late, the older commands the real-time plant would still hold,
    ///    their servo laws evaluated on `Sensors_k`).
    pub fn step(&mut self) -> Result<Period, RunError> {
        // The plant's time is k h computed from counts, so rounding recovers k exactly.
        let k = (self.plant.time() / self.period).round() as u64;
        self.schedule
            .apply_due(k, self.period, &mut self.plant, &mut self.controller)
            .map_err(RunError::Event)?;
        let truth = self.plant.ground_truth();
        if let Some(operator) = &self.operator {
            let mut upper = self.controller.upper_level();
            upper.turn = operator.turn(metrics::yaw_of(truth.orientation), truth.position[1]);
            self.controller.set_upper_level(upper);
        }
        let sensors = self.plant.sensors();
        let commands = self.controller.step(&sensors, self.period);
        let (attitude, cpg) = (*self.controller.attitude(), *self.controller.cpg_state());
        let held = match &mut self.late {
            Some(late) => late.held(k, &commands, &sensors),
            None => commands,
        };
        self.plant.hold_commands(&held).map_err(PlantError::from)?;
        self.plant.advance(self.period)?;
        Ok(Period {
            sensors,
            attitude,
            cpg,
            commands,
            truth,
        })
    }
}

/// A summary of a finished run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Summary {
    pub scenario: String,
    pub robot: String,
    pub preset: String,
    /// Simulated time reached, s.
    pub duration: f64,
    #[serde(flatten)]
    pub metrics: metrics::RunMetrics,
    /// Each leg's stances, for the gait diagram.
    #[serde(skip)]
    pub stances: [Vec<metrics::Stance>; 4],
    /// Why the run stopped before its duration, if it did.
    pub stopped: Option<String>,
}

/// Runs a scenario to its end (or its first error) and summarizes it; `observe` sees every period, with the
/// plant as it is after the period (at t_k + h).
pub fn run(scenario: &Scenario, observe: impl FnMut(Period, &Plant)) -> Result<Summary, RunError> {
    run_built(scenario, scenario.build()?, observe)
}

/// [`run`] of a closed loop already built from `scenario` (`scenario.build()`), for a caller that needed the
/// plant or the controller before the run (say, to open a trace) and should not build the scenario twice.
pub fn run_built(
    scenario: &Scenario,
    mut lp: ClosedLoop,
    mut observe: impl FnMut(Period, &Plant),
) -> Result<Summary, RunError> {
    let steps = scenario.periods();
    let mut metrics = metrics::MetricsAccumulator::new(&lp.plant, scenario.control_period);
    let mut stopped = None;
    for _ in 0..steps {
        match lp.step() {
            Ok(p) => {
                metrics.add(&p);
                observe(p, &lp.plant);
            }
            Err(e) => {
                stopped = Some(e.to_string());
                break;
            }
        }
    }
    Ok(Summary {
        scenario: scenario.name.clone(),
        robot: scenario.robot.clone(),
        preset: scenario.preset.clone(),
        duration: lp.plant.time(),
        metrics: metrics.finish(),
        stances: metrics.stances(),
        stopped,
    })
}
