//! The paper experiments (DESIGN.md §6, E1–E22): each an ordinary scenario file plus an `[experiment]` table that
//! names the mechanism, the overrides that switch it off and the expected outcome of the run with it and the run
//! without it, as criteria (`criteria`) — in the file, not in code.
//!
//! ```toml
//! name = "E13 stumble on a 2 cm step"        # …the scenario as `spinal run` reads it…
//! robot = "tekken2"
//! preset = "tekken2-trot"
//! duration = 8.0
//!
//! [experiment]
//! id = "E13"
//! paper = "001"                               # the seed paper (../shared/seeds/INDEX.md)
//! mechanism = "flexor reflex on stumbling (seed 001 §3.4.1, eq. 6)"
//! paper_outcome = "the WSM was kept relatively high (0.4–0.5) while walking over a step"
//! reproduced = false                          # the row's known status; the test holds the run to it
//! why = "…what happens instead…"              # required while not reproduced
//! plots = ["gait"]                            # also "hildebrand"
//!
//! [experiment.without]                        # over the scenario, by dotted key (`Scenario::set`)
//! "reflex.stumble_flexor_reflex.enabled" = false
//!
//! [experiment.expect]
//! with = ["fell == false", "0.4 <= mean_wsm <= 0.5"]
//! without = ["fell == true"]
//! compare = ["with.stumbles < without.stumbles"]
//! ```
//!
//! [`run_all`] runs every experiment with and without its mechanism, all runs in parallel (rayon, like sweeps),
//! and gives one [`Row`] each: the outcomes, every criterion's verdict and whether the paper's outcome is
//! reproduced. A row is reproduced when every criterion holds and both runs went to their end (a run the plant
//! stopped, e.g. on divergence, shows nothing about the mechanism). [`Experiment::with_sets`] tries a change (a
//! candidate gain) on a row, its runs without and control derived again over it. Nothing here writes files.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::criteria::{Criterion, Run, Verdict, Window};
use crate::metrics::{MetricsAccumulator, RunMetrics};
use crate::overrides::{self, Override};
use crate::plot::{self, Figure};
use crate::{Scenario, Summary, run};
use spinal_plant::terrain::{Feature, TerrainSpec};
use spinal_plant::{ScenarioError, SensorNoise};

/// The plots an experiment can ask for.
pub const PLOTS: &[&str] = &["gait", "hildebrand"];

/// The `[experiment]` table as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Table {
    id: String,
    paper: String,
    mechanism: String,
    paper_outcome: String,
    reproduced: bool,
    #[serde(default)]
    why: Option<String>,
    #[serde(default = "default_plots")]
    plots: Vec<String>,
    without: serde_json::Map<String, serde_json::Value>,
    #[serde(default)]
    control: serde_json::Map<String, serde_json::Value>,
    expect: Expect,
}

fn default_plots() -> Vec<String> {
    vec!["gait".into()]
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Expect {
    #[serde(default)]
    with: Vec<String>,
    #[serde(default)]
    without: Vec<String>,
    #[serde(default)]
    compare: Vec<String>,
    #[serde(default)]
    control: Vec<String>,
}

/// One paper experiment, loaded and checked.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// `E1` … `E22`, as DESIGN.md §6 numbers them.
    pub id: String,
    /// The seed paper's number (`000` … `004`).
    pub paper: String,
    pub mechanism: String,
    /// What the paper reports, quoted.
    pub paper_outcome: String,
    /// The row's known status, as the file records it.
    pub recorded: bool,
    /// What happens while it is not reproduced.
    pub why: Option<String>,
    pub plots: Vec<String>,
    /// The run with the mechanism (the file's scenario) and without it (the overrides applied).
    pub with: Scenario,
    pub without: Scenario,
    /// The run without the mechanism where its situation does not arise (`[experiment.control]`, overrides over
    /// the run without: say, `"terrain.feature" = []`), when the file has one.
    pub control: Option<Scenario>,
    /// The overrides that switch the mechanism off, and those that make the control run of the run without, as
    /// written.
    pub switched_off: Vec<Override>,
    pub control_course: Vec<Override>,
    /// The criteria on the run with, the run without, and between the two.
    pub expect_with: Vec<Criterion>,
    pub expect_without: Vec<Criterion>,
    pub expect_control: Vec<Criterion>,
    pub compare: Vec<Criterion>,
    /// Where it came from, for errors.
    pub source: String,
}

