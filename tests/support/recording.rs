//! A recording read back by the PyPI rerun-sdk (`read_rrd.py` in the test venv), and the run's
//! CSV time series, for comparing the two. Include with
//! `#[path = "support/recording.rs"] mod recording;` next to `support/python.rs`.
#![allow(dead_code)]

use crate::python;
use std::collections::BTreeMap;
use std::path::Path;

/// Rows of one scalar entity, in file order.
#[derive(Debug, Default, Clone)]
pub struct Rows {
    /// `step` timeline.
    pub step: Vec<i64>,
    /// `sim_time` timeline, ns.
    pub sim_time_ns: Vec<i64>,
    /// `wall_time` timeline, ns since the epoch.
    pub wall_time_ns: Vec<i64>,
    /// Values of each row.
    pub values: Vec<Vec<f64>>,
}

/// One text-log line.
#[derive(Debug, Clone)]
pub struct LogLine {
    /// `step` timeline.
    pub step: i64,
    /// Level (`INFO`, `WARN`, ...).
    pub level: String,
    /// Text.
    pub text: String,
}

/// A dense series in step order.
#[derive(Debug, Clone)]
pub struct Dense {
    /// One value per step.
    pub values: Vec<f64>,
    /// sim_time of each step, ns.
    pub sim_time_ns: Vec<i64>,
}

/// A QRC controller's recorded input and telemetry ([`Recording::controller_record`]).
#[derive(Debug, Clone)]
pub struct ControllerRecord {
    /// `/plant/measured_state` of each step.
    pub measured_state: Vec<[f64; 4]>,
    /// `/controller/q_l`.
    pub q_l: Dense,
    /// `/controller/estimate/{x1, x2, x1_dot, x2_dot}`.
    pub estimate: Vec<Dense>,
    /// Every rule's firing strength by step, in telemetry order.
    pub rules: Vec<Vec<f64>>,
}

impl ControllerRecord {
    /// Asserts that a replayed controller's introspection after step `k` is the recorded
    /// telemetry of that step, bit for bit (`names`: the rules, for the message).
    pub fn assert_step(&self, k: usize, intro: &controller_rt::Introspection<'_>, names: &[String]) {
        assert!(
            same(intro.q_l.expect("QRC has Q_L"), self.q_l.values[k]),
            "q_l at step {k}"
        );
        let e = intro.estimate.expect("QRC has an estimate");
        for (c, series) in self.estimate.iter().enumerate() {
            assert!(same(e[c], series.values[k]), "estimate[{c}] at step {k}");
        }
        assert_eq!(intro.rule_firing.len(), self.rules.len(), "rule count");
        for (r, series) in self.rules.iter().enumerate() {
            assert!(
                same(intro.rule_firing[r], series[k]),
                "rule {} at step {k}: replay {:?}, recorded {:?}",
                names[r],
                intro.rule_firing[r],
                series[k]
            );
        }
    }
}

/// What the Python reader found in an .rrd file.
#[derive(Debug)]
pub struct Recording {
    /// Recording stores.
    pub recordings: u64,
    /// Blueprint stores.
    pub blueprints: u64,
    /// Application id of the first recording.
    pub application_id: Option<String>,
    /// Scalar entities.
    pub scalars: BTreeMap<String, Rows>,
    /// Text-log entities.
    pub logs: BTreeMap<String, Vec<LogLine>>,
    /// Static components by entity.
    pub statics: BTreeMap<String, serde_json::Value>,
    /// Names of the blueprint's views (if asked for).
    pub views: Vec<String>,
}

fn float(v: &serde_json::Value) -> f64 {
    f64::from_bits(
        v.as_u64()
            .unwrap_or_else(|| panic!("expected the bits of a double, got {v}")),
    )
}

fn ints(v: &serde_json::Value) -> Vec<i64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_i64().unwrap_or(i64::MIN))
        .collect()
}

/// Bitwise equality, NaN equal to NaN.
pub fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

