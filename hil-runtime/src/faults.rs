//! Fault injection: what can be injected, at which steps, and how it is announced.
//!
//! A fault is written the same way on the command line (`testbench run --fault
//! KIND:key=value,...`, `controller-rt --fault ...`) and in a config file (`[[faults]]` tables
//! with the same keys). Faults on the controller's answers (`drop`, `delay`, `corrupt`,
//! `freeze`) are injected by controller-rt between the controller and the wire; `kill` is
//! carried out by the launcher, which sends SIGKILL to a process when the plant reaches the
//! step. Every injection is announced on `events` as [`wire_contract::event_kind::FAULT_INJECTED`]
//! with the fault's [`code`] as value and a text starting with `#<fault>.<occurrence>`; a
//! fault that lasts (a window, a freeze) ends with [`wire_contract::event_kind::FAULT_CLEARED`].
//!
//! Steps: `step=N` is one step, `step=N,every=M[,count=K]` repeats every M steps (K times,
//! or to the end of the run), `from=A,to=B` is every step in `[A, B)` (`drop`, `delay` and
//! `corrupt` only).

use serde::{Deserialize, Serialize};

/// `value` of a `FAULT_INJECTED` / `FAULT_CLEARED` event: which kind of fault.
pub mod code {
    /// The answer of a step was not sent.
    pub const DROP: u32 = 1;
    /// Answers were held back before they were sent.
    pub const DELAY: u32 = 2;
    /// The command of an answer was replaced.
    pub const CORRUPT: u32 = 3;
    /// The controller stopped answering for a while.
    pub const FREEZE: u32 = 4;
    /// A process was killed with SIGKILL.
    pub const KILL: u32 = 5;
}

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// The answer of the step is computed but not sent (lost on the wire).
    Drop,
    /// The answer is sent `by_ms` later than it was ready.
    Delay,
    /// The command sent is `value` (NaN, infinity, a huge number) instead of the controller's.
    Corrupt,
    /// On receiving the step's sample the controller stalls for `for_ms` (alive, silent).
    Freeze,
    /// The launcher kills `target` with SIGKILL once the plant reached the step.
    Kill,
}

impl FaultKind {
    /// Every kind, in [`code`] order.
    pub const ALL: [FaultKind; 5] = [
        FaultKind::Drop,
        FaultKind::Delay,
        FaultKind::Corrupt,
        FaultKind::Freeze,
        FaultKind::Kill,
    ];

    /// `drop`, `delay`, `corrupt`, `freeze` or `kill`.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Drop => "drop",
            FaultKind::Delay => "delay",
            FaultKind::Corrupt => "corrupt",
            FaultKind::Freeze => "freeze",
            FaultKind::Kill => "kill",
        }
    }

    /// The event value of this kind ([`code`]).
    pub fn code(self) -> u32 {
        match self {
            FaultKind::Drop => code::DROP,
            FaultKind::Delay => code::DELAY,
            FaultKind::Corrupt => code::CORRUPT,
            FaultKind::Freeze => code::FREEZE,
            FaultKind::Kill => code::KILL,
        }
    }

    /// The kind of an event value, if it is one.
    pub fn from_code(c: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.code() == c)
    }

    /// Whether controller-rt injects it (else the launcher does).
    pub fn in_controller(self) -> bool {
        !matches!(self, FaultKind::Kill)
    }

    /// The keys this kind takes besides the step keys.
    fn own_keys(self) -> &'static [&'static str] {
        match self {
            FaultKind::Drop => &[],
            FaultKind::Delay => &["by_ms"],
            FaultKind::Corrupt => &["value"],
            FaultKind::Freeze => &["for_ms"],
            FaultKind::Kill => &["target"],
        }
    }

    fn windows(self) -> bool {
        matches!(self, FaultKind::Drop | FaultKind::Delay | FaultKind::Corrupt)
    }
}

/// The process a `kill` fault kills.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FaultTarget {
    /// controller-rt.
    #[default]
    Controller,
    /// plant-rt (the run cannot go on: controller-rt and the monitor end).
    Plant,
    /// The monitor (a restarted monitor writes a new recording segment).
    Monitor,
}