impl Experiment {
    /// Reads an experiment file: the scenario (everything but `[experiment]`) as `Scenario::parse` reads it, then
    /// the table. Every fault names the file, the key and the reason.
    pub fn parse(text: &str, source: &str) -> Result<Experiment, ScenarioError> {
        let mut with = Scenario::parse(text, source)?;
        let table = with.experiment.take().ok_or_else(|| {
            ScenarioError::new(
                source,
                "experiment",
                "missing: an experiment file is a scenario with an [experiment] table",
            )
        })?;
        let t: Table = serde_path_to_error::deserialize(table).map_err(|e| {
            let path = e.path().to_string();
            let key = if path == "." {
                "experiment".to_string()
            } else {
                format!("experiment.{path}")
            };
            ScenarioError::new(source, key, e.into_inner().to_string())
        })?;
        let digits = t.id.strip_prefix('E').unwrap_or_default();
        if digits.is_empty()
            || digits.starts_with('0')
            || !digits.bytes().all(|b| b.is_ascii_digit())
        {
            return Err(ScenarioError::new(
                source,
                "experiment.id",
                format!("'{}' is not an id of DESIGN.md §6 (E1, E2, …)", t.id),
            ));
        }
        if !(t.paper.len() == 3 && t.paper.bytes().all(|b| b.is_ascii_digit())) {
            return Err(ScenarioError::new(
                source,
                "experiment.paper",
                format!("'{}' is not a seed number (000, 001, …)", t.paper),
            ));
        }
        let why = t.why.filter(|w| !w.trim().is_empty());
        if !t.reproduced && why.is_none() {
            return Err(ScenarioError::new(
                source,
                "experiment.why",
                "missing: a row that is not reproduced says what happens instead",
            ));
        }
        if let Some(p) = t.plots.iter().find(|p| !PLOTS.contains(&p.as_str())) {
            return Err(ScenarioError::new(
                source,
                "experiment.plots",
                format!("unknown plot '{p}' (known: {})", PLOTS.join(", ")),
            ));
        }
        let switched_off = overrides::flatten(&t.without);
        if switched_off.is_empty() {
            return Err(ScenarioError::new(
                source,
                "experiment.without",
                "empty: give the overrides that switch the mechanism off",
            ));
        }
        let control_course = overrides::flatten(&t.control);
        let (without, control) = derive_runs(&with, &switched_off, &control_course, source)?;
        let criteria = |list: &[String], run: Option<Run>, key: &str| {
            list.iter()
                .enumerate()
                .map(|(i, text)| {
                    Criterion::parse(text, run, with.duration).map_err(|reason| {
                        ScenarioError::new(
                            source,
                            format!("experiment.expect.{key}[{i}]"),
                            format!("'{text}': {reason}"),
                        )
                    })
                })
                .collect::<Result<Vec<_>, _>>()
        };
        let expect_with = criteria(&t.expect.with, Some(Run::With), "with")?;
        let expect_without = criteria(&t.expect.without, Some(Run::Without), "without")?;
        let expect_control = criteria(&t.expect.control, Some(Run::Control), "control")?;
        let compare = criteria(&t.expect.compare, None, "compare")?;
        let reads_control = expect_control
            .iter()
            .chain(&compare)
            .flat_map(|c| c.references())
            .any(|r| r.run == Run::Control);
        match (&control, reads_control) {
            (None, true) => {
                return Err(ScenarioError::new(
                    source,
                    "experiment.expect",
                    "a criterion reads the control run, and the file has no [experiment.control]",
                ));
            }
            (Some(_), false) => {
                return Err(ScenarioError::new(
                    source,
                    "experiment.control",
                    "no criterion reads the control run (give expect.control)",
                ));
            }
            _ => {}
        }
        if expect_with.is_empty() && expect_without.is_empty() && compare.is_empty() {
            return Err(ScenarioError::new(
                source,
                "experiment.expect",
                "empty: the expected outcome is the point of the file",
            ));
        }
        Ok(Experiment {
            id: t.id,
            paper: t.paper,
            mechanism: t.mechanism,
            paper_outcome: t.paper_outcome,
            recorded: t.reproduced,
            why,
            plots: t.plots,
            with,
            without,
            control,
            switched_off,
            control_course,
            expect_with,
            expect_without,
            expect_control,
            compare,
            source: source.to_string(),
        })
    }

    /// The experiment on a changed scenario: the `--set`s of `spinal experiments` (say, a candidate gain) applied
    /// to the run with, in order, and the runs without and the control derived again from it, so that the file's
    /// switch still turns the mechanism off over them. A set the row's scenario cannot take is an error naming
    /// the file and the key, and so is one that leaves nothing for the row's switch to turn off.
    pub fn with_sets(&self, sets: &[Override]) -> Result<Experiment, ScenarioError> {
        let mut with = self.with.clone();
        for o in sets {
            with.set(o).map_err(|e| {
                ScenarioError::new(
                    &self.source,
                    format!("--set {}", o.key),
                    format!("{}: {}", e.fault.key, e.fault.reason),
                )
            })?;
        }
        // The criteria were read against the file's duration; a shorter run must still reach their windows.
        if let Some((list, c)) = self.criteria().find(|(_, c)| {
            c.references()
                .iter()
                .any(|r| r.window.is_some_and(|w| w.end > with.duration))
        }) {
            return Err(ScenarioError::new(
                &self.source,
                "--set duration",
                format!(
                    "{} s ends before the window of the {list} criterion '{}'",
                    with.duration, c.text
                ),
            ));
        }
        let (without, control) = derive_runs(
            &with,
            &self.switched_off,
            &self.control_course,
            &self.source,
        )
        .map_err(|e| {
            let reason = format!("{} (over the --sets)", e.fault.reason);
            ScenarioError::new(&self.source, e.fault.key, reason)
        })?;
        Ok(Experiment {
            with,
            without,
            control,
            ..self.clone()
        })
    }

    pub fn load(path: &Path) -> Result<Experiment, ScenarioError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError::new(&source, "-", format!("cannot read: {e}")))?;
        Experiment::parse(&text, &source)
    }

    /// The number of the id (E7 → 7), for ordering and `--only`.
    pub fn number(&self) -> u32 {
        number_of(&self.id).expect("ids are checked on loading")
    }

    /// Every criterion with the list it is in (`with`, `without`, `control`, `compare`), in the file's order.
    fn criteria(&self) -> impl Iterator<Item = (&'static str, &Criterion)> + '_ {
        [
            ("with", &self.expect_with),
            ("without", &self.expect_without),
            ("control", &self.expect_control),
            ("compare", &self.compare),
        ]
        .into_iter()
        .flat_map(|(list, criteria)| criteria.iter().map(move |c| (list, c)))
    }

    /// The runs the experiment has: with, without and, when the file has one, the control run.
    pub fn runs(&self) -> Vec<(Run, &Scenario)> {
        let mut runs = vec![(Run::With, &self.with), (Run::Without, &self.without)];
        if let Some(control) = &self.control {
            runs.push((Run::Control, control));
        }
        runs
    }

    /// The windows each run's criteria read (without repeats).
    fn windows(&self, of: Run) -> Vec<Window> {
        let mut out: Vec<Window> = Vec::new();
        for r in self.criteria().flat_map(|(_, c)| c.references()) {
            if let Some(w) = r.window
                && r.run == of
                && !out.contains(&w)
            {
                out.push(w);
            }
        }
        out
    }
}

