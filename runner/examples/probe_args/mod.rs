//! The command line the probes in this directory share: `--name VALUE` options, `--flag`s, a scenario file given
//! first or by `--scenario`, and the repeatable `--set KEY=VALUE` of `spinal run` (a scenario value or a
//! controller parameter, `Scenario::set_args`). Probes are tools for a person at a terminal: a value that does not
//! parse, a bad `--set` or a missing scenario ends the probe with a message naming it; options a probe does not
//! know are not checked.

// Each probe uses the part of this it needs.
#![allow(dead_code)]

use spinal_runner::{ClosedLoop, Override, Period, Scenario};
use std::str::FromStr;

pub struct ProbeArgs {
    args: Vec<String>,
}

impl ProbeArgs {
    pub fn from_env() -> ProbeArgs {
        ProbeArgs {
            args: std::env::args().collect(),
        }
    }

    /// The value after the first `name`.
    pub fn value(&self, name: &str) -> Option<&str> {
        self.all(name).into_iter().next()
    }

    /// Every value given after `name`, in order (a repeatable option).
    pub fn all(&self, name: &str) -> Vec<&str> {
        self.args
            .windows(2)
            .filter(|w| w[0] == name)
            .map(|w| w[1].as_str())
            .collect()
    }

    /// The value after `name` parsed, or `default` when it is absent.
    pub fn number<T: FromStr>(&self, name: &str, default: T) -> T {
        self.value(name).map_or(default, |s| {
            s.parse()
                .unwrap_or_else(|_| fail(&format!("{name} {s}: not a number")))
        })
    }

    /// Every `START..END` time or distance window given after `name` (a repeatable option).
    pub fn windows(&self, name: &str) -> Vec<(f64, f64)> {
        let bound = |w: &str, x: &str| {
            x.parse()
                .unwrap_or_else(|_| fail(&format!("{name} {w}: '{x}' is not a number")))
        };
        self.all(name)
            .into_iter()
            .map(|w| match w.split_once("..") {
                Some((a, b)) => (bound(w, a), bound(w, b)),
                None => fail(&format!("{name} {w}: expected START..END")),
            })
            .collect()
    }

    pub fn flag(&self, name: &str) -> bool {
        self.args.iter().any(|a| a == name)
    }

    /// The `k`-th argument (1 is the first after the program), when it is not an option.
    pub fn positional(&self, k: usize) -> Option<&str> {
        self.args
            .get(k)
            .map(String::as_str)
            .filter(|a| !a.starts_with("--"))
    }

    /// The `--set KEY=VALUE`s, parsed, for a probe that applies them to something other than a scenario.
    pub fn sets(&self) -> Vec<Override> {
        self.all("--set")
            .into_iter()
            .map(|s| Override::parse(s).unwrap_or_else(|e| fail(&format!("--set {e}"))))
            .collect()
    }

    /// The scenario at `path` with the `--set`s applied.
    pub fn scenario_at(&self, path: &str) -> Scenario {
        let mut scenario = Scenario::load(std::path::Path::new(path))
            .unwrap_or_else(|e| fail(&format!("{path}: {e}")));
        scenario
            .set_args(&self.all("--set"))
            .unwrap_or_else(|e| fail(&e));
        scenario
    }

    /// The scenario named by `--scenario FILE` or, failing that, by the first argument, with the `--set`s applied.
    pub fn scenario(&self) -> Scenario {
        let path = self
            .value("--scenario")
            .or_else(|| self.positional(1))
            .unwrap_or_else(|| fail("a scenario file (SCENARIO or --scenario FILE)"));
        self.scenario_at(path)
    }
}

pub fn fail(message: &str) -> ! {
    eprintln!("{}: {message}", std::env::args().next().unwrap_or_default());
    std::process::exit(2)
}

/// The scenario's phase-oscillator parameters (Owaki's), for the probes that read the oscillators.
pub fn phase_oscillators(scenario: &Scenario) -> spinal_controller::PhaseParams {
    scenario
        .controller_params()
        .unwrap_or_else(|e| fail(&format!("the scenario's controller: {e}")))
        .phase
        .unwrap_or_else(|| fail("a phase-oscillator preset (owaki-walk)"))
}

/// The hip angle's zero in the papers' frame against the encoder's (`reflex.geometry.hip_offset`; 0 without a
/// reflex layer): the probes print hips as the papers give them, θ = encoder + offset.
pub fn hip_offset(controller: &spinal_controller::Controller) -> f64 {
    controller
        .params()
        .reflex
        .as_ref()
        .map_or(0.0, |r| r.geometry.hip_offset)
}

/// One period of the loop; where the run stops on an error, a line says why and there is no period.
pub fn step(lp: &mut ClosedLoop) -> Option<Period> {
    lp.step().map_err(|e| println!("stopped: {e}")).ok()
}
