//! Criteria on run figures, as experiment files write them: the expected outcome of a paper experiment, in the
//! file, checked before any run and evaluated after.
//!
//! ```text
//! fell == false                          a flag
//! distance > 1.0                         a number (names: metrics::FIGURES)
//! 0.25 <= mean_speed@1.5..3.5 <= 0.35    a band; `@A..B` reads the figure over [A, B) s of the run only
//! gait == 'trot'                         a gait label (metrics::Gait::name)
//! gait in ['walk_ls', 'walk_ds']         one of several labels
//! with.stance_slip < without.stance_slip a comparison of the two runs
//! control.fell == false                  the control run (the run without on a course without its obstacle)
//! fell == true or distance < 0.5        alternatives: holds when one of them holds
//! ```
//!
//! A criterion in the `with`, `without` or `control` list of an experiment reads that run and names no run; one in
//! `compare` names the run of every figure (`with.`, `without.` or `control.`). Operators: `<`, `<=`, `>`, `>=`,
//! `==`, `!=` (`==` and `!=` only for flags and labels: numbers from a simulation are compared with a margin,
//! never for equality).
//! A figure the run did not give (a stride period without strides) fails every criterion it is in.

use crate::metrics::{
    Figure, Gait, Kind, RunMetrics, SHOWN_DIGITS, digits_apart, figure_kind, significant,
};

/// Which run a figure is read from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Run {
    With,
    Without,
    /// The run without the mechanism where its situation does not arise (an experiment's `[experiment.control]`):
    /// what the run without does on its own, so that its outcome at the obstacle can be told from it.
    Control,
}

impl Run {
    pub fn name(self) -> &'static str {
        match self {
            Run::With => "with",
            Run::Without => "without",
            Run::Control => "control",
        }
    }
}

/// A part of the run, s: [start, end).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    pub start: f64,
    pub end: f64,
}

/// A figure of one run, over the whole run or a window of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    pub run: Run,
    pub name: String,
    pub window: Option<Window>,
    kind: Kind,
    /// As written, for showing.
    text: String,
}

#[derive(Clone, Debug, PartialEq)]
enum Operand {
    Figure(Reference),
    Number(f64),
    Flag(bool),
    Gait(Gait),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Op {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

impl Op {
    fn text(self) -> &'static str {
        match self {
            Op::Lt => "<",
            Op::Le => "<=",
            Op::Gt => ">",
            Op::Ge => ">=",
            Op::Eq => "==",
            Op::Ne => "!=",
        }
    }

    fn holds<T: PartialOrd>(self, a: T, b: T) -> bool {
        match self {
            Op::Lt => a < b,
            Op::Le => a <= b,
            Op::Gt => a > b,
            Op::Ge => a >= b,
            Op::Eq => a == b,
            Op::Ne => a != b,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Form {
    /// `a op b`
    Compare(Operand, Op, Operand),
    /// `lo op x op hi`
    Band(f64, Op, Reference, Op, f64),
    /// `x in ['a', 'b']`
    OneOf(Reference, Vec<Gait>),
}

/// One parsed criterion: one form, or several joined by `or`.
#[derive(Clone, Debug, PartialEq)]
pub struct Criterion {
    /// As written in the file.
    pub text: String,
    alternatives: Vec<Form>,
}

/// A criterion's outcome: whether it holds and the figures it read, shown in place (`distance=1.23 > 1.0`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Verdict {
    pub criterion: String,
    pub holds: bool,
    pub shown: String,
}

#[derive(Clone, Debug, PartialEq)]
enum Token {
    Word(String),
    Number(f64),
    Label(String),
    Op(Op),
    Open,
    Close,
    Comma,
}

fn tokens(text: &str) -> Result<Vec<Token>, String> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let take = |i: &mut usize, ok: &dyn Fn(char) -> bool| {
            let start = *i;
            while *i < chars.len() && ok(chars[*i]) {
                *i += 1;
            }
            chars[start..*i].iter().collect::<String>()
        };
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_alphabetic() {
            out.push(Token::Word(take(&mut i, &|c| {
                c.is_ascii_alphanumeric() || "_.@".contains(c)
            })));
        } else if c.is_ascii_digit() || c == '-' || c == '+' {
            let word = take(&mut i, &|c| c.is_ascii_alphanumeric() || "-+.".contains(c));
            let x: f64 = word
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| format!("'{word}' is not a number"))?;
            out.push(Token::Number(x));
        } else if c == '\'' {
            let end = chars[i + 1..]
                .iter()
                .position(|&c| c == '\'')
                .ok_or("an unclosed quote")?;
            out.push(Token::Label(chars[i + 1..i + 1 + end].iter().collect()));
            i += end + 2;
        } else if "<>=!".contains(c) {
            let two: String = chars[i..(i + 2).min(chars.len())].iter().collect();
            let (op, n) = match two.as_str() {
                "<=" => (Op::Le, 2),
                ">=" => (Op::Ge, 2),
                "==" => (Op::Eq, 2),
                "!=" => (Op::Ne, 2),
                _ if c == '<' => (Op::Lt, 1),
                _ if c == '>' => (Op::Gt, 1),
                _ => return Err(format!("'{two}' is not an operator (<, <=, >, >=, ==, !=)")),
            };
            out.push(Token::Op(op));
            i += n;
        } else if c == '[' {
            out.push(Token::Open);
            i += 1;
        } else if c == ']' {
            out.push(Token::Close);
            i += 1;
        } else if c == ',' {
            out.push(Token::Comma);
            i += 1;
        } else {
            return Err(format!("unexpected '{c}'"));
        }
    }
    Ok(out)
}