/// The run without the mechanism (the run with, its switch applied) and the control run (the run without, its
/// course applied), each override checked as the file's own.
fn derive_runs(
    with: &Scenario,
    switched_off: &[Override],
    control_course: &[Override],
    source: &str,
) -> Result<(Scenario, Option<Scenario>), ScenarioError> {
    let mut without = with.clone();
    for o in switched_off {
        without.set(o).map_err(|e| {
            let reason = if e.fault.key == o.key || e.fault.key == format!("controller.{}", o.key) {
                e.fault.reason
            } else {
                format!("{}: {}", e.fault.key, e.fault.reason)
            };
            ScenarioError::new(source, format!("experiment.without.{}", o.key), reason)
        })?;
    }
    // Overrides that only restate the preset's values switch nothing off.
    let bare = |s: &Scenario| Scenario {
        text: String::new(),
        controller: Default::default(),
        ..s.clone()
    };
    if bare(with) == bare(&without) && with.controller_params()? == without.controller_params()? {
        return Err(ScenarioError::new(
            source,
            "experiment.without",
            "changes nothing: every value given is already the scenario's",
        ));
    }
    let control = if control_course.is_empty() {
        None
    } else {
        let mut control = without.clone();
        for o in control_course {
            control.set(o).map_err(|e| {
                ScenarioError::new(
                    source,
                    format!("experiment.control.{}", o.key),
                    e.fault.reason,
                )
            })?;
        }
        Some(control)
    };
    Ok((without, control))
}

/// `E7`, `e07` or `7` → 7.
pub fn number_of(id: &str) -> Option<u32> {
    let digits = id.trim().trim_start_matches(['E', 'e']);
    digits.parse().ok().filter(|n| *n > 0)
}

/// The experiment files of a directory (`E*.toml`), loaded and ordered by number; two files with one id are an
/// error.
pub fn load_dir(dir: &Path) -> Result<Vec<Experiment>, ScenarioError> {
    let source = dir.display().to_string();
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| ScenarioError::new(&source, "-", format!("cannot read the directory: {e}")))?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| x == "toml")
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with('E'))
        })
        .collect();
    paths.sort();
    let mut out: Vec<Experiment> = paths
        .iter()
        .map(|p| Experiment::load(p))
        .collect::<Result<_, _>>()?;
    out.sort_by_key(Experiment::number);
    if let Some(w) = out.windows(2).find(|w| w[0].number() == w[1].number()) {
        return Err(ScenarioError::new(
            &w[1].source,
            "experiment.id",
            format!("{} is also the id of {}", w[1].id, w[0].source),
        ));
    }
    Ok(out)
}

/// The experiments whose ids are in `only` (`E10,E15` or `10,15`); every id asked for must exist.
pub fn select(experiments: Vec<Experiment>, only: &[String]) -> Result<Vec<Experiment>, String> {
    if only.is_empty() {
        return Ok(experiments);
    }
    let wanted: Vec<u32> = only
        .iter()
        .map(|id| number_of(id).ok_or_else(|| format!("--only: '{id}' is not an experiment id")))
        .collect::<Result<_, _>>()?;
    if let Some(missing) = wanted
        .iter()
        .find(|n| !experiments.iter().any(|e| e.number() == **n))
    {
        return Err(format!("--only: there is no experiment E{missing}"));
    }
    Ok(experiments
        .into_iter()
        .filter(|e| wanted.contains(&e.number()))
        .collect())
}

/// One run of an experiment: its summary and the figures over the windows its criteria read.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    pub summary: Summary,
    #[serde(skip)]
    windows: Vec<(Window, RunMetrics)>,
}

/// The two runs of an experiment.
#[derive(Clone, Debug, Serialize)]
pub struct Runs {
    pub with: Outcome,
    pub without: Outcome,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control: Option<Outcome>,
}

impl Outcome {
    fn metrics(&self, window: Option<Window>) -> RunMetrics {
        match window {
            None => self.summary.metrics.clone(),
            // A window the run never reached (it stopped before) reads as an empty run; the row is then not
            // reproduced anyway, since the run stopped.
            Some(w) => self
                .windows
                .iter()
                .find(|(x, _)| *x == w)
                .map(|(_, m)| m.clone())
                .unwrap_or_default(),
        }
    }

    /// A short account: how far, how fast, in which gait, or when it fell or stopped.
    pub fn describe(&self) -> String {
        let s = &self.summary;
        let m = &s.metrics;
        let travel = format!(
            "{:.2} m, {:.2} m/s, {}",
            m.distance,
            m.mean_speed,
            m.gait.name()
        );
        match (&s.stopped, m.fell_at) {
            // The plant's reasons run long; the first clause says what (the JSON rows keep the whole summary).
            (Some(reason), _) => {
                let what = reason.split(" (").next().unwrap_or(reason);
                format!("stopped at {:.2} s ({what}); {travel}", s.duration)
            }
            (None, Some(t)) => format!("fell at {t:.2} s; {travel}"),
            (None, None) => format!("no fall; {travel}"),
        }
    }
}

/// Runs a scenario once, with accumulators for the windows.
pub fn run_with_windows(scenario: &Scenario, windows: &[Window]) -> Result<Outcome, String> {
    let mut accumulators: Vec<Option<MetricsAccumulator>> = windows.iter().map(|_| None).collect();
    let summary = run(scenario, |p, plant| {
        let t = p.truth.time;
        for (w, acc) in windows.iter().zip(accumulators.iter_mut()) {
            if w.start <= t && t < w.end {
                acc.get_or_insert_with(|| MetricsAccumulator::new(plant, scenario.control_period))
                    .add(&p);
            }
        }
    })
    .map_err(|e| e.to_string())?;
    Ok(Outcome {
        summary,
        windows: windows
            .iter()
            .zip(accumulators)
            .filter_map(|(w, acc)| Some((*w, acc?.finish())))
            .collect(),
    })
}

/// One line of the reproduction table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub id: String,
    pub paper: String,
    pub robot: String,
    pub terrain: String,
    pub mechanism: String,
    pub paper_outcome: String,
    /// The overrides that switch the mechanism off, `key = value`.
    pub without_overrides: Vec<String>,
    pub with: String,
    pub without: String,
    /// Every criterion, in the file's order (with, without, compare), with the figures it read.
    pub verdicts: Vec<Verdict>,
    /// Every criterion holds and both runs reached their end.
    pub reproduced: bool,
    /// The status the file records, and why it is not reproduced.
    pub recorded: bool,
    pub why: Option<String>,
    /// Both runs' summaries (every figure of `spinal run --summary`).
    pub runs: Option<Runs>,
    /// A run that could not start (setup error).
    pub error: Option<String>,
    /// How the row fares under sensor noise ([`noise_draws`]), when asked.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_draws: Option<NoiseDraws>,
    #[serde(skip)]
    pub plots: Vec<String>,
}