impl FaultTarget {
    /// `controller`, `plant` or `monitor`.
    pub fn name(self) -> &'static str {
        match self {
            FaultTarget::Controller => "controller",
            FaultTarget::Plant => "plant",
            FaultTarget::Monitor => "monitor",
        }
    }
}

/// One fault as written in `[[faults]]` or after `--fault`. Unknown keys are refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// What the fault does.
    pub kind: FaultKind,
    /// The (first) step it hits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<u64>,
    /// Repeat every this many steps after `step`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub every: Option<u64>,
    /// How many times in all with `every` (default: to the end of the run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<u64>,
    /// First step of a window.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<u64>,
    /// End of a window (exclusive).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<u64>,
    /// `delay`: how long each answer is held back, ms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub by_ms: Option<f64>,
    /// `freeze`: how long the controller stalls, ms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub for_ms: Option<f64>,
    /// `corrupt`: the command sent instead, N (`nan`, `inf`, `-inf`, `huge` = 1e300 on the
    /// command line; TOML floats `nan`, `inf`, `-inf` in a file). Default NaN.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    /// `kill`: which process (default `controller`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<FaultTarget>,
}

/// A fault that cannot be used: the field (`faults[2].by_ms`, `--fault delay:...`) and what
/// was expected, one line.
pub type FaultError = config_file::FieldError;

/// The command value `huge` of the command line.
pub const HUGE_COMMAND_N: f64 = 1e300;
/// Longest delay or freeze accepted, ms.
pub const MAX_FAULT_MS: f64 = 600_000.0;

/// What the `--fault` syntax is, for help texts and errors.
pub const SYNTAX: &str = "KIND:key=value,... with KIND drop|delay|corrupt|freeze|kill and keys step=N[,every=M[,count=K]] or from=A,to=B; delay by_ms=D; freeze for_ms=D; corrupt value=nan|inf|-inf|huge|NUMBER; kill target=controller|plant|monitor";

const STEP_KEYS: [&str; 5] = ["step", "every", "count", "from", "to"];

fn parse_u64(key: &str, v: &str) -> Result<u64, String> {
    v.parse::<u64>()
        .map_err(|_| format!("{key}: expected a whole number >= 0, got {v:?}"))
}

fn parse_f64(key: &str, v: &str) -> Result<f64, String> {
    v.parse::<f64>()
        .map_err(|_| format!("{key}: expected a number, got {v:?}"))
}

impl FaultSpec {
    /// A spec of `kind` with no keys set.
    pub fn new(kind: FaultKind) -> Self {
        Self {
            kind,
            step: None,
            every: None,
            count: None,
            from: None,
            to: None,
            by_ms: None,
            for_ms: None,
            value: None,
            target: None,
        }
    }

