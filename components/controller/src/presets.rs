//! The named presets: one parameter table each, numbers from the papers where they give them (components/
//! PROVENANCE.md lists every value and why it differs where it does).

use spinal_cpg::responses::{
    CerebellarTauAdjustment, CorrectiveSteppingResponse, GainResponse, Switch, TonicStretch, WsmTau,
};
use spinal_cpg::{Gait, NeuronState, OscillatorParams, ResponseParams, Weights};
use spinal_params::KeyError;
use spinal_phase::PhaseParams;
use spinal_reflex::*;
use spinal_vestibular::{AttitudeFilter, VestibularParams, VestibulospinalCoordination};

use crate::params::{ControllerParams, CpgParams, UpperLevelParams};

/// The default run's preset: the embedded default scenario's, and the controller FMU's default (a runner test holds
/// the scenario to it).
pub const DEFAULT_PRESET: &str = "tekken2-low-trot";

pub const PRESETS: &[&str] = &[
    "patrush-trot",
    "patrush-pronk",
    "patrush-bound",
    "tekken-walk",
    "tekken-bound",
    "tekken2-walk",
    "tekken2-trot",
    "tekken2-low-trot",
    "owaki-walk",
];

pub fn preset(name: &str) -> Result<ControllerParams, KeyError> {
    let p = match name {
        "patrush-trot" => patrush_trot(),
        "patrush-pronk" => patrush_running(name, Gait::Pronk),
        "patrush-bound" => patrush_running(name, Gait::Bound),
        "tekken-walk" => tekken_walk(),
        "tekken-bound" => tekken_bound(),
        "tekken2-walk" => tekken2_walk(),
        "tekken2-trot" => tekken2_trot(),
        "tekken2-low-trot" => tekken2_low_trot(),
        "owaki-walk" => owaki_walk(),
        _ => {
            return Err(KeyError::new(
                "preset",
                format!("unknown preset {name:?}; one of {}", PRESETS.join(", ")),
            ));
        }
    };
    p.validate()?;
    Ok(p)
}

const fn timing(
    threshold: f64,
    active_time: f64,
    delay: f64,
    edge_triggered: bool,
) -> ReflexTiming {
    ReflexTiming {
        threshold,
        active_time,
        delay,
        edge_triggered,
    }
}

fn vestibular(coordination: bool) -> VestibularParams {
    VestibularParams {
        filter: AttitudeFilter {
            crossover: 0.5,
            bias_time: 4.0,
        },
        coordination: VestibulospinalCoordination {
            enabled: coordination,
            threshold: 0.06,
            min_duration: 0.3,
            release_threshold: 0.04,
        },
    }
}

/// Every response present and off; presets switch on what their paper uses.
fn responses_off(theta0: f64) -> ResponseParams {
    ResponseParams {
        tonic_stretch: TonicStretch {
            enabled: false,
            gain: 3.0,
            theta0,
        },
        vestibulospinal_correction: Switch { enabled: false },
        tonic_labyrinthine_roll: GainResponse {
            enabled: false,
            gain: 0.0,
        },
        tonic_labyrinthine_pitch: GainResponse {
            enabled: false,
            gain: 0.0,
        },
        corrective_stepping_response: CorrectiveSteppingResponse {
            enabled: false,
            extensor_input: 2.0,
        },
        wsm_tau: WsmTau {
            enabled: false,
            gain: 0.12,
            tau_min: 0.03,
            tau_max: 0.12,
            filter_time_constant: 0.0,
            start_from_tau: false,
        },
        cerebellar_tau: CerebellarTauAdjustment {
            enabled: false,
            allowed_lag: 0.03,
            gain: 1.0,
            max_factor: 1.5,
            pairing_window: 0.3,
        },
    }
}

/// Every reflex present with its timing and off.
fn reflexes_off(geometry: LegGeometry, torque_limits: TorqueLimits) -> ReflexParams {
    ReflexParams {
        geometry,
        body_schema: None,
        spring_damper: None,
        oscillator_torque: None,
        speed_estimate: SpeedEstimate { time_constant: 0.2 },
        torque_limits,
        stretch_reflex: StretchReflex {
            enabled: false,
            timing: timing(0.5, 0.2, 0.2, true),
            hip_torque: 1.0,
            transmission: 1.0,
        },
        flexor_reflex: FlexorReflex {
            enabled: false,
            // Level-triggered, as seed 000 Fig. 5 has every reflex: a toe switch held closed by an obstacle fires
            // the reflex again once the non-responsive time (0.3 s) has passed since the last onset.
            timing: timing(0.5, 0.1, 0.2, false),
            hip_torque: 1.5,
            knee_torque: 1.5,
        },
        crossed_extension: CrossedExtension {
            enabled: false,
            weight: 1.0,
        },
        stumble_flexor_reflex: StumbleFlexorReflex {
            enabled: false,
            timing: timing(0.5, 0.15, 0.1, true),
            knee_lift: 0.7,
            from_swing_target: false,
            release_on_escape: false,
        },
        muscle_stiffness: MuscleStiffness {
            enabled: false,
            full_until: 0.15,
            min_from: 0.6,
            min_factor: 0.3,
        },
        vestibulospinal_reflex: VestibulospinalReflex {
            enabled: false,
            hip_gain: 0.0,
            fore_knee_gain: 0.0,
        },
        sideways_stepping: SidewaysStepping {
            enabled: false,
            timing: timing(0.01, 0.0, 0.0, false),
            gain: 0.9,
        },
        corrective_stepping: CorrectiveStepping {
            enabled: false,
            timing: timing(0.5, 0.5, 0.2, false),
            hip_reference: -0.8,
            knee_reference: 1.25,
            slope_time: 0.0,
        },
        crossed_flexor: CrossedFlexor {
            enabled: false,
            timing: timing(0.0, 0.3, 0.0, false),
            clearance: 0.039,
        },
        stepping_reflex: SteppingReflex { enabled: false },
    }
}