impl Recording {
    /// Reads `path` with the Python reader; `blueprint` also lists the blueprint's views.
    pub fn read(path: &Path, blueprint: bool) -> Self {
        let mut args = vec![path.as_os_str()];
        if blueprint {
            args.push(std::ffi::OsStr::new("--blueprint"));
        }
        let text = python::run_script(include_str!("read_rrd.py"), &args);
        let v: serde_json::Value = serde_json::from_str(&text).expect("read_rrd.py prints JSON");
        let mut scalars = BTreeMap::new();
        for (path, s) in v["scalars"].as_object().expect("scalars") {
            let values = s["bits"]
                .as_array()
                .expect("bits")
                .iter()
                .map(|row| row.as_array().expect("a row").iter().map(float).collect())
                .collect();
            scalars.insert(
                path.clone(),
                Rows {
                    step: ints(&s["step"]),
                    sim_time_ns: ints(&s["sim_time_ns"]),
                    wall_time_ns: ints(&s["wall_time_ns"]),
                    values,
                },
            );
        }
        let mut logs = BTreeMap::new();
        for (path, lines) in v["logs"].as_object().expect("logs") {
            let lines = lines
                .as_array()
                .expect("lines")
                .iter()
                .map(|l| LogLine {
                    step: l["step"].as_i64().expect("step"),
                    level: l["level"].as_str().unwrap_or("").to_string(),
                    text: l["text"].as_str().unwrap_or("").to_string(),
                })
                .collect();
            logs.insert(path.clone(), lines);
        }
        let statics = v["static"]
            .as_object()
            .expect("static")
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let views = v["views"]
            .as_array()
            .map(|a| a.iter().filter_map(|x| x.as_str().map(str::to_string)).collect())
            .unwrap_or_default();
        Recording {
            recordings: v["recordings"].as_u64().expect("recordings"),
            blueprints: v["blueprints"].as_u64().expect("blueprints"),
            application_id: v["application_id"].as_str().map(str::to_string),
            scalars,
            logs,
            statics,
            views,
        }
    }

    /// The rows of `path`; panics if it was not recorded.
    pub fn rows(&self, path: &str) -> &Rows {
        self.scalars.get(path).unwrap_or_else(|| {
            panic!(
                "{path} not recorded; recorded: {:?}",
                self.scalars.keys().collect::<Vec<_>>()
            )
        })
    }

    /// A series that must have exactly one row for each step `first..first + steps`, one
    /// value per row; returned in step order.
    pub fn dense_steps(&self, path: &str, first: i64, steps: u64) -> Dense {
        let rows = self.rows(path);
        let mut order: Vec<usize> = (0..rows.step.len()).collect();
        order.sort_by_key(|&i| rows.step[i]);
        let sorted: Vec<i64> = order.iter().map(|&i| rows.step[i]).collect();
        let expected: Vec<i64> = (first..first + steps as i64).collect();
        if sorted != expected {
            let dups = sorted.windows(2).filter(|w| w[0] == w[1]).count();
            panic!(
                "{path}: expected one row per step {first}..{}, got {} rows ({dups} duplicates, first {:?}, last {:?})",
                first + steps as i64,
                sorted.len(),
                sorted.first(),
                sorted.last()
            );
        }
        let values = order
            .iter()
            .map(|&i| {
                let row = &rows.values[i];
                assert_eq!(row.len(), 1, "{path}: row {i} has {} values", row.len());
                row[0]
            })
            .collect();
        let sim_time_ns = order.iter().map(|&i| rows.sim_time_ns[i]).collect();
        Dense { values, sim_time_ns }
    }

    /// An entity of `width` lines (e.g. `plant/measured_state`, a rule base under
    /// `controller/rules`) that must have exactly one row for each step `0..steps`, `width`
    /// values per row; returned as one series per line, in step order.
    pub fn dense_lines(&self, path: &str, steps: u64, width: usize) -> Vec<Vec<f64>> {
        let rows = self.rows(path);
        let mut order: Vec<usize> = (0..rows.step.len()).collect();
        order.sort_by_key(|&i| rows.step[i]);
        let sorted: Vec<i64> = order.iter().map(|&i| rows.step[i]).collect();
        let expected: Vec<i64> = (0..steps as i64).collect();
        assert!(
            sorted == expected,
            "{path}: expected one row per step 0..{steps}, got {} rows (first {:?}, last {:?})",
            sorted.len(),
            sorted.first(),
            sorted.last()
        );
        let mut lines = vec![Vec::with_capacity(steps as usize); width];
        for &i in &order {
            let row = &rows.values[i];
            assert_eq!(
                row.len(),
                width,
                "{path}: row {i} has {} values, not {width}",
                row.len()
            );
            for (line, v) in lines.iter_mut().zip(row) {
                line.push(*v);
            }
        }
        lines
    }