/// A row run again under draws of [`DRAW_NOISE`] (each pair with and without on its own seed): what happened in
/// each draw, and so how many reproduce.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NoiseDraws {
    pub each: Vec<Draw>,
}

/// One noise draw of a row: its seed, the runs in a few words and what failed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Draw {
    pub seed: u64,
    pub reproduced: bool,
    pub with: String,
    pub without: String,
    pub failed: Vec<Failure>,
}

/// Something that keeps a row from reproducing: a criterion (`list: criterion`, as `without: fell == true`) with
/// the figures it read, or a run that could not start or stopped early.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Failure {
    pub what: String,
    pub shown: String,
}

impl NoiseDraws {
    /// How many draws reproduce the row.
    pub fn reproduced(&self) -> usize {
        self.each.iter().filter(|d| d.reproduced).count()
    }

    /// The criteria that failed in the draws, most often first, as `(list: criterion, draws)`; a run that stopped
    /// counts as `a run stopped`.
    pub fn failures(&self) -> Vec<(String, usize)> {
        let mut counts: Vec<(String, usize)> = Vec::new();
        for f in self.each.iter().flat_map(|d| &d.failed) {
            match counts.iter_mut().find(|(what, _)| *what == f.what) {
                Some((_, n)) => *n += 1,
                None => counts.push((f.what.clone(), 1)),
            }
        }
        counts.sort_by_key(|(_, n)| std::cmp::Reverse(*n));
        counts
    }
}

impl Row {
    fn new(e: &Experiment, result: Result<Runs, String>) -> Row {
        let mut row = Row {
            id: e.id.clone(),
            paper: e.paper.clone(),
            robot: e.with.robot.clone(),
            terrain: describe_terrain(&e.with.terrain),
            mechanism: e.mechanism.clone(),
            paper_outcome: e.paper_outcome.clone(),
            without_overrides: e
                .switched_off
                .iter()
                .map(|o| format!("{} = {}", o.key, o.value))
                .collect(),
            with: String::new(),
            without: String::new(),
            verdicts: Vec::new(),
            reproduced: false,
            recorded: e.recorded,
            why: e.why.clone(),
            runs: None,
            error: None,
            noise_draws: None,
            plots: e.plots.clone(),
        };
        match result {
            Err(reason) => {
                row.with = "could not run".into();
                row.without = "could not run".into();
                row.error = Some(reason);
            }
            Ok(runs) => {
                let metrics = |run: Run, window: Option<Window>| match run {
                    Run::With => runs.with.metrics(window),
                    Run::Without => runs.without.metrics(window),
                    Run::Control => runs
                        .control
                        .as_ref()
                        .map(|c| c.metrics(window))
                        .unwrap_or_default(),
                };
                row.verdicts = e
                    .criteria()
                    .map(|(list, c)| Verdict {
                        criterion: format!("{list}: {}", c.text),
                        ..c.evaluate(&metrics)
                    })
                    .collect();
                // On a course with features both runs must meet one: a run that went beside its obstacle ran on
                // plain ground, and its outcome says nothing of the mechanism (session 12: E11 passed for an hour
                // on a box its walk went beside).
                let course = &e.with.terrain;
                if !course.features.is_empty() {
                    for (run, o) in [(Run::With, &runs.with), (Run::Without, &runs.without)] {
                        row.verdicts
                            .push(met_its_course(run, &o.summary.metrics, course));
                    }
                }
                let complete = [Some(&runs.with), Some(&runs.without), runs.control.as_ref()]
                    .into_iter()
                    .flatten()
                    .all(|o| o.summary.stopped.is_none());
                row.reproduced = complete && row.verdicts.iter().all(|v| v.holds);
                row.with = runs.with.describe();
                row.without = runs.without.describe();
                if let Some(control) = &runs.control {
                    let course: Vec<String> = e
                        .control_course
                        .iter()
                        .map(|o| format!("{} = {}", o.key, o.value))
                        .collect();
                    row.without +=
                        &format!("; control ({}): {}", course.join(", "), control.describe());
                }
                row.runs = Some(runs);
            }
        }
        row
    }

    /// What keeps the row from reproducing: each failed criterion, and each run that could not start or stopped.
    pub fn failures(&self) -> Vec<Failure> {
        let failure = |what: &str, shown: &str| Failure {
            what: what.into(),
            shown: shown.into(),
        };
        if let Some(e) = &self.error {
            return vec![failure("a run could not start", e)];
        }
        let mut out: Vec<Failure> = self
            .verdicts
            .iter()
            .filter(|v| !v.holds)
            .map(|v| failure(&v.criterion, &v.shown))
            .collect();
        if let Some(r) = &self.runs {
            let runs = [Some(&r.with), Some(&r.without), r.control.as_ref()];
            for why in runs
                .into_iter()
                .flatten()
                .filter_map(|o| o.summary.stopped.as_ref())
            {
                out.push(failure("a run stopped", why));
            }
        }
        out
    }

    /// The row's plots, as (file stem, figure): the gait diagram of each run, and the Hildebrand diagram of the
    /// two when the experiment asks for it.
    pub fn figures(&self) -> Vec<(String, Figure)> {
        let Some(Runs { with, without, .. }) = &self.runs else {
            return Vec::new();
        };
        let mut out = Vec::new();
        let runs = [("with", with), ("without", without)];
        if self.plots.iter().any(|p| p == "gait") {
            for (name, o) in runs {
                let title = format!("{}, {name}", o.summary.scenario);
                out.push((
                    format!("{}-{name}-gait", self.id),
                    plot::gait_diagram(&o.summary.stances, o.summary.duration, &title),
                ));
            }
        }
        if self.plots.iter().any(|p| p == "hildebrand") {
            let points: Vec<(f64, f64)> = runs
                .iter()
                .filter_map(|(_, o)| {
                    let m = &o.summary.metrics;
                    Some((m.mean_duty?, m.diagonality?))
                })
                .collect();
            let title = format!("{}: Hildebrand, with and without", self.id);
            out.push((
                format!("{}-hildebrand", self.id),
                plot::hildebrand(&title, &points),
            ));
        }
        out
    }
}