fn cpg(
    oscillator: OscillatorParams,
    weights: Weights,
    initial: [NeuronState; 4],
    responses: ResponseParams,
) -> CpgParams {
    CpgParams {
        oscillator,
        weights,
        initial,
        responses,
    }
}

/// Legs start apart in phase so the network does not have to break a symmetry first.
fn staggered() -> [NeuronState; 4] {
    [
        NeuronState {
            u_e: 0.3,
            u_f: 0.0,
            v_e: 0.1,
            v_f: 0.0,
        },
        NeuronState {
            u_e: 0.0,
            u_f: 0.3,
            v_e: 0.0,
            v_f: 0.1,
        },
        NeuronState {
            u_e: 0.0,
            u_f: 0.3,
            v_e: 0.0,
            v_f: 0.1,
        },
        NeuronState {
            u_e: 0.3,
            u_f: 0.0,
            v_e: 0.1,
            v_f: 0.0,
        },
    ]
}

// Link lengths of plant/robots/*.urdf (hip pitch axis → knee axis, knee axis → toe sphere centre); a runner test
// checks them against the descriptions.
const PATRUSH_LEG: LegGeometry = LegGeometry {
    thigh: 0.13,
    shank: 0.16,
    // Seed 000 gives no standing hip angle: θ is the encoder's (0 with the thigh vertical), θ0 the standing pose's.
    hip_offset: 0.0,
};
/// The standing hip angle of plant/robots/patrush/patrush.toml: the toes straight under the hip axes, the knees at
/// 0.052 rad; a runner test checks it against the description.
pub const PATRUSH_STANDING_HIP: f64 = -0.0286902549151;
/// The standing hip angle of plant/robots/patrush_running/patrush_running.toml: with the knees at 90° the thigh leans
/// back so that the toe stands under the hip; a runner test checks it against the description.
pub const PATRUSH_RUNNING_STANDING_HIP: f64 = -0.88847977192;
// Seed 000 feeds the N.O. "a joint angle" and, as for walking, we read its θ0 as the standing pose (here θ0 = 0). The
// running robot stands with the knees at 90°, so its θ is the encoder's less that standing hip. Read from the
// encoder zero instead (the thigh vertical), Feed pulled every hip 0.89 rad forward of standing, where the shank
// is horizontal: the robot pronked on its knees, its toes on the ground 2–10 % of the time.
const PATRUSH_RUNNING_LEG: LegGeometry = LegGeometry {
    hip_offset: -PATRUSH_RUNNING_STANDING_HIP,
    ..PATRUSH_LEG
};
// The plant's Patrush motors (plant/robots/patrush, docs/provenance.md: 6 N m); 4 N m was Tekken's figure.
const PATRUSH_LIMITS: TorqueLimits = TorqueLimits {
    hip_yaw: 1.0,
    hip_pitch: 6.0,
    knee: 6.0,
};

fn patrush_oscillator(tau: f64) -> OscillatorParams {
    OscillatorParams {
        tau,
        tau_prime: 3.0 * tau,
        beta: 2.5,
        w_fe: -2.0,
        max_substep: 0.0005,
    }
}