fn gait(label: &str) -> Result<Gait, String> {
    Gait::ALL
        .into_iter()
        .find(|g| g.name() == label)
        .ok_or_else(|| {
            let known: Vec<&str> = Gait::ALL.iter().map(|g| g.name()).collect();
            format!("unknown gait '{label}' (known: {})", known.join(", "))
        })
}

/// `[run.]name[@A..B]`; `run` is the list's run, or `None` in `compare`, where every figure names its run.
fn reference(word: &str, run: Option<Run>, duration: f64) -> Result<Reference, String> {
    let (head, window) = match word.split_once('@') {
        Some((head, w)) => {
            let (a, b) = w
                .split_once("..")
                .ok_or_else(|| format!("'{word}': a window is written @START..END (s)"))?;
            let num = |s: &str| {
                s.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| format!("'{word}': '{s}' is not a time"))
            };
            let (start, end) = (num(a)?, num(b)?);
            if !(0.0 <= start && start < end && end <= duration) {
                return Err(format!(
                    "'{word}': the window must lie in [0, duration = {duration}] s and end after it starts"
                ));
            }
            (head, Some(Window { start, end }))
        }
        None => (word, None),
    };
    let (named, name) = match head.split_once('.') {
        Some(("with", name)) => (Some(Run::With), name),
        Some(("without", name)) => (Some(Run::Without), name),
        Some(("control", name)) => (Some(Run::Control), name),
        _ => (None, head),
    };
    let run = match (run, named) {
        (Some(_), Some(_)) => {
            return Err(format!(
                "'{word}': the list names the run; write the figure alone, or move the criterion to compare"
            ));
        }
        (Some(r), None) | (None, Some(r)) => r,
        (None, None) => {
            return Err(format!(
                "'{word}': in compare every figure names its run: with.{head}, without.{head} or control.{head}"
            ));
        }
    };
    let kind = figure_kind(name).ok_or_else(|| {
        let known: Vec<&str> = crate::metrics::FIGURES.iter().map(|(n, _)| *n).collect();
        format!("unknown figure '{name}' (known: {})", known.join(", "))
    })?;
    Ok(Reference {
        run,
        name: name.to_string(),
        window,
        kind,
        text: word.to_string(),
    })
}

