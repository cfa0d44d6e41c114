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
//!    corrective stepping reflex of the previous period; the network advances over [t_k, t_k + h];
//! 4. reflex: `Commands_k` from `Sensors_k`, `Attitude_k` and the CPG state at t_k + h.
//!
//! For the phase-oscillator preset, step 3 advances the phases with the loads of `Sensors_k` and step 4 is the
//! foot-target PD.

pub mod params;
pub mod presets;

use serde::{Deserialize, Serialize};
use spinal_cpg::{CerebellumState, MatsuokaNetwork};
use spinal_msgs::{Attitude, Commands, CpgState, Leg, Reflex, Sensors, UpperLevel};
use spinal_params::ParamError;
use spinal_phase::PhaseOscillators;
use spinal_reflex::ReflexLayer;
use spinal_vestibular::Vestibular;

pub use params::{ControllerParams, CpgParams, MECHANISMS, UpperLevelParams};
pub use presets::{PRESETS, preset};

/// Version of [`ControllerState`]'s layout, for adapters that store it.
pub const STATE_VERSION: u32 = 1;

/// Everything the controller remembers between steps, serializable by value: restoring it resumes a run
/// bit-identically.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    pub version: u32,
    pub upper: UpperLevel,
    /// Wide stability margin (normalized by body width) given by the caller, if any.
    pub wsm: Option<f64>,
    pub vestibular: Vestibular,
    pub network: Option<MatsuokaNetwork>,
    pub cerebellum: CerebellumState,
    pub reflex: ReflexLayer,
    pub phase: Option<PhaseOscillators>,
    pub attitude: Attitude,
    pub cpg: CpgState,
}

pub struct Controller {
    params: ControllerParams,
    state: ControllerState,
}

impl Controller {
    pub fn new(params: ControllerParams) -> Result<Self, ParamError> {
        params.validate()?;
        let state = Self::initial_state(&params);
        Ok(Self { params, state })
    }

    pub fn from_preset(name: &str) -> Result<Self, ParamError> {
        Self::new(preset(name)?)
    }

    pub fn from_toml(text: &str) -> Result<Self, ParamError> {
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

    /// Switches a reflex or response (a name of [`MECHANISMS`]) on or off, mid-run if need be.
    pub fn set_enabled(&mut self, name: &str, on: bool) -> Result<(), ParamError> {
        self.params.set_enabled(name, on)
    }

    /// Replaces the parameters mid-run, keeping the state (a gain switched during an experiment). The new set is
    /// validated and must be of the same kind (Matsuoka or phase oscillators), since the state is. `upper` and
    /// `cpg.initial` only set the start: they have no effect here.
    pub fn set_params(&mut self, params: ControllerParams) -> Result<(), ParamError> {
        params.validate()?;
        if params.cpg.is_some() != self.params.cpg.is_some() {
            return Err(ParamError::new(
                "cpg",
                "the new parameters are of a different kind of preset than the running controller",
            ));
        }
        self.params = params;
        Ok(())
    }

    pub fn set_upper_level(&mut self, upper: UpperLevel) {
        self.state.upper = upper;
    }

    pub fn upper_level(&self) -> UpperLevel {
        self.state.upper
    }

    /// The wide stability margin for τ = 0.12·WSM (seed 001 eq. 3), computed by the caller from the plant.
    pub fn set_wsm(&mut self, wsm: Option<f64>) {
        self.state.wsm = wsm;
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

    pub fn restore(&mut self, state: ControllerState) -> Result<(), ParamError> {
        if state.version != STATE_VERSION {
            return Err(ParamError::new(
                "version",
                format!("state version {} is not {STATE_VERSION}", state.version),
            ));
        }
        if state.network.is_some() != self.params.cpg.is_some()
            || state.phase.is_some() != self.params.phase.is_some()
        {
            return Err(ParamError::new(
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

    /// One control period: `Sensors_k` in, `Commands_k` out, held by the plant over [t_k, t_k + dt].
    pub fn step(&mut self, sensors: &Sensors, dt: f64) -> Commands {
        let p = &self.params;
        let st = &mut self.state;
        // 1. vestibular
        st.attitude = st.vestibular.step(&p.vestibular, sensors, dt);
        let attitude = st.attitude;
        if let (Some(cpg), Some(reflex), Some(net)) = (&p.cpg, &p.reflex, &mut st.network) {
            // The one mapping from the encoders to the papers' hip angle θ (spinal-reflex `kinematics`): from
            // here on every hip angle is the papers'.
            let paper = reflex.geometry.paper_frame(sensors);
            let sensors = &paper;
            // 2. cerebellum
            let stance = std::array::from_fn(|i| net.legs[i].y() <= 0.0);
            let contact = std::array::from_fn(|i| sensors.legs[i].foot_contact);
            st.cerebellum
                .observe(&cpg.responses.cerebellar_tau, sensors.time, stance, contact);
            // 3. cpg
            let drive = Leg::ALL.map(|leg| {
                cpg.responses.drive(
                    leg,
                    st.upper.u0,
                    sensors.leg(leg).hip_pitch.angle,
                    &attitude,
                    st.reflex.corrective_stepping_active(leg),
                )
            });
            let tc = cpg
                .responses
                .time_constants(&cpg.oscillator, st.wsm, st.cerebellum.factor);
            net.time = sensors.time;
            net.advance(&cpg.oscillator, tc, &cpg.weights, &drive, dt);
            st.cpg = net.state();
            // 4. reflex
            let mut commands = st
                .reflex
                .step(reflex, sensors, &attitude, &st.cpg, &st.upper, dt);
            if cpg.responses.corrective_stepping_response.enabled {
                for leg in Leg::ALL {
                    if drive[leg.index()].u0_e != st.upper.u0 {
                        commands.events.legs[leg.index()]
                            .insert(Reflex::CorrectiveSteppingResponse);
                    }
                }
            }
            commands
        } else if let (Some(pp), Some(ph)) = (&p.phase, &mut st.phase) {
            ph.time = sensors.time;
            ph.advance(pp, spinal_phase::loads(sensors), st.upper.speed, dt);
            st.cpg = ph.state();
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