/// Seed 000's gains are lost with its appendix; those marked `// tuned` come from `runner/examples/tune.rs` on the
/// robot with the hip gear 80 (plant/robots/generate.py), searched again in session 22 with the stance knee's PD in
/// its linear range (below the knee's 6 N m up to a bend of 0.43 rad) and the muscle stiffness model at its own
/// flat landing: the worst of seven runs of 8 s, each with its mechanisms (E1 with and without the stretch reflex,
/// a trot target; E2 with the flexor reflex; E3 with the u0 raise; E6, E8 and E9 with seed 002's levels), less the
/// stance slip (30 × on E1's run with the reflex, 10 × on E8's), so that one gain set serves E1–E3 and E6–E9
/// (components/NOTEBOOK.md, "patrush-trot with a stance knee the muscle stiffness model can soften (session 22)").
/// No run without its mechanism was scored but E1's, which must walk.
fn patrush_trot() -> ControllerParams {
    let mut responses = responses_off(0.0);
    // Feed = gain (θ − θ0) centres the hips on the standing pose, where the toes stand under them, as the running
    // and Tekken presets do: from the encoder zero (θ0 = 0) the hind stroke sat 0.03 rad further forward, and up
    // E6's 7° slope the stance, ended by the oscillator's rhythm, lifted off ever further ahead until the robot fell
    // backward (components/NOTEBOOK.md, session 12 and 13).
    responses.tonic_stretch = TonicStretch {
        enabled: true,
        gain: 3.6276, // tuned
        theta0: PATRUSH_STANDING_HIP,
    };
    responses.cerebellar_tau.enabled = true;
    let mut reflex = reflexes_off(PATRUSH_LEG, PATRUSH_LIMITS);
    reflex.oscillator_torque = Some(OscillatorTorqueParams {
        hip_gain: 2.7136,           // tuned
        knee_swing_target: 0.849,   // tuned; paper 60°
        knee_stance_target: 0.1116, // tuned; paper 3° (0.0524)
        knee_swing_gain: 18.5361,   // tuned
        knee_stance_gain: 18.9937,  // tuned; at most 19 (linear range)
        knee_d_gain: 0.3289,        // tuned
    });
    reflex.stretch_reflex.enabled = true;
    reflex.stretch_reflex.hip_torque = 0.9833; // tuned
    reflex.flexor_reflex.enabled = true;
    reflex.crossed_extension.enabled = true;
    reflex.muscle_stiffness.enabled = true;
    // Seed 002 Fig. 5: the stiffness is the nominal one at x*, the extensor's stretch on landing on a flat floor,
    // and falls as a bump or a slope bends the knee further. The curve starts at x*, the fore knees' median landing
    // angle on flat ground with the model off (0.19 rad on these gains, E01 and E06's and E09's courses without
    // their features; the hind 0.17), and falls over 0.45 rad to half: at 0.3× the softened knees fold on E7's
    // 12° slope (components/NOTEBOOK.md, "patrush-trot with a stance knee the muscle stiffness model can soften
    // (session 22)").
    reflex.muscle_stiffness.full_until = 0.19;
    reflex.muscle_stiffness.min_from = 0.64;
    reflex.muscle_stiffness.min_factor = 0.5;
    reflex.vestibulospinal_reflex = VestibulospinalReflex {
        enabled: true,
        hip_gain: 0.0,
        fore_knee_gain: 3.0,
    };
    ControllerParams {
        preset: "patrush-trot".into(),
        upper: UpperLevelParams {
            u0: 1.0,
            speed: 0.0,
            turn: 0.0,
        },
        vestibular: vestibular(true),
        cpg: Some(cpg(
            OscillatorParams {
                tau: 0.0428,       // tuned
                tau_prime: 0.3383, // tuned
                ..patrush_oscillator(0.044)
            },
            Weights::patrush(Gait::Trot),
            staggered(),
            responses,
        )),
        reflex: Some(reflex),
        phase: None,
    }
}

/// Pronk and bound (seed 000 §4): no reflexes, knees held at 90° in both phases, the oscillator period 0.30 s; for
/// the robot with the leg springs, `patrush_running` (E4, E5). Seed 000's gains are lost with its appendix: each
/// gait's were searched on its own experiment (components/NOTEBOOK.md, "Closed loop on the plant"), the pronk's for
/// E4's periods and regularity, the bound's for E5's pronk, transition and bound.
fn patrush_running(name: &str, gait: Gait) -> ControllerParams {
    // (hip torque gain, u0, Feed gain, Feed θ0, knee PD gain in both phases, knee D gain)
    let (hip_gain, u0, feed_gain, theta0, knee_gain, knee_d_gain) = match gait {
        // tuned on the whole run: from 1 s on these sit on the hind knees and do not pronk (E4's why); no gain set
        // searched since entrains the CPG above its own 0.30 s (components/NOTEBOOK.md, "E4 revisited").
        Gait::Pronk => (0.604, 0.92, 0.905, -0.09, 13.36, 0.257), // tuned
        _ => (2.25, 0.874, 1.447, 0.308, 9.87, 0.346),            // tuned
    };
    let weights = match gait {
        // Fore against hind −0.303 (tuned), still small beside the pairs' 1.0 as seed 000 §4.3 (b) has it: at
        // Weights::patrush's −0.1 the robot stayed in the pronk, whose trunk pitch holds the girdles together.
        Gait::Bound => Weights::girdle(1.0, -0.303, -0.303, 0.0),
        _ => Weights::patrush(gait),
    };
    let mut responses = responses_off(0.0);
    responses.tonic_stretch = TonicStretch {
        enabled: true,
        gain: feed_gain,
        theta0,
    };
    let mut reflex = reflexes_off(PATRUSH_RUNNING_LEG, PATRUSH_LIMITS);
    let knee = 90f64.to_radians();
    reflex.oscillator_torque = Some(OscillatorTorqueParams {
        hip_gain,
        knee_swing_target: knee,
        knee_stance_target: knee,
        knee_swing_gain: knee_gain,
        knee_stance_gain: knee_gain,
        knee_d_gain,
    });
    // Seed 000 §4.3 (a): equal initial states, the pronk; the hind legs are 1e-3 off because an exactly symmetric
    // start would stay symmetric forever in a deterministic simulation.
    let start = NeuronState {
        u_e: 0.3,
        u_f: 0.0,
        v_e: 0.1,
        v_f: 0.0,
    };
    let hind = NeuronState {
        u_e: 0.301,
        ..start
    };
    ControllerParams {
        preset: name.into(),
        upper: UpperLevelParams {
            u0,
            speed: 0.0,
            turn: 0.0,
        },
        vestibular: vestibular(false),
        cpg: Some(cpg(
            patrush_oscillator(0.029),
            weights,
            [start, hind, start, hind],
            responses,
        )),
        reflex: Some(reflex),
        phase: None,
    }
}