/// Every experiment with and without its mechanism, the runs in parallel; `done` after each run.
pub fn run_all(experiments: &[Experiment], done: impl Fn() + Sync) -> Vec<Row> {
    let jobs: Vec<(usize, Run, &Scenario)> = experiments
        .iter()
        .enumerate()
        .flat_map(|(i, e)| e.runs().into_iter().map(move |(run, s)| (i, run, s)))
        .collect();
    let outcomes: Vec<(usize, Run, Result<Outcome, String>)> = jobs
        .par_iter()
        .map(|&(i, which, scenario)| {
            let e = &experiments[i];
            let out = run_with_windows(scenario, &e.windows(which))
                .map_err(|reason| format!("{} {}: {reason}", e.id, which.name()));
            done();
            (i, which, out)
        })
        .collect();
    experiments
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let mut mine = outcomes.iter().filter(|(j, _, _)| *j == i);
            let mut take = |want: Run| -> Option<Result<Outcome, String>> {
                mine.find(|(_, run, _)| *run == want)
                    .map(|(_, _, o)| o.clone())
            };
            let (with, without) = (take(Run::With), take(Run::Without));
            let control = e.control.as_ref().and_then(|_| take(Run::Control));
            let runs = (|| {
                Ok(Runs {
                    with: with.expect("a run with")?,
                    without: without.expect("a run without")?,
                    control: control.transpose()?,
                })
            })();
            Row::new(e, runs)
        })
        .collect()
}

/// The sensor noise a row's robustness is read under (standard deviations: joint angles, rad; gyro, rad/s), well
/// below a real robot's: a quarter of a 4096-count encoder's quantization noise (its step 1.5e-3 rad / √12), about
/// a fifth of a MEMS gyro's over a 1 kHz band (≈ 3e-3 rad/s). A row that reproduces in its one exact run but not
/// under this holds by that run's draw, not by its mechanism: README.md ("Paper experiments") keeps how many draws
/// each row holds in.
pub const DRAW_NOISE: SensorNoise = SensorNoise {
    joint_angle: 1e-4,
    joint_rate: 0.0,
    gyro: 5e-4,
    inclinometer: 0.0,
    foot_load: 0.0,
    seed: 0,
};

impl Scenario {
    /// The scenario under noise draw `seed`: run on that seed, with its own sensor noise where it has one (E19–E22's
    /// foot-load noise) and [`DRAW_NOISE`] where it has none.
    pub fn noise_draw(&self, seed: u64) -> Scenario {
        let mut s = self.clone();
        s.seed = Some(seed);
        let noiseless = SensorNoise {
            seed: s.plant.noise.seed,
            ..SensorNoise::default()
        };
        if s.plant.noise == noiseless {
            s.plant.noise = SensorNoise {
                seed: s.plant.noise.seed,
                ..DRAW_NOISE
            };
        }
        s
    }
}

impl Experiment {
    /// The experiment under draw `seed`: each of its runs under [`Scenario::noise_draw`].
    pub fn perturbed(&self, seed: u64) -> Experiment {
        let mut e = self.clone();
        for s in [&mut e.with, &mut e.without]
            .into_iter()
            .chain(e.control.as_mut())
        {
            *s = s.noise_draw(seed);
        }
        e
    }
}

/// Each row's experiment run again under draws 1..=`draws` of the sensor noise ([`Experiment::perturbed`]), all
/// runs in parallel; records in each row how many reproduce. `done` after each run.
pub fn noise_draws(
    experiments: &[Experiment],
    rows: &mut [Row],
    draws: u64,
    done: impl Fn() + Sync,
) {
    let perturbed: Vec<Experiment> = experiments
        .iter()
        .flat_map(|e| (1..=draws).map(|seed| e.perturbed(seed)))
        .collect();
    let drawn = run_all(&perturbed, done);
    for (row, of_row) in rows.iter_mut().zip(drawn.chunks(draws.max(1) as usize)) {
        let each: Vec<Draw> = of_row
            .iter()
            .zip(1..)
            .map(|(r, seed)| Draw {
                seed,
                reproduced: r.reproduced,
                with: r.with.clone(),
                without: r.without.clone(),
                failed: r.failures(),
            })
            .collect();
        row.noise_draws = Some(NoiseDraws { each });
    }
}

/// The check every run on a course with features gets: it touched one of them.
fn met_its_course(run: Run, m: &RunMetrics, course: &TerrainSpec) -> Verdict {
    let name = run.name();
    let (holds, shown) = match m.feature_met {
        Some(met) => (
            true,
            format!(
                "{name} met the {} at {:.2} s",
                describe_feature(&course.features[met.feature]),
                met.at
            ),
        ),
        None => (
            false,
            format!("{name} never touched a terrain feature: it ran on plain ground"),
        ),
    };
    Verdict {
        criterion: format!("{name}: meets its course"),
        holds,
        shown,
    }
}

/// One feature in a few words: `box 20 mm × 40 mm at 0.98 m`, `step up 30 mm at 0.25 m`, …
pub fn describe_feature(f: &Feature) -> String {
    let mm = |m: f64| format!("{:.0} mm", m * 1000.0);
    match f {
        Feature::Step { at, height } if *height >= 0.0 => {
            format!("step up {} at {at:.2} m", mm(*height))
        }
        Feature::Step { at, height } => format!("step down {} at {at:.2} m", mm(-height)),
        Feature::Slope {
            start, pitch_deg, ..
        } => format!("slope {pitch_deg}° from {start:.2} m"),
        Feature::Bump { at, height, .. } => format!("bump {} at {at:.2} m", mm(*height)),
        Feature::Box { center, size } => format!(
            "box {} × {} at {:.2} m",
            mm(size[2]),
            mm(size[0]),
            center[0] - size[0] / 2.0
        ),
        Feature::Pebbles { max_size, .. } => format!("pebbles to {}", mm(*max_size)),
        Feature::Hc { max_height, .. } => format!("HC terrain to {}", mm(*max_height)),
        Feature::Heightfield { .. } => "heightfield".to_string(),
    }
}

