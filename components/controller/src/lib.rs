//! The neural controller behind one `step(&Sensors, dt) -> Commands` (DESIGN.md §3).
//!
//! ```
//! use spinal_controller::Controller;
//! let mut c = Controller::from_preset("tekken-walk").unwrap();
//! let commands = c.step(&spinal_msgs::Sensors::default(), 0.001);
//! assert_eq!(commands.time, 0.0);
//! ```
//!
//! The schedule at communication point t_k, written here once ([`Controller::step`]):
//! 0. the hip pitch angles of `Sensors_k` are expressed in the papers' θ (one offset per robot,
//!    `ReflexParams::geometry.hip_offset`), for every later step;
//! 1. vestibular: `Attitude_k` from `Sensors_k`;
//! 2. cerebellum: compares the CPG stance (at t_k) with the foot contacts of `Sensors_k`;
//! 3. cpg: the responses build each leg's drive from `Sensors_k`, `Attitude_k`, the upper-level inputs and the
//!    corrective stepping reflex of the previous period; the wide stability margin is estimated from the joint
//!    angles of `Sensors_k` and `Attitude_k` (for τ = 0.12·WSM); the network advances over [t_k, t_k + h];
//! 4. reflex: `Commands_k` from `Sensors_k`, `Attitude_k` and the CPG state at t_k + h: each joint's servo law
//!    (`spinal_msgs::ServoLaw`, the hip's target back in the encoder's frame) and its torque on `Sensors_k`.
//!
//! For the phase-oscillator preset, step 3 advances the phases with the loads of `Sensors_k` and step 4 is the
//! foot-target PD.
//!
//! Each step is a stage ([`Controller::vestibular_stage`], [`Controller::cpg_stage`] with the cerebellum,
//! [`Controller::reflex_stage`]) that updates only its own part of the state, so the stages can run in separate
//! processes, each with a controller of its own. Their data flow: vestibular → `Attitude_k` → cpg, reflex;
//! cpg → [`CpgOutput`] → reflex; and one link back, reflex → [`ReflexFeedback`] → the cpg of period k + 1 (the
//! corrective stepping response reads the corrective stepping reflex of the period before).

pub mod overrides;
pub mod params;
pub mod presets;

use serde::{Deserialize, Serialize};
use spinal_cpg::{CerebellumState, MatsuokaNetwork, WsmTauState};
use spinal_msgs::{Attitude, Commands, CpgState, Leg, Reflex, Sensors, UpperLevel};
use spinal_phase::PhaseOscillators;
use spinal_reflex::ReflexLayer;
use spinal_vestibular::Vestibular;

pub use params::{ControllerParams, CpgParams, MECHANISMS, TURN_LIMIT, UpperLevelParams};
pub use presets::{DEFAULT_PRESET, PRESETS, preset};
pub use spinal_params::KeyError;
/// The phase oscillators' parameters, the type of [`ControllerParams::phase`].
pub use spinal_phase::PhaseParams;

/// Version of [`ControllerState`]'s layout, for adapters that store it.
pub const STATE_VERSION: u32 = 2;

/// Why a parameter change that would swap a Matsuoka controller for a phase-oscillator one (or back) is refused.
const KIND_CHANGE: &str = "the kind of controller (Matsuoka network or phase oscillators) cannot change mid-run: its state is of that kind";

/// Everything the controller remembers between steps, serializable by value: restoring it resumes a run
/// bit-identically.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    pub version: u32,
    pub upper: UpperLevel,
    /// The controller's own wide stability margin at the last cpg stage, in body widths (seed 001 §2.2), from
    /// its joint angles, the vestibular attitude and the body schema (`reflex.body_schema`); `None` without a
    /// schema.
    pub wsm: Option<f64>,
    /// The margin that sets τ = 0.12·WSM, `wsm` through the response's filter.
    pub wsm_tau: WsmTauState,
    pub vestibular: Vestibular,
    pub network: Option<MatsuokaNetwork>,
    pub cerebellum: CerebellumState,
    pub reflex: ReflexLayer,
    pub phase: Option<PhaseOscillators>,
    pub attitude: Attitude,
    pub cpg: CpgState,
}

/// What the reflex layer hands the CPG of the next period: the one signal that runs against the schedule's
/// vestibular → cpg → reflex flow (the corrective stepping response reads the corrective stepping reflex).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReflexFeedback {
    /// Per leg, the corrective stepping reflex holds the leg.
    pub corrective_stepping: [bool; 4],
}

/// The cpg stage's output: the CPG at t_k + h and, for the reflex stage's events, the legs whose extensor the
/// corrective stepping response raised this period.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CpgOutput {
    pub cpg: CpgState,
    pub corrective_stepping_response: [bool; 4],
}

pub struct Controller {
    params: ControllerParams,
    state: ControllerState,
}

impl Controller {
    pub fn new(params: ControllerParams) -> Result<Self, KeyError> {
        params.validate()?;
        let state = Self::initial_state(&params);
        Ok(Self { params, state })
    }

    pub fn from_preset(name: &str) -> Result<Self, KeyError> {
        Self::new(preset(name)?)
    }