/// The standing hip angles of plant/robots/<robot>/<robot>.toml (toes under the hips at the stance knee 0.61 rad);
/// a runner test checks them against the descriptions.
pub const TEKKEN_STANDING_HIP: f64 = -0.340279439679;
pub const TEKKEN2_STANDING_HIP: f64 = -0.342461421765;

/// Seeds 003 and 001 call θ0 "the hip joint angle when standing" (Tekken −0.87, Tekken2 −1.06 rad): the papers'
/// θ of the robot's standing pose. That is the one mapping, θ_paper = θ_encoder + (standing angle − standing hip),
/// the standing angle being the paper's θ0 (Tekken's is tuned, below); see components/README.md for the cross-check
/// against seed 001 eq. 8 and Table 1's 155 mm.
///
/// Tekken's standing angle is tuned (paper θ0 −0.87): in the paper's frame its θ_stance −0.7 / −0.8
/// (seed 003 §4) lies 0.17 / 0.07 rad *ahead* of standing, so every stance ended with the feet ahead of the hips; on
/// this body the centre of mass then fell behind the hind feet and the robot tipped over backward within 0.6–1 s,
/// whatever the gains. With the standing pose at −0.66 the same θ_stance commands end the stance 0.04 / 0.14 rad
/// behind standing, as Tekken2's searched gait does (components/NOTEBOOK.md, "Closed loop on the plant"). The walk's
/// and the bound's tonic stretch origins are their own, in this frame (their presets).
pub const TEKKEN_STANDING_THETA: f64 = -0.66; // tuned; paper θ0 −0.87 (seed 003 Table 2)
const TEKKEN_LEG: LegGeometry = LegGeometry {
    thigh: 0.099,
    shank: 0.124,
    hip_offset: TEKKEN_STANDING_THETA - TEKKEN_STANDING_HIP,
};
const TEKKEN2_LEG: LegGeometry = LegGeometry {
    thigh: 0.111,
    shank: 0.141,
    hip_offset: -1.06 - TEKKEN2_STANDING_HIP,
};
/// Tekken2's motors (seed 001 §2; plant/robots/tekken2, docs/provenance.md): the hip pitch and the knee have the
/// same 23 W DC motor behind gears of 20 and 28, so the knee's limit is the hip's × 1.4; the hip yaw's 8 W motor
/// behind gear 18 is the weakest. The knee was 4.0 N m here (no more than the hip) against the plant's 5.0.
const TEKKEN2_LIMITS: TorqueLimits = TorqueLimits {
    hip_yaw: 1.0,
    hip_pitch: 4.0,
    knee: 5.6,
};
/// Where Tekken2's legs join its trunk and its centre of mass (plant/robots/tekken2/tekken2.urdf: the hip pitch
/// axes, 175 mm apart on brackets outside the trunk; the mass-weighted centre of trunk and legs at the standing
/// pose), for its own WSM, which is normalized by the trunk's 135 mm width, seed 001 eq. 3's "body width of
/// Tekken2" (the robot description's `wsm_width`).
const TEKKEN2_BODY: BodySchema = BodySchema {
    hips: [
        [0.12, 0.0875, -0.055],
        [-0.12, 0.0875, -0.055],
        [0.12, -0.0875, -0.055],
        [-0.12, -0.0875, -0.055],
    ],
    center_of_mass: [-0.0043, 0.0, -0.0501],
    width: Some(0.135),
};
/// Tekken's motors (plant/robots/tekken, docs/provenance.md): the hip pitch and knee share one 20 W DC motor
/// behind gears of 15.6 and 18.8 (seed 003 §2), so the knee's limit is the larger, ×1.2. These were hip 4.0, knee
/// 3.0 N m, Tekken2's hip figure with the ratio the wrong way round; the plant clamped the hips to 3.0 anyway.
const TEKKEN_LIMITS: TorqueLimits = TorqueLimits {
    hip_yaw: 1.0,
    hip_pitch: 3.0,
    knee: 3.6,
};

fn tekken_reflexes(
    fore: GirdleSpringDamper,
    hind: GirdleSpringDamper,
    speed_command: SpeedCommand,
) -> ReflexParams {
    let mut reflex = reflexes_off(TEKKEN_LEG, TEKKEN_LIMITS);
    reflex.spring_damper = Some(SpringDamperParams {
        fore,
        hind,
        d_gain: 0.03,
        swing_height: 0.136,
        speed_command,
        a_reach_tolerance: 0.0,
        touchdown_stance: TouchdownStance::Off,
    });
    reflex.stepping_reflex.enabled = true;
    reflex.vestibulospinal_reflex = VestibulospinalReflex {
        enabled: true,
        hip_gain: 1.0,
        fore_knee_gain: 0.0,
    };
    reflex
}

fn tekken_oscillator(tau: f64) -> OscillatorParams {
    OscillatorParams {
        tau,
        tau_prime: 0.6,
        beta: 3.0,
        w_fe: -2.0,
        max_substep: 0.0005,
    }
}