/// The terrain in a few words: `flat`, `box 30 mm at 1.00 m`, `slope 12° from 0.50 m`, …
pub fn describe_terrain(t: &TerrainSpec) -> String {
    let mut parts = Vec::new();
    if t.ground.pitch_deg != 0.0 {
        parts.push(format!("ground pitch {}°", t.ground.pitch_deg));
    }
    if t.ground.roll_deg != 0.0 {
        parts.push(format!("side slope {}° (right down)", t.ground.roll_deg));
    }
    parts.extend(t.features.iter().map(describe_feature));
    if parts.is_empty() {
        "flat".into()
    } else {
        parts.join(", ")
    }
}

/// Text as one Markdown table cell.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The reproduction table as Markdown: one row per experiment.
pub fn table(rows: &[Row]) -> String {
    let mut out = String::from(
        "| id | seed | robot | terrain | mechanism (off: overrides) | with | without | figures | reproduced |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let figures: Vec<String> = r
            .verdicts
            .iter()
            .map(|v| format!("{} {}", if v.holds { "✓" } else { "✗" }, v.shown))
            .collect();
        let figures = match &r.error {
            Some(e) => e.clone(),
            None => figures.join("; "),
        };
        let status = match (r.reproduced, r.reproduced == r.recorded) {
            (true, true) => "yes".to_string(),
            (false, true) => "no".to_string(),
            (now, false) => format!(
                "{} (the file records {}: update it)",
                if now { "yes" } else { "no" },
                if r.recorded { "yes" } else { "no" }
            ),
        };
        out += &format!(
            "| {} | {} | {} | {} | {} (off: {}) | {} | {} | {} | {} |\n",
            cell(&r.id),
            cell(&r.paper),
            cell(&r.robot),
            cell(&r.terrain),
            cell(&r.mechanism),
            cell(&r.without_overrides.join(", ")),
            cell(&r.with),
            cell(&r.without),
            cell(&figures),
            status
        );
    }
    out
}

