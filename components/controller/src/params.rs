//! The controller's parameter file: one TOML document per preset, every table `deny_unknown_fields`, every value
//! range-checked with its dotted key.

use serde::{Deserialize, Serialize};

use crate::overrides;
use spinal_cpg::{NeuronState, OscillatorParams, ResponseParams, Weights};
use spinal_msgs::UpperLevel;
use spinal_params::{Key, KeyError};
use spinal_phase::PhaseParams;
use spinal_reflex::ReflexParams;
use spinal_vestibular::VestibularParams;

/// The Matsuoka CPG layer of a preset.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CpgParams {
    pub oscillator: OscillatorParams,
    /// w[i][j] from leg j into leg i, legs LF, LH, RF, RH.
    pub weights: Weights,
    /// Initial inner states per leg.
    pub initial: [NeuronState; 4],
    pub responses: ResponseParams,
}

/// The largest turn command (hip yaw offset), rad either way: the range every `[upper]` and every command given
/// while running is checked against ([`ControllerParams::check_upper_level`]).
pub const TURN_LIMIT: f64 = 1.6;

/// Upper-level inputs at the start of a run (DESIGN.md §3); `Controller::set_upper_level` changes them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UpperLevelParams {
    pub u0: f64,
    /// θ_stance (rad), G5 (N m/rad) or the ω factor, by the preset's speed command.
    pub speed: f64,
    pub turn: f64,
}

impl From<UpperLevelParams> for UpperLevel {
    fn from(u: UpperLevelParams) -> Self {
        UpperLevel {
            u0: u.u0,
            speed: u.speed,
            turn: u.turn,
        }
    }
}

/// All parameters of one controller. Exactly one of `cpg` (Matsuoka) and `phase` (Owaki) is given; `reflex`
/// goes with `cpg`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    /// The preset this table was made from (informational).
    pub preset: String,
    pub upper: UpperLevelParams,
    pub vestibular: VestibularParams,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpg: Option<CpgParams>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reflex: Option<ReflexParams>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<PhaseParams>,
}

/// The names by which reflexes and responses are switched (`Controller::set_enabled`), each with the TOML key of
/// its `enabled` flag.
pub const MECHANISMS: &[(&str, &str)] = &[
    (
        "tonic_stretch_response",
        "cpg.responses.tonic_stretch.enabled",
    ),
    (
        "vestibulospinal_correction",
        "cpg.responses.vestibulospinal_correction.enabled",
    ),
    (
        "tonic_labyrinthine_roll",
        "cpg.responses.tonic_labyrinthine_roll.enabled",
    ),
    (
        "tonic_labyrinthine_pitch",
        "cpg.responses.tonic_labyrinthine_pitch.enabled",
    ),
    (
        "corrective_stepping_response",
        "cpg.responses.corrective_stepping_response.enabled",
    ),
    ("wsm_tau", "cpg.responses.wsm_tau.enabled"),
    ("cerebellar_tau", "cpg.responses.cerebellar_tau.enabled"),
    (
        "vestibulospinal_coordination",
        "vestibular.coordination.enabled",
    ),
    ("stretch_reflex", "reflex.stretch_reflex.enabled"),
    ("flexor_reflex", "reflex.flexor_reflex.enabled"),
    ("crossed_extension", "reflex.crossed_extension.enabled"),
    (
        "stumble_flexor_reflex",
        "reflex.stumble_flexor_reflex.enabled",
    ),
    ("muscle_stiffness", "reflex.muscle_stiffness.enabled"),
    (
        "vestibulospinal_reflex",
        "reflex.vestibulospinal_reflex.enabled",
    ),
    ("sideways_stepping", "reflex.sideways_stepping.enabled"),
    ("corrective_stepping", "reflex.corrective_stepping.enabled"),
    ("crossed_flexor", "reflex.crossed_flexor.enabled"),
    ("stepping_reflex", "reflex.stepping_reflex.enabled"),
    ("load_feedback", "phase.load_feedback"),
];

impl ControllerParams {
    pub fn validate(&self) -> Result<(), KeyError> {
        let root = Key::root("");
        self.check_upper_level(&self.upper.into())?;
        self.vestibular.validate(&root.child("vestibular"))?;
        root.require(
            "cpg",
            self.cpg.is_some() != self.phase.is_some(),
            "exactly one of cpg and phase must be given",
        )?;
        root.require(
            "reflex",
            self.cpg.is_some() == self.reflex.is_some(),
            "reflex goes with cpg (and not with phase)",
        )?;
        if let Some(c) = &self.cpg {
            let k = root.child("cpg");
            c.oscillator.validate(&k.child("oscillator"))?;
            c.weights.validate(&k, "weights")?;
            for (i, n) in c.initial.iter().enumerate() {
                let name = format!("initial[{i}]");
                let ki = k.child(&name);
                ki.finite("u_e", n.u_e)?;
                ki.finite("u_f", n.u_f)?;
                ki.finite("v_e", n.v_e)?;
                ki.finite("v_f", n.v_f)?;
            }
            c.responses.validate(&k.child("responses"))?;
            root.require(
                "cpg.responses.wsm_tau.enabled",
                !c.responses.wsm_tau.enabled
                    || self.reflex.as_ref().is_some_and(|r| r.body_schema.is_some()),
                "τ = 0.12·WSM needs the controller's own WSM, hence a body schema (reflex.body_schema)",
            )?;
            // τ = 0.12·WSM may take τ down to tau_min: the oscillator's RK4 bound must hold there too, not only at
            // the τ it starts from.
            let (substep, tau_min) = (c.oscillator.max_substep, c.responses.wsm_tau.tau_min);
            root.require(
                "cpg.responses.wsm_tau.tau_min",
                !c.responses.wsm_tau.enabled || substep <= 0.25 * tau_min,
                format!(
                    "τ = 0.12·WSM may lower τ to tau_min = {tau_min}, where the RK4 sub-step \
                     (cpg.oscillator.max_substep = {substep}) must be <= tau_min/4 = {}",
                    0.25 * tau_min
                ),
            )?;
        }
        if let Some(r) = &self.reflex {
            r.validate(&root.child("reflex"))?;
        }
        if let Some(p) = &self.phase {
            p.validate(&root.child("phase"))?;
        }
        Ok(())
    }