/// Tekken's walk and trot (seed 003 §4–5): Table 2's network and responses, θ_stance as the speed command. The
/// numbers marked "tuned" differ from Tables 1–2: the paper's joint gains cannot carry this plant (the same finding
/// as for Tekken2), so they started from tekken2-walk's searched gains scaled to Tekken's weight and legs (×0.63,
/// m g l) and were then searched with `runner/examples/tune.rs` on E10 and E11 (components/NOTEBOOK.md, "Closed loop
/// on the plant"); searched again in session 18 on the corrected contact springs, on flat ground at both θ_stance
/// and on E11, each under sensor noise (components/NOTEBOOK.md, "Tekken's walk searched again"), and in session 20
/// with θ0 free, on the windows E10 and E11 read (components/NOTEBOOK.md, "θ0 behind standing (session 20)").
fn tekken_walk() -> ControllerParams {
    // Seed 003 Table 2. θ0 lies behind the standing pose (−0.66 in this frame), nearer the paper's: the tonic stretch
    // then keeps the extensor on until the stance reaches θ_stance, where at the standing pose it ended the stance
    // short of it, and the walk ran at half the paper's speed (components/NOTEBOOK.md, "θ0 behind standing (session 20)").
    let mut responses = responses_off(-0.7823); // tuned; paper −0.87
    responses.tonic_stretch.enabled = true;
    responses.tonic_stretch.gain = 4.0858; // tuned; paper 3.0
    responses.vestibulospinal_correction.enabled = true;
    responses.tonic_labyrinthine_roll = GainResponse {
        enabled: true,
        // tuned; paper 3.3: the roll entrainment keeps the point-foot walk upright (at 3.3 it falls in E11);
        // searched at 3.0–5.0 (components/NOTEBOOK.md).
        gain: 4.8148,
    };
    responses.tonic_labyrinthine_pitch = GainResponse {
        enabled: false,
        gain: 0.0,
    };
    let fore = GirdleSpringDamper {
        hip_a_factor: 0.5591, // tuned; paper 1.2
        hip_a_gain: 8.7695,   // tuned; paper 7.0
        hip_b_target: -0.17,  // paper (it was tuned to −0.1715)
        hip_b_gain: SpeedGain {
            constant: 0.4,
            per_speed: 0.5,
        },
        hip_c_target: -0.7, // θ_stance: `upper.speed` replaces it
        hip_c_gain: SpeedGain {
            constant: 2.4092, // tuned; paper 0.83
            per_speed: 0.38,
        },
        knee_ab_gain: 4.0854, // tuned; paper 1.0
        knee_c_target: 0.4,   // tuned; paper 0.61
        knee_c_gain: 8.8807,  // tuned; paper 2.6
        yaw_target: 0.0,
        yaw_gain: 1.9906, // tuned; paper 1.0
    };
    let hind = GirdleSpringDamper {
        knee_c_target: 0.4725, // tuned; paper 0.61
        knee_c_gain: 21.8344,  // tuned; paper 2.6
        ..fore
    };
    let mut reflex = tekken_reflexes(fore, hind, SpeedCommand::ThetaStance);
    let sd = reflex
        .spring_damper
        .as_mut()
        .expect("tekken_reflexes has a spring-damper");
    sd.d_gain = 0.2667; // tuned; paper 0.03
    reflex.vestibulospinal_reflex.hip_gain = 0.9162; // tuned; paper 1.0
    ControllerParams {
        preset: "tekken-walk".into(),
        upper: UpperLevelParams {
            u0: 1.0,
            speed: -0.7,
            turn: 0.0,
        },
        vestibular: vestibular(false),
        cpg: Some(cpg(
            OscillatorParams {
                tau_prime: 0.3362, // tuned; paper 0.6
                ..tekken_oscillator(0.04)
            },
            // Table 2's network with the fore → hind inhibition tuned from −0.57: at the paper's weight, on session
            // 12's gains, the roll entrainment pulled the lateral legs together (a pace-ward walk, no trot;
            // components/NOTEBOOK.md); session 20's search ranged to −0.57 and ended here.
            Weights::girdle(-2.0, -0.7513, 0.0, 0.0),
            staggered(),
            responses,
        )),
        reflex: Some(reflex),
        phase: None,
    }
}