    pub fn from_toml(text: &str) -> Result<Self, KeyError> {
        Self::new(ControllerParams::from_toml(text)?)
    }

    fn initial_state(p: &ControllerParams) -> ControllerState {
        let network = p.cpg.as_ref().map(|c| MatsuokaNetwork::new(c.initial));
        let phase = p.phase.as_ref().map(PhaseOscillators::new);
        let cpg = match (&network, &phase) {
            (Some(n), _) => n.state(),
            (None, Some(ph)) => ph.state(),
            _ => CpgState::default(),
        };
        ControllerState {
            version: STATE_VERSION,
            upper: p.upper.into(),
            wsm: None,
            wsm_tau: WsmTauState::default(),
            vestibular: Vestibular::default(),
            network,
            cerebellum: CerebellumState::default(),
            reflex: ReflexLayer::default(),
            phase,
            attitude: Attitude::default(),
            cpg,
        }
    }

    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// Sets one parameter by its dotted key, mid-run if need be ([`ControllerParams::set`]); the state is kept.
    pub fn set_param(&mut self, key: &str, value: &str) -> Result<(), KeyError> {
        let mut params = self.params.clone();
        params.set(key, value)?;
        if !self.same_kind(&params) {
            return Err(KeyError::new(key, KIND_CHANGE));
        }
        self.params = params;
        Ok(())
    }

    /// Switches a reflex or response (a name of [`MECHANISMS`]) on or off, mid-run if need be.
    pub fn set_enabled(&mut self, name: &str, on: bool) -> Result<(), KeyError> {
        self.params.set_enabled(name, on)
    }

    /// Replaces the parameters mid-run, keeping the state (a gain switched during an experiment). The new set is
    /// validated and must be of the same kind (Matsuoka or phase oscillators), since the state is. `upper` and
    /// `cpg.initial` only set the start: they have no effect here.
    pub fn set_params(&mut self, params: ControllerParams) -> Result<(), KeyError> {
        params.validate()?;
        if !self.same_kind(&params) {
            return Err(KeyError::new("cpg", KIND_CHANGE));
        }
        self.params = params;
        Ok(())
    }

    /// Whether `params` are of this controller's kind (Matsuoka network or phase oscillators), which its state is.
    fn same_kind(&self, params: &ControllerParams) -> bool {
        params.cpg.is_some() == self.params.cpg.is_some()
            && params.phase.is_some() == self.params.phase.is_some()
    }

    pub fn set_upper_level(&mut self, upper: UpperLevel) {
        self.state.upper = upper;
    }

    pub fn upper_level(&self) -> UpperLevel {
        self.state.upper
    }

    /// The wide stability margin the controller estimated at the last cpg stage (τ = 0.12·WSM, seed 001 eq. 3),
    /// if its parameters have a body schema.
    pub fn wsm(&self) -> Option<f64> {
        self.state.wsm
    }

    pub fn attitude(&self) -> &Attitude {
        &self.state.attitude
    }

    pub fn cpg_state(&self) -> &CpgState {
        &self.state.cpg
    }

    pub fn state(&self) -> &ControllerState {
        &self.state
    }

    pub fn restore(&mut self, state: ControllerState) -> Result<(), KeyError> {
        if state.version != STATE_VERSION {
            return Err(KeyError::new(
                "version",
                format!("state version {} is not {STATE_VERSION}", state.version),
            ));
        }
        if state.network.is_some() != self.params.cpg.is_some()
            || state.phase.is_some() != self.params.phase.is_some()
        {
            return Err(KeyError::new(
                "state",
                "the state belongs to a different kind of preset",
            ));
        }
        self.state = state;
        Ok(())
    }

    /// Back to the initial state (same parameters).
    pub fn reset(&mut self) {
        self.state = Self::initial_state(&self.params);
    }

    /// One control period: `Sensors_k` in, `Commands_k` out, held by the plant over [t_k, t_k + dt]. The
    /// composition of the stages, in the schedule's order; a distributed deployment runs the same stages in
    /// separate processes and moves their outputs between them.
    pub fn step(&mut self, sensors: &Sensors, dt: f64) -> Commands {
        let attitude = self.vestibular_stage(sensors, dt);
        let feedback = self.reflex_feedback();
        let cpg = self.cpg_stage(sensors, &attitude, &feedback, dt);
        self.reflex_stage(sensors, &attitude, &cpg, dt)
    }

    /// Stage 1, vestibular: `Attitude_k` from `Sensors_k`. Updates only the vestibular state.
    pub fn vestibular_stage(&mut self, sensors: &Sensors, dt: f64) -> Attitude {
        let st = &mut self.state;
        st.attitude = st.vestibular.step(&self.params.vestibular, sensors, dt);
        st.attitude
    }

    /// What the reflex layer has kept from the previous period for the CPG: read before [`Self::reflex_stage`]
    /// of this period runs.
    pub fn reflex_feedback(&self) -> ReflexFeedback {
        ReflexFeedback {
            corrective_stepping: Leg::ALL
                .map(|leg| self.state.reflex.corrective_stepping_active(leg)),
        }
    }