    /// Parses the command-line form `KIND:key=value,...` and validates it (without the run's
    /// length; see [`FaultSpec::validate`]).
    pub fn parse(text: &str) -> Result<Self, FaultError> {
        let fail = |message: String| FaultError {
            field: format!("--fault {text}"),
            message,
        };
        let (kind_text, rest) = text.split_once(':').unwrap_or((text, ""));
        let kind = FaultKind::ALL
            .into_iter()
            .find(|k| k.name() == kind_text.trim())
            .ok_or_else(|| fail(format!("unknown fault kind {kind_text:?}; expected {SYNTAX}")))?;
        let mut spec = Self::new(kind);
        let mut seen: Vec<&str> = Vec::new();
        for part in rest.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (key, value) = part
                .split_once('=')
                .ok_or_else(|| fail(format!("expected key=value, got {part:?}; syntax: {SYNTAX}")))?;
            let (key, value) = (key.trim(), value.trim());
            if seen.contains(&key) {
                return Err(fail(format!("{key} given twice")));
            }
            seen.push(key);
            match key {
                "step" => spec.step = Some(parse_u64(key, value).map_err(fail)?),
                "every" => spec.every = Some(parse_u64(key, value).map_err(fail)?),
                "count" => spec.count = Some(parse_u64(key, value).map_err(fail)?),
                "from" => spec.from = Some(parse_u64(key, value).map_err(fail)?),
                "to" => spec.to = Some(parse_u64(key, value).map_err(fail)?),
                "by_ms" => spec.by_ms = Some(parse_f64(key, value).map_err(fail)?),
                "for_ms" => spec.for_ms = Some(parse_f64(key, value).map_err(fail)?),
                "value" => {
                    spec.value = Some(if value == "huge" {
                        HUGE_COMMAND_N
                    } else {
                        parse_f64(key, value).map_err(|_| {
                            fail(format!(
                                "value: expected nan, inf, -inf, huge or a number, got {value:?}"
                            ))
                        })?
                    })
                }
                "target" => {
                    spec.target = Some(match value {
                        "controller" => FaultTarget::Controller,
                        "plant" => FaultTarget::Plant,
                        "monitor" => FaultTarget::Monitor,
                        other => {
                            return Err(fail(format!(
                                "target: expected controller, plant or monitor, got {other:?}"
                            )));
                        }
                    })
                }
                other => {
                    return Err(fail(format!(
                        "unknown key {other:?}; {} takes {}",
                        kind.name(),
                        spec.allowed_keys()
                    )));
                }
            }
        }
        spec.check().map_err(|e| fail(format!("{}: {}", e.field, e.message)))?;
        Ok(spec)
    }

    fn allowed_keys(&self) -> String {
        let steps: &[&str] = if self.kind.windows() {
            &STEP_KEYS
        } else {
            &STEP_KEYS[..3]
        };
        steps
            .iter()
            .chain(self.kind.own_keys())
            .copied()
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Checks the keys against the kind, without the run's length: `(key, what was expected)`.
    /// The spec's own consistency; the error's field is the key alone.
    fn check(&self) -> Result<(), FaultError> {
        let e = |k: &str, m: String| Err(FaultError::new(k, m));
        let set = |k: &str| match k {
            "by_ms" => self.by_ms.is_some(),
            "for_ms" => self.for_ms.is_some(),
            "value" => self.value.is_some(),
            "target" => self.target.is_some(),
            _ => false,
        };
        for k in ["by_ms", "for_ms", "value", "target"] {
            if set(k) && !self.kind.own_keys().contains(&k) {
                return e(
                    k,
                    format!("not a key of {}; it takes {}", self.kind.name(), self.allowed_keys()),
                );
            }
        }
        let window = self.from.is_some() || self.to.is_some();
        match (self.step, window) {
            (Some(_), true) => return e("step", "expected either step=N or from=A,to=B, not both".into()),
            (None, false) => {
                return e(
                    "step",
                    format!(
                        "expected step=N{}",
                        if self.kind.windows() { " or from=A,to=B" } else { "" }
                    ),
                );
            }
            (None, true) => {
                if !self.kind.windows() {
                    return e(
                        "from",
                        format!("{} takes step=N[,every=M[,count=K]], not a window", self.kind.name()),
                    );
                }
                let (Some(a), Some(b)) = (self.from, self.to) else {
                    return e("to", "a window needs both from=A and to=B".into());
                };
                if b <= a {
                    return e("to", format!("expected to > from = {a}, got {b}"));
                }
                if self.every.is_some() || self.count.is_some() {
                    return e("every", "every and count go with step=N, not with a window".into());
                }
            }
            (Some(_), false) => {
                if self.every == Some(0) {
                    return e("every", "expected a whole number >= 1".into());
                }
                if self.count == Some(0) {
                    return e("count", "expected a whole number >= 1".into());
                }
                if self.count.is_some() && self.every.is_none() {
                    return e("count", "count needs every=M".into());
                }
            }
        }
        let ms = |k: &str, v: Option<f64>| match v {
            None => e(k, format!("{} needs {k}=<milliseconds>", self.kind.name())),
            Some(v) if !(v.is_finite() && v > 0.0 && v <= MAX_FAULT_MS) => e(
                k,
                format!("expected a number of milliseconds in (0, {MAX_FAULT_MS}], got {v}"),
            ),
            Some(_) => Ok(()),
        };
        match self.kind {
            FaultKind::Delay => ms("by_ms", self.by_ms),
            FaultKind::Freeze => ms("for_ms", self.for_ms),
            _ => Ok(()),
        }
    }

    /// Checks the spec against a run of `total_steps` steps; `index` names it in errors
    /// (`faults[index]`).
    pub fn validate(&self, index: usize, total_steps: u64) -> Result<(), FaultError> {
        let at = |k: String, message: String| FaultError {
            field: format!("faults[{index}].{k}"),
            message,
        };
        self.check().map_err(|e| at(e.field, e.message))?;
        let first = self.first_step();
        if first >= total_steps {
            let key = if self.step.is_some() { "step" } else { "from" };
            return Err(at(
                key.into(),
                format!("expected a step below the run's {total_steps} steps, got {first}"),
            ));
        }
        Ok(())
    }

    /// The first step the fault hits.
    pub fn first_step(&self) -> u64 {
        self.step.or(self.from).unwrap_or(0)
    }

    /// The command a `corrupt` fault sends.
    pub fn corrupt_value(&self) -> f64 {
        self.value.unwrap_or(f64::NAN)
    }

    /// The process a `kill` fault kills.
    pub fn kill_target(&self) -> FaultTarget {
        self.target.unwrap_or_default()
    }

    /// The occurrence of the fault that hits `step`, if any: the repetition index for
    /// `step`/`every`, 0 for a window. No allocation.
    #[inline]
    pub fn occurrence(&self, step: u64) -> Option<u64> {
        if let (Some(a), Some(b)) = (self.from, self.to) {
            return (a..b).contains(&step).then_some(0);
        }
        let first = self.step?;
        if step < first {
            return None;
        }
        match self.every {
            None => (step == first).then_some(0),
            Some(every) if every > 0 => {
                let off = step - first;
                let k = off / every;
                (off.is_multiple_of(every) && self.count.is_none_or(|c| k < c)).then_some(k)
            }
            Some(_) => None,
        }
    }

    /// The step of occurrence `k` (for `step`/`every`; a window's first step for 0).
    pub fn step_of(&self, k: u64) -> Option<u64> {
        if self.count.is_some_and(|c| k >= c) {
            return None;
        }
        match (self.step, self.every) {
            (Some(s), Some(e)) => k.checked_mul(e).and_then(|o| s.checked_add(o)),
            (Some(s), None) => (k == 0).then_some(s),
            (None, _) => (k == 0).then_some(self.from.unwrap_or(0)),
        }
    }

    /// The spec in its command-line form (what `--fault` takes).
    pub fn to_arg(&self) -> String {
        let mut parts: Vec<String> = Vec::new();
        let mut push = |k: &str, v: Option<String>| {
            if let Some(v) = v {
                parts.push(format!("{k}={v}"));
            }
        };
        push("step", self.step.map(|v| v.to_string()));
        push("every", self.every.map(|v| v.to_string()));
        push("count", self.count.map(|v| v.to_string()));
        push("from", self.from.map(|v| v.to_string()));
        push("to", self.to.map(|v| v.to_string()));
        push("by_ms", self.by_ms.map(|v| format!("{v:?}")));
        push("for_ms", self.for_ms.map(|v| format!("{v:?}")));
        push(
            "value",
            self.value.map(|v| {
                if v.is_nan() {
                    "nan".to_string()
                } else if v == f64::INFINITY {
                    "inf".to_string()
                } else if v == f64::NEG_INFINITY {
                    "-inf".to_string()
                } else {
                    format!("{v:?}")
                }
            }),
        );
        push("target", self.target.map(|t| t.name().to_string()));
        format!("{}:{}", self.kind.name(), parts.join(","))
    }

    /// `<kind>: <what>, <when>`: the event text after the id.
    pub fn description(&self) -> String {
        format!("{}: {}", self.kind.name(), self.describe())
    }

    /// A one-line description of what the fault does and when.
    pub fn describe(&self) -> String {
        let what = match self.kind {
            FaultKind::Drop => "answer not sent".to_string(),
            FaultKind::Delay => format!("answers held {} ms", self.by_ms.unwrap_or(0.0)),
            FaultKind::Corrupt => format!("command replaced by {}", self.corrupt_value()),
            FaultKind::Freeze => format!("controller frozen {} ms", self.for_ms.unwrap_or(0.0)),
            FaultKind::Kill => format!("SIGKILL {}", self.kill_target().name()),
        };
        let when = match (self.from, self.to) {
            (Some(a), Some(b)) => format!("steps {a}..{b}"),
            _ => "at this step".to_string(),
        };
        format!("{what}, {when}")
    }
}