impl Criterion {
    /// Parses one criterion; `run` is the run of a `with` or `without` list, `None` for `compare`; windows must
    /// lie within `duration`.
    pub fn parse(text: &str, run: Option<Run>, duration: f64) -> Result<Criterion, String> {
        let toks = tokens(text)?;
        let alternatives = toks
            .split(|t| matches!(t, Token::Word(w) if w == "or"))
            .map(|part| Criterion::form(part, run, duration))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Criterion {
            text: text.to_string(),
            alternatives,
        })
    }

    fn form(toks: &[Token], run: Option<Run>, duration: f64) -> Result<Form, String> {
        let operand = |t: &Token| -> Result<Operand, String> {
            Ok(match t {
                Token::Number(x) => Operand::Number(*x),
                Token::Label(l) => Operand::Gait(gait(l)?),
                Token::Word(w) if w == "true" => Operand::Flag(true),
                Token::Word(w) if w == "false" => Operand::Flag(false),
                Token::Word(w) => Operand::Figure(reference(w, run, duration)?),
                other => return Err(format!("expected a figure or a value, found {other:?}")),
            })
        };
        Ok(match toks {
            [a, Token::Op(op), b] => {
                let (a, b) = (operand(a)?, operand(b)?);
                let kind = |o: &Operand| match o {
                    Operand::Figure(r) => r.kind,
                    Operand::Number(_) => Kind::Number,
                    Operand::Flag(_) => Kind::Flag,
                    Operand::Gait(_) => Kind::Gait,
                };
                if !matches!(a, Operand::Figure(_)) && !matches!(b, Operand::Figure(_)) {
                    return Err("compares no figure of a run".into());
                }
                if kind(&a) != kind(&b) {
                    return Err(format!(
                        "compares a {} with a {}",
                        kind(&a).name(),
                        kind(&b).name()
                    ));
                }
                match (kind(&a), op) {
                    (Kind::Number, Op::Eq | Op::Ne) => {
                        return Err(
                            "numbers are compared with <, <=, > or >= (or as a band), not for equality"
                                .into(),
                        );
                    }
                    (Kind::Flag | Kind::Gait, op) if !matches!(op, Op::Eq | Op::Ne) => {
                        return Err(format!(
                            "flags and gait labels are compared with == or !=, not {}",
                            op.text()
                        ));
                    }
                    _ => {}
                }
                Form::Compare(a, *op, b)
            }
            [
                Token::Number(lo),
                Token::Op(o1),
                Token::Word(x),
                Token::Op(o2),
                Token::Number(hi),
            ] => {
                if !(matches!(o1, Op::Lt | Op::Le) && matches!(o2, Op::Lt | Op::Le)) {
                    return Err("a band is written LOW <= figure <= HIGH (or with <)".into());
                }
                if lo >= hi {
                    return Err(format!(
                        "the band's low end {lo} is not below its high end {hi}"
                    ));
                }
                let r = reference(x, run, duration)?;
                if r.kind != Kind::Number {
                    return Err(format!("'{}' is not a number", r.name));
                }
                Form::Band(*lo, *o1, r, *o2, *hi)
            }
            [
                Token::Word(x),
                Token::Word(is_in),
                Token::Open,
                rest @ ..,
                Token::Close,
            ] if is_in == "in" => {
                let r = reference(x, run, duration)?;
                if r.kind != Kind::Gait {
                    return Err(format!(
                        "'{}' is not a gait label: `in` takes labels",
                        r.name
                    ));
                }
                let mut labels = Vec::new();
                for (i, t) in rest.iter().enumerate() {
                    match (i % 2, t) {
                        (0, Token::Label(l)) => labels.push(gait(l)?),
                        (1, Token::Comma) => {}
                        _ => return Err("expected ['label', 'label', …]".into()),
                    }
                }
                if labels.is_empty() || rest.len() % 2 == 0 {
                    return Err("expected ['label', 'label', …]".into());
                }
                Form::OneOf(r, labels)
            }
            _ => {
                return Err(
                    "expected `figure OP value`, `LOW <= figure <= HIGH` or `figure in ['label', …]`"
                        .into(),
                );
            }
        })
    }

    /// The figures this criterion reads.
    pub fn references(&self) -> Vec<&Reference> {
        self.alternatives
            .iter()
            .flat_map(|form| match form {
                Form::Compare(a, _, b) => [a, b]
                    .into_iter()
                    .filter_map(|o| match o {
                        Operand::Figure(r) => Some(r),
                        _ => None,
                    })
                    .collect(),
                Form::Band(_, _, r, _, _) | Form::OneOf(r, _) => vec![r],
            })
            .collect()
    }

    /// Evaluates the criterion with `metrics(run, window)`: the figures of a run, whole or over a window.
    pub fn evaluate(&self, metrics: &dyn Fn(Run, Option<Window>) -> RunMetrics) -> Verdict {
        let read = |r: &Reference| {
            metrics(r.run, r.window)
                .figure(&r.name)
                .expect("names are checked on parsing")
        };
        let show_to = |o: &Operand, digits: usize| match o {
            Operand::Figure(r) => match read(r) {
                Figure::Number(Some(x)) => format!("{}={}", r.text, significant(x, digits)),
                figure => format!("{}={figure}", r.text),
            },
            Operand::Number(x) => x.to_string(),
            Operand::Flag(b) => b.to_string(),
            Operand::Gait(g) => format!("'{}'", g.name()),
        };
        let show = |o: &Operand| show_to(o, SHOWN_DIGITS);
        let value = |o: &Operand| match o {
            Operand::Figure(r) => read(r),
            Operand::Number(x) => Figure::Number(Some(*x)),
            Operand::Flag(b) => Figure::Flag(*b),
            Operand::Gait(g) => Figure::Gait(*g),
        };
        let verdicts: Vec<(bool, String)> = self
            .alternatives
            .iter()
            .map(|form| match form {
                Form::Compare(a, op, b) => {
                    let (holds, digits) = match (value(a), value(b)) {
                        (Figure::Number(Some(x)), Figure::Number(Some(y))) => {
                            (op.holds(x, y), digits_apart(x, y))
                        }
                        (Figure::Flag(x), Figure::Flag(y)) => (op.holds(x, y), SHOWN_DIGITS),
                        (Figure::Gait(x), Figure::Gait(y)) => {
                            (op.holds(x.name(), y.name()), SHOWN_DIGITS)
                        }
                        _ => (false, SHOWN_DIGITS),
                    };
                    let (a, b) = (show_to(a, digits), show_to(b, digits));
                    (holds, format!("{a} {} {b}", op.text()))
                }
                Form::Band(lo, o1, r, o2, hi) => {
                    let holds = match read(r) {
                        Figure::Number(Some(x)) => o1.holds(*lo, x) && o2.holds(x, *hi),
                        _ => false,
                    };
                    let x = Operand::Figure(r.clone());
                    (
                        holds,
                        format!("{lo} {} {} {} {hi}", o1.text(), show(&x), o2.text()),
                    )
                }
                Form::OneOf(r, labels) => {
                    let holds = matches!(read(r), Figure::Gait(g) if labels.contains(&g));
                    let names: Vec<String> =
                        labels.iter().map(|g| format!("'{}'", g.name())).collect();
                    (
                        holds,
                        format!("{}={} in [{}]", r.text, read(r), names.join(", ")),
                    )
                }
            })
            .collect();
        Verdict {
            criterion: self.text.clone(),
            holds: verdicts.iter().any(|(holds, _)| *holds),
            shown: verdicts
                .into_iter()
                .map(|(_, shown)| shown)
                .collect::<Vec<_>>()
                .join(" or "),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(text: &str) -> Result<Criterion, String> {
        Criterion::parse(text, Some(Run::With), 10.0)
    }

    fn compare(text: &str) -> Result<Criterion, String> {
        Criterion::parse(text, None, 10.0)
    }

    /// The runs: `with` walked 3 m in a trot without falling, `without` fell at 2 s after 0.5 m (heaving a little
    /// more), and its control
    /// walked 2 m; over [5, 10) s `with` did 1.2 m.
    fn runs(run: Run, window: Option<Window>) -> RunMetrics {
        match (run, window) {
            (Run::With, None) => RunMetrics {
                distance: 3.0,
                gait: Gait::Trot,
                stance_slip: 0.02,
                heave: Some(0.010031),
                ..Default::default()
            },
            (Run::With, Some(w)) => {
                assert_eq!(
                    w,
                    Window {
                        start: 5.0,
                        end: 10.0
                    }
                );
                RunMetrics {
                    distance: 1.2,
                    ..Default::default()
                }
            }
            (Run::Without, _) => RunMetrics {
                distance: 0.5,
                fell: true,
                fell_at: Some(2.0),
                stance_slip: 0.05,
                heave: Some(0.010042),
                ..Default::default()
            },
            (Run::Control, _) => RunMetrics {
                distance: 2.0,
                ..Default::default()
            },
        }
    }

    fn holds(c: Result<Criterion, String>) -> bool {
        c.unwrap().evaluate(&runs).holds
    }

    #[test]
    fn criteria_on_one_run_read_that_run() {
        assert!(holds(with("fell == false")));
        assert!(holds(with("distance > 1.0")));
        assert!(!holds(with("distance > 3.0")), "strict");
        assert!(holds(with("distance >= 3")));
        assert!(holds(with("2.5 <= distance <= 3.5")));
        assert!(!holds(with("3.1 <= distance <= 3.5")));
        assert!(holds(with("gait == 'trot'")));
        assert!(holds(with("gait in ['walk_ls', 'trot']")));
        assert!(!holds(with("gait in ['pace']")));
        assert!(holds(with("distance@5..10 > 1.0")));
        assert!(holds(Criterion::parse(
            "fell == true",
            Some(Run::Without),
            10.0
        )));
        assert!(holds(Criterion::parse(
            "distance > 1.5",
            Some(Run::Control),
            10.0
        )));
        assert!(holds(compare("control.distance > without.distance")));
        // A figure the run did not give fails.
        assert!(!holds(with("stride_period > 0")));
        assert!(!holds(with("0 < stride_period < 1")));
    }

    #[test]
    fn comparisons_read_both_runs_and_show_the_figures() {
        let v = compare("with.stance_slip < without.stance_slip")
            .unwrap()
            .evaluate(&runs);
        assert!(v.holds);
        assert_eq!(
            v.shown,
            "with.stance_slip=0.0200 < without.stance_slip=0.0500"
        );
        // Decided in the fourth digit, it shows the fourth digit.
        let v = compare("with.heave < without.heave")
            .unwrap()
            .evaluate(&runs);
        assert_eq!(v.shown, "with.heave=0.01003 < without.heave=0.01004");
        assert!(!holds(compare("with.distance < without.distance")));
        assert!(holds(compare("without.fell_at < 2.5")));
        assert!(holds(compare("with.fell == true or with.distance > 2")));
        assert!(!holds(compare("with.fell == true or without.distance > 2")));
        let v = compare("with.fell == true or without.distance > 2")
            .unwrap()
            .evaluate(&runs);
        assert_eq!(
            v.shown,
            "with.fell=false == true or without.distance=0.500 > 2"
        );
        let v = with("2.5 <= distance <= 3.5").unwrap().evaluate(&runs);
        assert_eq!(v.shown, "2.5 <= distance=3.00 <= 3.5");
    }

    #[test]
    fn malformed_criteria_say_why() {
        let reason = |r: Result<Criterion, String>| r.unwrap_err();
        assert!(reason(with("distanse > 1")).contains("unknown figure 'distanse'"));
        assert!(reason(with("distance > 1.0.0")).contains("not a number"));
        assert!(reason(with("distance = 1")).contains("not an operator"));
        assert!(reason(with("distance >")).contains("expected"));
        assert!(reason(with("distance == 1")).contains("not for equality"));
        assert!(reason(with("fell < true")).contains("with == or !="));
        assert!(reason(with("fell == 1")).contains("compares a flag with a number"));
        assert!(reason(with("gait == 'trott'")).contains("unknown gait 'trott'"));
        assert!(reason(with("gait == 'trot")).contains("unclosed quote"));
        assert!(reason(with("1 < 2")).contains("no figure"));
        assert!(reason(with("3 <= distance <= 1")).contains("not below"));
        assert!(reason(with("1 >= distance >= 0")).contains("band"));
        assert!(reason(with("distance in ['trot']")).contains("not a gait label"));
        assert!(reason(with("gait in ['trot' 'pace']")).contains("expected ["));
        assert!(reason(with("gait in []")).contains("expected ["));
        assert!(reason(with("with.distance > 1")).contains("the list names the run"));
        assert!(
            reason(compare("distance > 1"))
                .contains("with.distance, without.distance or control.distance")
        );
        assert!(reason(with("distance@5..11 > 1")).contains("window"));
        assert!(reason(with("distance@5 > 1")).contains("@START..END"));
        assert!(reason(with("distance@6..5 > 1")).contains("window"));
        assert!(reason(with("distance > 1 ;")).contains("unexpected ';'"));
        assert!(reason(with("fell == true or")).contains("expected"));
        assert!(reason(with("fell == true or distanc > 1")).contains("unknown figure"));
    }
}