    /// Stages 2–3, cerebellum and cpg: the responses build each leg's drive and the network (or the phase
    /// oscillators) advances over [t_k, t_k + dt]. Updates only the cpg-side state (network or phases,
    /// cerebellum, the CPG output).
    pub fn cpg_stage(
        &mut self,
        sensors: &Sensors,
        attitude: &Attitude,
        feedback: &ReflexFeedback,
        dt: f64,
    ) -> CpgOutput {
        let p = &self.params;
        let st = &mut self.state;
        if let (Some(cpg), Some(reflex), Some(net)) = (&p.cpg, &p.reflex, &mut st.network) {
            // The one mapping from the encoders to the papers' hip angle θ (spinal-reflex `kinematics`): from
            // here on every hip angle is the papers'.
            let paper = reflex.geometry.paper_frame(sensors);
            let sensors = &paper;
            let stance = std::array::from_fn(|i| net.legs[i].y() <= 0.0);
            let contact = std::array::from_fn(|i| sensors.legs[i].foot_contact);
            st.cerebellum
                .observe(&cpg.responses.cerebellar_tau, sensors.time, stance, contact);
            let drive = Leg::ALL.map(|leg| {
                cpg.responses.drive(
                    leg,
                    st.upper.u0,
                    sensors.leg(leg).hip_pitch.angle,
                    attitude,
                    feedback.corrective_stepping[leg.index()],
                )
            });
            // The margin is the cpg stage's own reading of its inputs, so every deployment of the stages gets it
            // with no signal of its own.
            st.wsm = reflex
                .body_schema
                .map(|b| b.wide_stability_margin(&reflex.geometry, sensors, attitude));
            let margin = st
                .wsm_tau
                .update(&cpg.responses.wsm_tau, cpg.oscillator.tau, st.wsm, dt);
            let tc = cpg
                .responses
                .time_constants(&cpg.oscillator, margin, st.cerebellum.factor);
            net.time = sensors.time;
            net.advance(&cpg.oscillator, tc, &cpg.weights, &drive, dt);
            st.cpg = net.state();
            let raised = cpg.responses.corrective_stepping_response.enabled;
            CpgOutput {
                cpg: st.cpg,
                corrective_stepping_response: drive.map(|d| raised && d.u0_e != st.upper.u0),
            }
        } else if let (Some(pp), Some(ph)) = (&p.phase, &mut st.phase) {
            ph.time = sensors.time;
            ph.advance(pp, spinal_phase::loads(sensors), st.upper.speed, dt);
            st.cpg = ph.state();
            CpgOutput {
                cpg: st.cpg,
                corrective_stepping_response: [false; 4],
            }
        } else {
            unreachable!("validated: a cpg or a phase layer")
        }
    }

    /// Stage 4, reflex: `Commands_k` from `Sensors_k`, `Attitude_k` and the CPG at t_k + dt. Updates only the
    /// reflex state. For the phase-oscillator preset, the foot-target PD on the phases of `cpg`.
    pub fn reflex_stage(
        &mut self,
        sensors: &Sensors,
        attitude: &Attitude,
        cpg: &CpgOutput,
        dt: f64,
    ) -> Commands {
        let p = &self.params;
        let st = &mut self.state;
        if let (Some(_), Some(reflex)) = (&p.cpg, &p.reflex) {
            let paper = reflex.geometry.paper_frame(sensors);
            let commands = st
                .reflex
                .step(reflex, &paper, attitude, &cpg.cpg, &st.upper, dt);
            // The laws leave in the encoder's frame, the torques as the layer computed them.
            let mut commands = reflex.geometry.encoder_frame(&commands);
            for leg in Leg::ALL {
                if cpg.corrective_stepping_response[leg.index()] {
                    commands.events.legs[leg.index()].insert(Reflex::CorrectiveSteppingResponse);
                }
            }
            commands
        } else if let Some(pp) = &p.phase {
            // The PD reads nothing of the oscillators but their phases, which `cpg` carries.
            let ph = PhaseOscillators {
                time: cpg.cpg.time,
                phase: cpg.cpg.phase,
            };
            ph.commands(pp, sensors)
        } else {
            unreachable!("validated: a cpg or a phase layer")
        }
    }

    /// Advances the CPG alone with Feed = 0 and the current u0 (no plant), for `spinal cpg`; returns every
    /// neuron's state. The phase oscillators run unloaded.
    pub fn step_open_loop(&mut self, dt: f64) -> CpgState {
        let st = &mut self.state;
        if let (Some(cpg), Some(net)) = (&self.params.cpg, &mut st.network) {
            let drive = [spinal_cpg::LegDrive::tonic(st.upper.u0); 4];
            net.advance(
                &cpg.oscillator,
                cpg.oscillator.time_constants(),
                &cpg.weights,
                &drive,
                dt,
            );
            st.cpg = net.state();
        } else if let (Some(pp), Some(ph)) = (&self.params.phase, &mut st.phase) {
            ph.advance(pp, [0.0; 4], st.upper.speed, dt);
            st.cpg = ph.state();
        }
        st.cpg
    }
}