/// `[supervision]`: which processes the launcher restarts when they die during a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisionConfig {
    /// Roles restarted when their process ends abnormally while the plant runs:
    /// `controller` (rejoins the running plant), `monitor` (writes the next recording
    /// segment, `recording.1.rrd`, ...). The plant is never restarted: a new plant is a new
    /// run.
    #[serde(default)]
    pub restart: Vec<FaultTarget>,
    /// Restarts allowed per role in one run (default 100).
    #[serde(default = "default_max_restarts")]
    pub max_restarts: u32,
}

fn default_max_restarts() -> u32 {
    100
}

impl Default for SupervisionConfig {
    fn default() -> Self {
        Self {
            restart: Vec::new(),
            max_restarts: default_max_restarts(),
        }
    }
}

impl SupervisionConfig {
    /// Checks the values: `(field, what was expected)`.
    pub fn validate(&self) -> Result<(), FaultError> {
        if self.restart.contains(&FaultTarget::Plant) {
            return Err(FaultError::new(
                "supervision.restart",
                "expected controller and/or monitor: the plant is never restarted (a new plant is a new run)",
            ));
        }
        Ok(())
    }

    /// Whether `role` is restarted.
    pub fn restarts(&self, role: FaultTarget) -> bool {
        self.restart.contains(&role)
    }
}