/// Tekken's bound (seed 003 §6): Table 3's network and Table 1(b)'s spring-damper. At the paper's numbers it rears
/// over at 0.47 s (the stance knees fold at 1.8 / 3.0 N m/rad, the saturated hind hips pitch the trunk nose-up);
/// the numbers marked "tuned" were searched with `runner/examples/tune.rs` on E12, its run with the pitch response
/// only (the bound's pattern, 1.0 m/s, its phase coherence and its strides' regularity scored), in session 19 on
/// the corrected contact springs (components/NOTEBOOK.md, "tekken-bound searched again (session 19)").
fn tekken_bound() -> ControllerParams {
    // Seed 003 Table 3 and Table 1(b).
    let mut responses = responses_off(-0.5009); // tuned; paper −0.26
    responses.tonic_stretch.enabled = true;
    responses.tonic_stretch.gain = 0.8229; // tuned; paper 3.0
    responses.vestibulospinal_correction.enabled = true;
    responses.tonic_labyrinthine_roll = GainResponse {
        enabled: true,
        gain: 3.3,
    };
    responses.tonic_labyrinthine_pitch = GainResponse {
        enabled: true,
        gain: 4.5154, // tuned; paper 3.0
    };
    let fore = GirdleSpringDamper {
        hip_a_factor: 1.2,
        hip_a_gain: 7.0,
        hip_b_target: -0.17,
        hip_b_gain: SpeedGain {
            constant: 0.5,
            per_speed: 1.0,
        },
        hip_c_target: -0.7451,                // tuned; paper −0.66
        hip_c_gain: SpeedGain::fixed(3.0532), // tuned; paper 1.0
        knee_ab_gain: 8.0948,                 // tuned; paper 10.0
        knee_c_target: 0.5906,                // tuned; paper 0.7
        knee_c_gain: 8.2206,                  // tuned; paper 1.8: at it the stance knees fold
        yaw_target: 0.0,
        yaw_gain: 5.0,
    };
    let hind = GirdleSpringDamper {
        hip_c_target: -1.0388, // tuned; paper −0.94
        hip_c_gain: SpeedGain {
            constant: 11.0637, // tuned; paper 18.0
            per_speed: 2.3,
        },
        knee_c_target: 0.6804, // tuned; paper 0.65
        knee_c_gain: 7.7884,   // tuned; paper 3.0
        ..fore
    };
    let mut reflex = tekken_reflexes(fore, hind, SpeedCommand::None);
    reflex
        .spring_damper
        .as_mut()
        .expect("tekken_reflexes has a spring-damper")
        .d_gain = 0.422; // tuned; paper 0.03
    reflex.vestibulospinal_reflex.hip_gain = 0.7971; // tuned; paper 1.0
    let start = NeuronState {
        u_e: 0.3,
        u_f: 0.0,
        v_e: 0.1,
        v_f: 0.0,
    };
    let hind_start = NeuronState {
        u_e: 0.0,
        u_f: 0.3,
        v_e: 0.0,
        v_f: 0.1,
    };
    ControllerParams {
        preset: "tekken-bound".into(),
        upper: UpperLevelParams {
            u0: 1.0,
            speed: 0.0,
            turn: 0.0,
        },
        vestibular: vestibular(false),
        cpg: Some(cpg(
            OscillatorParams {
                tau_prime: 0.1437,           // tuned; paper 0.6
                ..tekken_oscillator(0.0182)  // tuned; paper 0.02
            },
            Weights::tekken_bound(),
            [start, hind_start, start, hind_start],
            responses,
        )),
        reflex: Some(reflex),
        phase: None,
    }
}

/// Tekken2 on seed 001's network: the body's entrainment makes it a lateral-sequence walk here, the most robust
/// gait found (the same course at 0.1 and 0.2 ms plant steps, 20 s on flat ground).
fn tekken2_walk() -> ControllerParams {
    // Seed 001 Tables 1–2 for the structure (which responses and reflexes, the A/B/C states, the knee by inverse
    // kinematics in swing); the numbers marked "tuned" were found by the cross-entropy search of
    // `runner/examples/tune.rs` on the default course and its variants, because the paper's gains cannot carry
    // this plant (components/NOTEBOOK.md, "Closed loop on the plant", has the search, the measurements and why).
    let mut responses = responses_off(-1.06);
    responses.tonic_stretch = TonicStretch {
        enabled: true,
        gain: 2.1447, // tuned; paper 3.0
        theta0: -1.06,
    };
    responses.tonic_labyrinthine_roll = GainResponse {
        enabled: true,
        // tuned; paper 2.25: the roll entrainment is what keeps a point-foot gait upright here. 12.74 with the
        // feet under the trunk's sides; on the 175 mm stance (issue 7) 8.0 (7 and 9 fall at one plant step).
        gain: 8.0,
    };
    responses.corrective_stepping_response.enabled = true;
    // tuned: τ = 0.12·WSM (seed 001 eq. 3) off, the tuned τ below in its place. The search found that τ while the
    // margin was not fed to the controller; fed with its own estimate (≈ 0.39 on the 135 mm stance, so τ ≈ 0.047),
    // the paper's gain made tekken2-trot fall at 5.0 s and tekken2-walk stop at 3.4 m of the default course (4.7 m
    // without); on the 175 mm stance the estimate starts at 0.65 and the trot falls at 2.15 s (E18, which
    // switches it on; the body schema below is what it needs).
    responses.wsm_tau.enabled = false;
    let fore = GirdleSpringDamper {
        hip_a_factor: 0.8746, // tuned; paper 1.2
        hip_a_gain: 12.7881,  // tuned; paper 7.0 (G1)
        hip_b_target: -0.062, // tuned; paper −0.17
        hip_b_gain: SpeedGain {
            constant: 0.6,
            per_speed: 0.6,
        },
        hip_c_target: -1.1161, // tuned; paper −1.0
        hip_c_gain: SpeedGain {
            // G5: under `SpeedCommand::StanceGain` the reflex layer puts `upper.speed` here every period (and
            // `ControllerParams::set` refuses this key). Earlier searches that varied it varied nothing: it held a
            // dead 7.68, and 3 or 12 run identically (components/NOTEBOOK.md, "What sets Tekken2's cycle").
            constant: 2.9097,
            per_speed: 1.0,
        },
        knee_ab_gain: 6.2299,  // tuned; paper 7.0 (G6)
        knee_c_target: 0.4697, // tuned; paper 0.61
        knee_c_gain: 17.6985,  // tuned; paper 2.6 (G7)
        yaw_target: 0.0,
        yaw_gain: 4.1782, // tuned; paper 2.0 (G8)
    };
    let hind = GirdleSpringDamper {
        hip_c_target: -1.2288, // tuned
        knee_c_target: 0.3905, // tuned
        knee_c_gain: 52.4992,  // tuned
        ..fore
    };
    let mut reflex = reflexes_off(TEKKEN2_LEG, TEKKEN2_LIMITS);
    reflex.spring_damper = Some(SpringDamperParams {
        fore,
        hind,
        d_gain: 0.278,        // tuned; paper (Tekken) 0.03
        swing_height: 0.1556, // tuned; paper 0.155 m
        speed_command: SpeedCommand::StanceGain,
        a_reach_tolerance: 0.0,
        touchdown_stance: TouchdownStance::Off,
    });
    reflex.stepping_reflex.enabled = true;
    reflex.vestibulospinal_reflex = VestibulospinalReflex {
        enabled: true,
        hip_gain: 0.6488, // tuned; paper 1.0
        fore_knee_gain: 0.0,
    };
    reflex.stumble_flexor_reflex.enabled = true;
    reflex.sideways_stepping.enabled = true;
    reflex.sideways_stepping.gain = 1.0389; // tuned; paper 0.9
    reflex.corrective_stepping.enabled = true;
    // Seed 001 defines the references as the hip and knee angles "at the landing moment of a swinging leg in the
    // normal case"; these are the normal landings of this gait (knee 0.43–0.46, hip −0.81 ± 0.15 in the papers'
    // frame), not Tekken2's (−0.8 + pitch, 1.25), at which this gait's legs fire the reflex on every late landing.
    reflex.corrective_stepping.hip_reference = -0.871;
    reflex.corrective_stepping.knee_reference = 0.5;
    reflex.crossed_flexor.enabled = true;
    reflex.body_schema = Some(TEKKEN2_BODY);
    ControllerParams {
        preset: "tekken2-walk".into(),
        upper: UpperLevelParams {
            u0: 1.0,
            speed: 2.9097, // G5; paper range 1.5–3.0
            turn: 0.0,
        },
        vestibular: vestibular(false),
        cpg: Some(cpg(
            OscillatorParams {
                tau: 0.0435,       // tuned; paper τ = 0.12·WSM ≈ 0.06
                tau_prime: 0.3174, // tuned; paper (Tekken) 0.6
                ..tekken_oscillator(0.06)
            },
            Weights::tekken_walking(),
            staggered(),
            responses,
        )),
        reflex: Some(reflex),
        phase: None,
    }
}