    /// Every telemetry rule's firing strength at each step `0..steps`, in telemetry order,
    /// read from the rule-base entities of `groups` (one row per step each).
    pub fn rule_series(&self, groups: &[monitor::paths::RuleGroup], steps: u64) -> Vec<Vec<f64>> {
        let count = groups.iter().map(|g| g.rules.len()).sum();
        let mut out = vec![Vec::new(); count];
        for g in groups {
            let lines = self.dense_lines(&format!("/{}", g.path), steps, g.rules.len());
            for (&r, line) in g.rules.iter().zip(lines) {
                out[r] = line;
            }
        }
        out
    }

    /// What the recording holds of a QRC controller over steps `0..steps`, for a replay of
    /// the controller to be compared with: the measured state it was fed and its telemetry
    /// (`Q_L`, estimate, the firing strength of every rule of `groups`).
    pub fn controller_record(&self, groups: &[monitor::paths::RuleGroup], steps: u64) -> ControllerRecord {
        let measured = self.rows("/plant/measured_state");
        let mut by_step: Vec<(i64, &Vec<f64>)> = measured.step.iter().copied().zip(&measured.values).collect();
        by_step.sort_by_key(|s| s.0);
        let measured_state = (0..steps as usize)
            .map(|k| {
                let (step, v) = by_step
                    .get(k)
                    .unwrap_or_else(|| panic!("no measured_state at step {k}"));
                assert_eq!(*step, k as i64, "measured_state: one row per step");
                [v[0], v[1], v[2], v[3]]
            })
            .collect();
        ControllerRecord {
            measured_state,
            q_l: self.dense_series("/controller/q_l", steps),
            estimate: ["x1", "x2", "x1_dot", "x2_dot"]
                .iter()
                .map(|c| self.dense_series(&format!("/controller/estimate/{c}"), steps))
                .collect(),
            // One entity per rule base, one row per step holding all its rules.
            rules: self.rule_series(groups, steps),
        }
    }

    /// [`Self::dense_steps`] from step 0.
    pub fn dense_series(&self, path: &str, steps: u64) -> Dense {
        self.dense_steps(path, 0, steps)
    }

    /// Lines of `/events` that are deadline misses.
    pub fn deadline_miss_events(&self) -> usize {
        self.deadline_miss_logs().count()
    }

    /// The steps of the deadline-miss events, sorted.
    pub fn deadline_miss_steps(&self) -> Vec<i64> {
        let mut steps: Vec<i64> = self.deadline_miss_logs().map(|l| l.step).collect();
        steps.sort();
        steps
    }

    /// The deadline-miss text events.
    pub fn deadline_miss_logs(&self) -> impl Iterator<Item = &LogLine> {
        self.logs
            .get("/events")
            .into_iter()
            .flatten()
            .filter(|l| l.text.starts_with("deadline miss"))
    }
}

/// A CSV written by the testbench (header line, then rows of numbers).
pub struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Csv {
    /// Reads `path`.
    pub fn read(path: &Path) -> Self {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut lines = text.lines();
        let header = lines.next().expect("a header").split(',').map(str::to_string).collect();
        let rows = lines
            .map(|l| {
                l.split(',')
                    .map(|x| x.parse::<f64>().unwrap_or_else(|e| panic!("{x:?}: {e}")))
                    .collect()
            })
            .collect();
        Csv { header, rows }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows.len()
    }

    /// One column by name.
    pub fn column(&self, name: &str) -> Vec<f64> {
        let i = self
            .header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header));
        self.rows.iter().map(|r| r[i]).collect()
    }
}