/// The event text of occurrence `occurrence` of fault `index`: `#<index>.<occurrence>
/// <kind>: <what>` (cut to the event's text size by [`wire_contract::Event::new`]).
pub fn event_text(index: usize, occurrence: u64, spec: &FaultSpec) -> String {
    format!("#{index}.{occurrence} {}", spec.description())
}

/// The event announcing (`event_kind` [`wire_contract::event_kind::FAULT_INJECTED`]) or ending
/// ([`wire_contract::event_kind::FAULT_CLEARED`]) occurrence `occurrence` of fault `index`, with the
/// text of [`event_text`] built from `description` (`<kind>: <what>`, made once at start) in
/// the event's own buffer: no allocation.
pub fn fault_event(
    event_kind: wire_contract::EventKind,
    sequence: u64,
    monotonic_ns: u64,
    kind: FaultKind,
    index: usize,
    occurrence: u64,
    description: &str,
) -> wire_contract::Event {
    use std::io::Write;
    let mut e = wire_contract::Event::new(event_kind, sequence, monotonic_ns, f64::from(kind.code()), "");
    let mut cursor = std::io::Cursor::new(&mut e.text[..]);
    // A full buffer cuts the text; the id comes first, so it always fits.
    let _ = write!(cursor, "#{index}.{occurrence} {description}");
    let len = cursor.position() as usize;
    // Never leave a cut UTF-8 sequence at the end.
    let mut end = len;
    while end > 0 && std::str::from_utf8(&e.text[..end]).is_err() {
        end -= 1;
    }
    e.text[end..].fill(0);
    e
}