/// Tekken2 trotting: the walk's structure, with the diagonal legs coupled in phase in the network (seed 001's
/// Table 2 has no diagonal weight; without one the body entrains the walk above into a lateral sequence) and
/// its gains searched again with the trot's footfall pattern in the score (components/NOTEBOOK.md).
fn tekken2_trot() -> ControllerParams {
    let mut p = tekken2_walk();
    p.preset = "tekken2-trot".into();
    p.upper.speed = 3.2749; // G5, tuned (paper 1.5–3.0)
    let cpg = p.cpg.as_mut().expect("tekken2-walk has a CPG");
    cpg.weights = Weights::girdle(-2.0, -0.57, -0.6726, 0.5491); // tuned: hind → fore and diagonal weights added
    cpg.oscillator.tau = 0.04; // tuned
    cpg.oscillator.tau_prime = 0.3715; // tuned
    cpg.responses.tonic_stretch.gain = 4.4629; // tuned
    // tuned: 11.29 with the feet under the trunk's sides; on the hip brackets' 175 mm stance (issue 7) 5.28, and
    // 6.66 since the search of session 12 scored the trot on flat ground without corrective stepping as well
    // (components/NOTEBOOK.md, "Why tekken2-trot lands late").
    cpg.responses.tonic_labyrinthine_roll.gain = 6.66;
    let reflex = p.reflex.as_mut().expect("tekken2-walk has reflexes");
    reflex.vestibulospinal_reflex.hip_gain = 0.8906; // tuned
    reflex.sideways_stepping.gain = 0.5002; // tuned
    // The corrective stepping references are a normal landing's posture (seed 001 eq. 8). Every landing of this
    // trot comes after its CPG has entered stance (the toe ≈ 9 cm up, the knee extending in C); without the reflex
    // on flat ground they touch down at the hip −0.83 ± 0.09, the knee 0.54 ± 0.12. The hip reference sits about a
    // standard deviation behind that (the knee's within it), so the reflex answers a leg swept back past a normal
    // landing without finding the ground, not every landing the trunk's roll delays (tuned with the gains above,
    // session 12).
    reflex.corrective_stepping.hip_reference = -0.9434; // tuned
    reflex.corrective_stepping.knee_reference = 0.5958; // tuned
    // Seed 001 eq. 6 as the paper runs it, released when the toe escapes; and (tuned) its 0.7 rad added to the swing
    // knee target where this gait's knee still lags it just after lift-off (E13). tekken2-walk keeps the literal
    // φ_stmbl for a fixed active time: released on escape it falls at 4.5 s of the default course (0.2 ms plant step).
    reflex.stumble_flexor_reflex.release_on_escape = true;
    reflex.stumble_flexor_reflex.from_swing_target = true;
    let sd = reflex
        .spring_damper
        .as_mut()
        .expect("tekken2-walk has a spring-damper");
    sd.d_gain = 0.28; // tuned
    sd.swing_height = 0.1514; // tuned; paper 0.155 m
    for (girdle, knee_c_target, knee_c_gain, hip_c_target) in [
        (&mut sd.fore, 0.466, 11.3328, -1.064),
        (&mut sd.hind, 0.3761, 29.926, -1.2006),
    ] {
        girdle.knee_c_target = knee_c_target; // tuned
        girdle.knee_c_gain = knee_c_gain; // tuned
        girdle.hip_c_target = hip_c_target; // tuned
        girdle.hip_c_gain.constant = p.upper.speed; // G5, as the speed command puts it
        girdle.hip_a_factor = 0.8983; // tuned
        girdle.hip_a_gain = 11.7349; // tuned
        girdle.hip_b_target = -0.0484; // tuned
        girdle.knee_ab_gain = 5.9788; // tuned
        girdle.yaw_gain = 2.3609; // tuned
    }
    p
}