    /// Parses and validates a parameter file. Unknown keys and out-of-range values name their dotted key.
    pub fn from_toml(text: &str) -> Result<Self, KeyError> {
        let de = toml::Deserializer::parse(text)
            .map_err(|e| KeyError::new("", e.message().to_string()))?;
        let params: ControllerParams = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            KeyError::new(
                if key == "." { "" } else { &key },
                e.into_inner().message().to_string(),
            )
        })?;
        params.validate()?;
        Ok(params)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("parameters are plain numbers, booleans and strings")
    }

    /// Sets one parameter by its dotted key as the dump names it (`reflex.spring_damper.fore.knee_c_gain`,
    /// `cpg.initial[0].u_e`, `cpg.weights[1][0]`) to `value`, read as JSON (`20`, `-0.7`, `true`, `"text"`; a bare
    /// word is a string). It is one override ([`overrides::apply`]), so every way of setting a parameter reads the
    /// same keys, with the same types, checks and refusals: the value must have the parameter's type, the whole
    /// table is validated as a loaded file is, and a key the preset's speed command overwrites every period is
    /// refused, naming `upper.speed` instead. On error nothing changes.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), KeyError> {
        *self = overrides::apply(self, &[overrides::Override::from_text(key, value)])?;
        Ok(())
    }

    /// The parameter at a dotted key, as [`Self::set`] reads keys, in the serde form.
    pub fn get(&self, key: &str) -> Result<serde_json::Value, KeyError> {
        overrides::get_path(self, key)
    }

    /// The one check of upper-level commands under these parameters, for the preset's `[upper]` (in
    /// [`Self::validate`]) and for every command given while running (the FMU's `upper.*` inputs): u0 finite, turn
    /// within ±1.6 rad, and speed finite — and not negative where these parameters read it as a gain (G5, speed
    /// command `stance_gain`) or as the phase oscillators' ω factor, which would otherwise clamp it to 0 unseen.
    /// The FMU declares the turn range as the min/max of `upper.turn`.
    pub fn check_upper_level(&self, u: &UpperLevel) -> Result<(), KeyError> {
        let root = Key::root("");
        let k = root.child("upper");
        k.finite("u0", u.u0)?;
        k.finite("speed", u.speed)?;
        let gain = self
            .reflex
            .as_ref()
            .and_then(|r| r.spring_damper.as_ref())
            .is_some_and(|sd| sd.speed_command == spinal_reflex::SpeedCommand::StanceGain);
        if gain || self.phase.is_some() {
            k.non_negative("speed", u.speed)?;
        }
        k.in_range("turn", u.turn, -TURN_LIMIT, TURN_LIMIT)
    }

    /// Refuses a key that the speed command overwrites every period (under these parameters' own
    /// `reflex.spring_damper.speed_command`), naming `upper.speed` instead: a change there would be accepted and
    /// do nothing, and a search that varied it would vary nothing. Every way of setting a parameter by its key
    /// asks this.
    pub fn refuse_replaced_key(&self, key: &str) -> Result<(), KeyError> {
        let Some(sd) = self.reflex.as_ref().and_then(|r| r.spring_damper.as_ref()) else {
            return Ok(());
        };
        let Some(field) = sd.speed_command.replaced_key() else {
            return Ok(());
        };
        if ["fore", "hind"]
            .iter()
            .any(|g| key == format!("reflex.spring_damper.{g}.{field}"))
        {
            return Err(KeyError::new(
                key,
                format!(
                    "replaced every period by upper.speed (reflex.spring_damper.speed_command = {}); set upper.speed",
                    toml::Value::try_from(sd.speed_command)
                        .map_or_else(|_| "?".into(), |v| v.to_string())
                ),
            ));
        }
        Ok(())
    }

    /// Switches a reflex or response by its name in [`MECHANISMS`], through [`Self::set`] at its key, so the
    /// result is validated as any other change (e.g. `wsm_tau` needs a body schema) and a preset without the
    /// mechanism's layer is refused with the full key.
    pub fn set_enabled(&mut self, name: &str, on: bool) -> Result<(), KeyError> {
        let (_, key) = MECHANISMS.iter().find(|(n, _)| *n == name).ok_or_else(|| {
            let names: Vec<&str> = MECHANISMS.iter().map(|m| m.0).collect();
            KeyError::new(
                name,
                format!("unknown mechanism; one of {}", names.join(", ")),
            )
        })?;
        self.set(key, if on { "true" } else { "false" })
    }
}