/// Reads `#<index>.<occurrence>` back from the start of an event text.
pub fn parse_event_id(text: &str) -> Option<(usize, u64)> {
    let rest = text.strip_prefix('#')?;
    let id = rest.split_whitespace().next()?;
    let (a, b) = id.split_once('.')?;
    Some((a.parse().ok()?, b.parse().ok()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_line_faults_parse_and_print_back() {
        for text in [
            "drop:step=500",
            "drop:from=10,to=20",
            "delay:from=1000,to=2000,by_ms=2.0",
            "corrupt:step=7,value=nan",
            "corrupt:step=7,value=inf",
            "corrupt:step=7,value=-inf",
            "freeze:step=3000,for_ms=200.0",
            "kill:step=1000,every=500,count=20,target=controller",
            "kill:step=5,target=monitor",
        ] {
            let f = FaultSpec::parse(text).unwrap_or_else(|e| panic!("{text}: {e}"));
            assert_eq!(f.to_arg(), text);
            assert_eq!(FaultSpec::parse(&f.to_arg()).map(|g| g.to_arg()), Ok(f.to_arg()));
        }
        let huge = FaultSpec::parse("corrupt:step=1,value=huge").expect("huge");
        assert_eq!(huge.corrupt_value(), HUGE_COMMAND_N);
    }

    #[test]
    fn bad_faults_are_refused_with_the_key_and_what_was_expected() {
        for (text, needle) in [
            ("dorp:step=1", "unknown fault kind"),
            ("drop", "step: expected step=N"),
            ("drop:step=x", "step: expected a whole number"),
            ("drop:step=1,by_ms=2", "by_ms: not a key of drop"),
            ("delay:step=1", "delay needs by_ms"),
            ("delay:step=1,by_ms=-2", "by_ms: expected a number of milliseconds"),
            ("delay:from=5,to=5,by_ms=1", "to: expected to > from"),
            ("freeze:from=1,to=5,for_ms=1", "not a window"),
            (
                "kill:step=1,target=launcher",
                "target: expected controller, plant or monitor",
            ),
            ("kill:step=1,every=0", "every: expected a whole number >= 1"),
            ("kill:step=1,count=3", "count needs every"),
            ("drop:step=1,step=2", "step given twice"),
            ("drop:step=1,colour=red", "unknown key"),
            ("drop:step", "expected key=value"),
            ("corrupt:step=1,value=big", "value: expected nan, inf"),
        ] {
            let e = FaultSpec::parse(text).expect_err(text).to_string();
            assert!(e.contains(needle), "{text}: {e}");
            assert!(e.starts_with(&format!("--fault {text}: ")), "{e}");
            assert_eq!(e.lines().count(), 1, "{e}");
        }
        let f = FaultSpec::parse("drop:step=100").expect("parses");
        let e = f.validate(3, 100).expect_err("beyond the run");
        assert_eq!(e.field, "faults[3].step");
    }

    #[test]
    fn occurrences_follow_step_every_count_and_windows() {
        let f = FaultSpec::parse("kill:step=10,every=5,count=3").expect("parses");
        let hits: Vec<(u64, u64)> = (0..40).filter_map(|s| f.occurrence(s).map(|k| (s, k))).collect();
        assert_eq!(hits, vec![(10, 0), (15, 1), (20, 2)]);
        assert_eq!(f.step_of(2), Some(20));
        assert_eq!(f.step_of(3), None);
        let w = FaultSpec::parse("delay:from=3,to=6,by_ms=1").expect("parses");
        assert_eq!((0..10).filter(|s| w.occurrence(*s).is_some()).count(), 3);
        let open = FaultSpec::parse("drop:step=2,every=1000").expect("parses");
        assert_eq!(open.occurrence(1_000_002), Some(1000));
    }

    #[test]
    fn event_ids_round_trip() {
        let f = FaultSpec::parse("drop:step=5").expect("parses");
        let t = event_text(4, 17, &f);
        assert_eq!(parse_event_id(&t), Some((4, 17)));
        assert!(t.len() <= wire_contract::EVENT_TEXT_BYTES, "{t}");
        let e = fault_event(
            wire_contract::EventKind::FaultInjected,
            5,
            0,
            f.kind,
            4,
            17,
            &f.description(),
        );
        assert_eq!(e.text(), t);
        assert_eq!(e.value, f64::from(code::DROP));
        let long = "é".repeat(80);
        let e = fault_event(wire_contract::EventKind::FaultInjected, 5, 0, f.kind, 4, 17, &long);
        assert!(e.text().starts_with("#4.17 é"), "{}", e.text());
    }
}