/// The rows' results under sensor noise ([`noise_draws`]), one Markdown line per row that has them.
pub fn noise_table(rows: &[Row]) -> String {
    let mut out = format!(
        "| id | reproduced | under sensor noise ({:e} rad, {:e} rad/s) | what fails in the draws (in how many) |\n\
         |---|---|---|---|\n",
        DRAW_NOISE.joint_angle, DRAW_NOISE.gyro
    );
    for r in rows {
        if let Some(d) = &r.noise_draws {
            let exact = if r.reproduced { "yes" } else { "no" };
            let fails: Vec<String> = d
                .failures()
                .iter()
                .map(|(what, n)| format!("{what} ({n})"))
                .collect();
            out += &format!(
                "| {} | {exact} | {} of {} | {} |\n",
                r.id,
                d.reproduced(),
                d.each.len(),
                cell(&fails.join("; "))
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "t"
robot = "tekken2"
preset = "tekken2-trot"
duration = 0.3

[experiment]
id = "E13"
paper = "001"
mechanism = "flexor reflex on stumbling"
paper_outcome = "WSM 0.4–0.5"
reproduced = false
why = "falls"

[experiment.without]
"reflex.stumble_flexor_reflex.enabled" = false

[experiment.expect]
with = ["fell == false", "distance@0.1..0.3 > -1"]
without = ["fell == false"]
compare = ["with.stumbles <= without.stumbles"]
"#;

    fn fails(from: &str, to: &str) -> ScenarioError {
        assert!(GOOD.contains(from), "{from}");
        Experiment::parse(&GOOD.replacen(from, to, 1), "x.toml").unwrap_err()
    }

    #[test]
    fn an_experiment_file_is_a_scenario_and_its_table() {
        let e = Experiment::parse(GOOD, "x.toml").unwrap();
        assert_eq!(
            (e.id.as_str(), e.number(), e.paper.as_str()),
            ("E13", 13, "001")
        );
        let stumble_reflex = |s: &Scenario| {
            let reflex = s.controller_params().unwrap().reflex.unwrap();
            reflex.stumble_flexor_reflex.enabled
        };
        assert!(stumble_reflex(&e.with) && !stumble_reflex(&e.without));
        assert_eq!(
            e.windows(Run::With),
            vec![Window {
                start: 0.1,
                end: 0.3
            }]
        );
        assert!(e.windows(Run::Without).is_empty());
        assert!(
            e.with.text.contains("[experiment]"),
            "the trace keeps the whole file"
        );
    }

    #[test]
    fn faults_name_the_file_the_key_and_the_reason() {
        let e = fails("\"fell == false\", ", "\"fel == false\", ");
        assert_eq!(
            (e.file.as_str(), e.fault.key.as_str()),
            ("x.toml", "experiment.expect.with[0]")
        );
        assert!(
            e.fault
                .reason
                .contains("'fel == false': unknown figure 'fel'"),
            "{e}"
        );
        let e = fails("compare = [\"with.stumbles", "compare = [\"stumbles");
        assert_eq!(e.fault.key, "experiment.expect.compare[0]");
        let e = fails(
            "stumble_flexor_reflex.enabled\"",
            "stumble_flexor_reflex.enabld\"",
        );
        assert_eq!(
            e.fault.key,
            "experiment.without.reflex.stumble_flexor_reflex.enabld"
        );
        assert!(e.fault.reason.contains("no 'enabld'"), "{e}");
        let e = fails(
            "= false\n\n[experiment.expect]",
            "= true\n\n[experiment.expect]",
        );
        assert_eq!(e.fault.key, "experiment.without");
        assert!(e.fault.reason.contains("changes nothing"), "{e}");
        let e = fails("why = \"falls\"\n", "");
        assert_eq!(e.fault.key, "experiment.why");
        let e = fails("id = \"E13\"", "id = \"13\"");
        assert_eq!(e.fault.key, "experiment.id");
        let e = fails("paper = \"001\"", "paper = \"1\"");
        assert_eq!(e.fault.key, "experiment.paper");
        let e = fails("reproduced = false", "reproduced = false\nplot = 1");
        assert_eq!(e.fault.key, "experiment.plot");
        assert!(e.fault.reason.contains("unknown field `plot`"), "{e}");
        let e = fails(
            "reproduced = false",
            "reproduced = false\nplots = [\"bode\"]",
        );
        assert_eq!(e.fault.key, "experiment.plots");
        let e = fails("0.1..0.3", "0.1..0.4");
        assert!(e.fault.reason.contains("window"), "{e}");
        let e = fails("[experiment]", "[experimnt]");
        assert_eq!(e.fault.key, "experimnt", "{e}");
        let scenario_alone = &GOOD[..GOOD.find("[experiment]").unwrap()];
        let e = Experiment::parse(scenario_alone, "x.toml").unwrap_err();
        assert_eq!(e.fault.key, "experiment");
        assert!(e.fault.reason.contains("missing"), "{e}");
        assert!(
            Scenario::parse(GOOD, "x.toml").is_ok(),
            "the file runs alone as a scenario"
        );
        let e = fails("duration = 0.3", "duration = 0.3\ndurtion = 1");
        assert_eq!(
            e.fault.key, "durtion",
            "the scenario part is checked as a scenario"
        );
    }

    #[test]
    fn a_set_changes_every_run_and_the_file_still_switches_the_mechanism_off() {
        let with_control = GOOD
            .replacen(
                "[experiment.expect]",
                "[experiment.control]\nduration = 0.2\n\n[experiment.expect]",
                1,
            )
            .replacen(
                "compare = [",
                "control = [\"fell == false\"]\ncompare = [",
                1,
            );
        let e = Experiment::parse(&with_control, "x.toml").unwrap();
        let set = |arg: &str| Override::parse(arg).unwrap();
        let tried = e
            .with_sets(&[set("upper.speed=2.5"), set("duration=0.35")])
            .unwrap();
        let params = |s: &Scenario| s.controller_params().unwrap();
        for run in [&tried.with, &tried.without] {
            assert_eq!(params(run).upper.speed, 2.5);
            assert_eq!(run.duration, 0.35);
        }
        // The control keeps its own course over the set, and the run without its switch.
        let control = tried.control.as_ref().expect("a control run");
        assert_eq!((control.duration, params(control).upper.speed), (0.2, 2.5));
        let stumble_reflex = |s: &Scenario| params(s).reflex.unwrap().stumble_flexor_reflex.enabled;
        assert!(stumble_reflex(&tried.with) && !stumble_reflex(&tried.without));
        assert_eq!(params(&e.with).upper.speed, params(&e.without).upper.speed);
        assert_ne!(
            params(&e.with).upper.speed,
            2.5,
            "the original is left as it was"
        );
        // A set that switches the mechanism off in the run with leaves the file's switch nothing to do.
        let off = e
            .with_sets(&[set("reflex.stumble_flexor_reflex.enabled=false")])
            .unwrap_err();
        assert_eq!(
            (off.file.as_str(), off.fault.key.as_str()),
            ("x.toml", "experiment.without")
        );
        assert!(off.fault.reason.contains("over the --sets"), "{off}");
        // A key the robot's controller lacks names the file and the set.
        let unknown = e.with_sets(&[set("reflex.oscillator_torque.hip_gain=1")]);
        let unknown = unknown.unwrap_err();
        assert_eq!(unknown.fault.key, "--set reflex.oscillator_torque.hip_gain");
        assert!(
            unknown.fault.reason.contains("oscillator_torque"),
            "{unknown}"
        );
        // A run too short for a criterion's window is refused, not read as an empty window.
        let short = e.with_sets(&[set("duration=0.2")]).unwrap_err();
        assert_eq!(short.fault.key, "--set duration");
        assert!(short.fault.reason.contains("distance@0.1..0.3"), "{short}");
    }

    #[test]
    fn a_control_run_is_the_run_without_on_its_own_course_and_is_read_by_its_criteria() {
        let with_control = GOOD
            .replacen(
                "[experiment.expect]",
                "[experiment.control]\nduration = 0.2\n\n[experiment.expect]",
                1,
            )
            .replacen(
                "without = [\"fell == false\"]",
                "without = [\"fell == false\"]\ncontrol = [\"fell == false\", \"distance > 5\"]",
                1,
            );
        let e = Experiment::parse(&with_control, "x.toml").unwrap();
        let control = e.control.as_ref().expect("a control run");
        assert_eq!(control.duration, 0.2);
        assert_eq!(
            control.controller_params().unwrap(),
            e.without.controller_params().unwrap()
        );
        assert_eq!(e.runs().len(), 3);
        assert_eq!(e.perturbed(2).control.unwrap().seed, Some(2));
        let row = &run_all(std::slice::from_ref(&e), || {})[0];
        // The control's own criteria decide: 0.2 s of standing goes nowhere near 5 m.
        let far = row
            .verdicts
            .iter()
            .find(|v| v.shown.ends_with("> 5"))
            .expect("the control's distance criterion");
        assert!(!far.holds, "{far:?}");
        assert!(!row.reproduced, "{:?}", row.verdicts);
        assert!(
            row.without.contains("control (duration = 0.2)"),
            "{}",
            row.without
        );
        assert!(row.runs.as_ref().unwrap().control.is_some());
        // A control without criteria, or criteria on a control that is not there, is an error naming the key.
        let bare = GOOD.replacen(
            "[experiment.expect]",
            "[experiment.control]\nduration = 0.2\n\n[experiment.expect]",
            1,
        );
        assert_eq!(
            Experiment::parse(&bare, "x.toml").unwrap_err().fault.key,
            "experiment.control"
        );
        let orphan = GOOD.replacen(
            "without = [\"fell == false\"]",
            "without = [\"fell == false\"]\ncontrol = [\"fell == false\"]",
            1,
        );
        assert_eq!(
            Experiment::parse(&orphan, "x.toml").unwrap_err().fault.key,
            "experiment.expect"
        );
    }

    #[test]
    fn a_run_that_never_touches_its_course_does_not_reproduce() {
        let on = |feature: &str| {
            let text = GOOD.replacen("[experiment]", &format!("{feature}\n\n[experiment]"), 1);
            let e = Experiment::parse(&text, "x.toml").unwrap();
            run_all(std::slice::from_ref(&e), || {}).remove(0)
        };
        let checks = |row: &Row| -> Vec<Verdict> {
            row.verdicts
                .iter()
                .filter(|v| v.criterion.ends_with(": meets its course"))
                .cloned()
                .collect()
        };
        // Standing for 0.3 s, 5 m short of a box: its own criteria hold, the course's check does not.
        let beside = on(
            "[[terrain.feature]]\nkind = \"box\"\ncenter = [5.0, 0.0, 0.01]\nsize = [0.04, 1.0, 0.02]",
        );
        let [with, without] = &checks(&beside)[..] else {
            panic!("one check per run: {:?}", beside.verdicts)
        };
        assert!(!with.holds && !without.holds, "{with:?} {without:?}");
        assert_eq!(
            with.shown,
            "with never touched a terrain feature: it ran on plain ground"
        );
        assert!(!beside.reproduced, "{:?}", beside.verdicts);
        // On a step down 1 mm behind it, every foot stands on the feature from the start.
        let on_it = on("[[terrain.feature]]\nkind = \"step\"\nat = -10.0\nheight = -0.001");
        let met = checks(&on_it);
        assert!(met.iter().all(|v| v.holds), "{met:?}");
        assert!(
            met[0]
                .shown
                .starts_with("with met the step down 1 mm at -10.00 m at 0.0"),
            "{met:?}"
        );
        assert!(on_it.reproduced, "{:?}", on_it.verdicts);
        // Flat ground has no course to meet.
        assert!(checks(&on("")).is_empty());
    }

    #[test]
    fn a_draw_perturbs_both_runs_with_its_own_seed() {
        let e = Experiment::parse(GOOD, "x.toml").unwrap();
        assert_eq!(e.with.plant.noise, SensorNoise::default());
        let d = e.perturbed(3);
        for s in [&d.with, &d.without] {
            assert_eq!(s.seed, Some(3));
            assert_eq!(
                s.plant_config().noise,
                SensorNoise {
                    seed: 3,
                    ..DRAW_NOISE
                }
            );
        }
        assert_ne!(e.perturbed(4).with.plant_config().noise.seed, 3);
        // A scenario's own noise is kept, only re-seeded.
        let noisy = GOOD.replacen(
            "duration = 0.3",
            "duration = 0.3\n\n[plant.noise]\nfoot_load = 0.2",
            1,
        );
        let d = Experiment::parse(&noisy, "x.toml").unwrap().perturbed(5);
        let noise = d.without.plant_config().noise;
        assert_eq!(
            (noise.foot_load, noise.joint_angle, noise.seed),
            (0.2, 0.0, 5)
        );
        // And the draws are counted per row.
        let mut rows = run_all(std::slice::from_ref(&e), || {});
        noise_draws(std::slice::from_ref(&e), &mut rows, 2, || {});
        let counted = rows[0].noise_draws.clone().unwrap();
        assert_eq!(counted.each.len(), 2);
        assert_eq!((counted.each[0].seed, counted.each[1].seed), (1, 2));
        // A draw that fails says what failed, and the table tallies it.
        for d in &counted.each {
            assert_eq!(d.reproduced, d.failed.is_empty(), "{d:?}");
        }
        let tallied: usize = counted.failures().iter().map(|(_, n)| n).sum();
        assert_eq!(
            tallied,
            counted.each.iter().map(|d| d.failed.len()).sum::<usize>()
        );
        assert!(noise_table(&rows).contains("| E13 |"));
        // A criterion that fails in every draw is named with its list and counted once per draw.
        let standing_falls = GOOD.replacen(
            "without = [\"fell == false\"]",
            "without = [\"fell == true\"]",
            1,
        );
        let e = Experiment::parse(&standing_falls, "x.toml").unwrap();
        let mut rows = run_all(std::slice::from_ref(&e), || {});
        noise_draws(std::slice::from_ref(&e), &mut rows, 2, || {});
        let counted = rows[0].noise_draws.clone().unwrap();
        assert_eq!(counted.reproduced(), 0);
        assert_eq!(
            counted.each[0].failed,
            [Failure {
                what: "without: fell == true".into(),
                shown: "fell=false == true".into()
            }]
        );
        assert_eq!(
            counted.failures(),
            [("without: fell == true".to_string(), 2)]
        );
        assert!(
            noise_table(&rows).contains("| 0 of 2 | without: fell == true (2) |"),
            "{}",
            noise_table(&rows)
        );
    }

    #[test]
    fn ids_select_experiments() {
        assert_eq!(number_of("E7"), Some(7));
        assert_eq!(number_of("e07"), Some(7));
        assert_eq!(number_of("7"), Some(7));
        assert_eq!(number_of("E"), None);
        let e = Experiment::parse(GOOD, "x.toml").unwrap();
        assert_eq!(select(vec![e.clone()], &["E13".into()]).unwrap().len(), 1);
        assert!(
            select(vec![e.clone()], &["E14".into()])
                .unwrap_err()
                .contains("no experiment E14")
        );
        assert!(select(vec![e], &["x".into()]).unwrap_err().contains("'x'"));
    }

    #[test]
    fn terrain_in_words() {
        let t: TerrainSpec = spinal_plant::scenario::parse_toml(
            "[[feature]]\nkind = \"step\"\nat = 1.0\nheight = -0.07\n[[feature]]\nkind = \"box\"\ncenter = [1.0, 0.0, 0.015]\nsize = [0.04, 1.0, 0.03]\n",
            "t",
        )
        .unwrap();
        assert_eq!(
            describe_terrain(&t),
            "step down 70 mm at 1.00 m, box 30 mm × 40 mm at 0.98 m"
        );
        assert_eq!(describe_terrain(&TerrainSpec::default()), "flat");
    }
}