/// Tekken2's trot on a lower stance, the default run's (posture P1 of components/NOTEBOOK.md, "Lowering tekken2-trot
/// to land when its CPG switches"): each girdle's stance (C) targets put by inverse kinematics at 0.20 m hip–toe,
/// nearer seed 001's landing posture (eq. 8: about 0.166 m) than tekken2-trot's 0.24 m, with the toe where
/// tekken2-trot ends its stance. Its swing then ends 4.7 cm above the ground instead of 9.3 and the feet land 30 ms
/// after the CPG's switch instead of 55. θ0 moves with the fore hip target (kept at −1.06 the trot falls within
/// 0.8 s; components/PROVENANCE.md, the provenance table) and the corrective stepping references with the landings they
/// stand for. Under the experiments' sensor noise it fell in none of 60 draws of the default course and none of 30
/// of 10 s on flat ground, where tekken2-trot fell in 33 and 9 (components/NOTEBOOK.md, "P1 and P2 against
/// tekken2-trot"). The experiment rows E13–E18 run it since session 17: on flat ground it is a clean trot and
/// tekken2-trot is not (components/NOTEBOOK.md, "The Tekken2 rows move to tekken2-low-trot").
fn tekken2_low_trot() -> ControllerParams {
    let mut p = tekken2_trot();
    p.preset = "tekken2-low-trot".into();
    // Its own gains since session 23, searched on session 18's corrected contact springs over the runs with each
    // mechanism (E13, E14, E15 and E17's first 20 s), E15's control and the default course, under one noise draw
    // each (components/NOTEBOOK.md, "tekken2-low-trot searched on the corrected plant (session 23)").
    p.upper.speed = 2.9687; // G5, tuned (paper 1.5–3.0)
    let cpg = p.cpg.as_mut().expect("tekken2-trot has a CPG");
    cpg.responses.tonic_stretch.theta0 = -1.561; // the fore C hip target's shift, −0.501, from −1.06
    cpg.responses.tonic_stretch.gain = 3.4046; // tuned; paper 3.0
    cpg.responses.tonic_labyrinthine_roll.gain = 8.1452; // tuned; paper 2.25
    cpg.oscillator.tau = 0.0369; // tuned; paper τ = 0.12·WSM ≈ 0.06
    cpg.oscillator.tau_prime = 0.3785; // tuned; paper (Tekken) 0.6
    let reflex = p.reflex.as_mut().expect("tekken2-trot has reflexes");
    // Tuned about this stance's normal landings (hip −1.30 / −1.21, knee 1.40 / 1.28; seed 001 eq. 8's meaning).
    // The pitch is read against the slope (2 s, some six strides), so a steady descent's landings are normal ones
    // (components/NOTEBOOK.md, "The corrective stepping reflex on a steady slope (session 28)"). The hip reference
    // is the one session 23 tuned, −1.3877, against eq. 8's whole pitch, moved by this trot's mean pitch on level
    // ground (+0.0525 rad), which the slope estimate now takes out.
    reflex.corrective_stepping.hip_reference = -1.335;
    reflex.corrective_stepping.knee_reference = 1.4696;
    reflex.corrective_stepping.slope_time = 2.0;
    reflex.vestibulospinal_reflex.hip_gain = 0.9509; // tuned; paper 1.0
    reflex.sideways_stepping.gain = 0.6542; // tuned; paper 0.9
    let sd = reflex
        .spring_damper
        .as_mut()
        .expect("tekken2-trot has a spring-damper");
    sd.d_gain = 0.2893; // tuned
    // By inverse kinematics: 0.20 m hip–toe, the toe at tekken2-trot's stance end (fore −0.021 m, hind −0.067 m).
    (sd.fore.hip_c_target, sd.fore.knee_c_target) = (-1.565, 1.305);
    (sd.hind.hip_c_target, sd.hind.knee_c_target) = (-1.702, 1.169);
    for girdle in [&mut sd.fore, &mut sd.hind] {
        girdle.hip_c_gain.constant = p.upper.speed; // G5, as the speed command puts it
    }
    p
}

fn owaki_walk() -> ControllerParams {
    ControllerParams {
        preset: "owaki-walk".into(),
        upper: UpperLevelParams {
            u0: 0.0,
            speed: 1.0,
            turn: 0.0,
        },
        vestibular: vestibular(false),
        cpg: None,
        reflex: None,
        phase: Some(PhaseParams::owaki()),
    }
}
