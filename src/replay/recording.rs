//! A recording read back ([`monitor::readback`]) turned into what replay needs
//! ([`hil_runtime::replay::Recorded`]): the config that ran, and per step the sensor sample,
//! the command sent, whether the plant missed the step, the faults and restarts.

use anyhow::Context;
use hil_runtime::replay::{Recorded, RecordedStep, StepFault};
use hil_runtime::run_config::RunConfig;
use monitor::paths;
use monitor::readback::Readback;
use plant_rt::SensorReading;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where a replay's recording comes from.
#[derive(Debug, Clone)]
pub struct Source {
    /// The `.rrd` file.
    pub recording: PathBuf,
    /// The run folder, when SOURCE was one (its `config.toml` and rule bases are used).
    pub run_folder: Option<PathBuf>,
}

impl Source {
    /// A run folder (its `recording.rrd`) or a bare `.rrd` file.
    pub fn of(path: &Path) -> anyhow::Result<Self> {
        if path.is_dir() {
            let recording = path.join("recording.rrd");
            anyhow::ensure!(
                recording.is_file(),
                "{}: a run folder without recording.rrd (run it with the monitor)",
                path.display()
            );
            return Ok(Source {
                recording,
                run_folder: Some(path.to_path_buf()),
            });
        }
        anyhow::ensure!(path.is_file(), "{}: no such run folder or recording", path.display());
        Ok(Source {
            recording: path.to_path_buf(),
            run_folder: None,
        })
    }
}

/// The run config of a recording: its resolved text (`run/config`), loaded where its rule
/// bases are (the run folder; else the copies the recording holds, `run/files`, written
/// under `scratch`; else the folder of the config file it names, then the recording's
/// folder), with the recorded seed.
pub fn config_of(rb: &Readback, source: &Source, scratch: &Path) -> anyhow::Result<RunConfig> {
    let file = source.recording.display().to_string();
    let text = rb
        .config_text
        .as_deref()
        .ok_or_else(|| anyhow::anyhow!("{file}: run/config: the recording holds no run config"))?;
    let candidates: Vec<PathBuf> = match &source.run_folder {
        Some(dir) => vec![dir.join("config.toml")],
        None => {
            let held = write_held_files(rb, text, scratch)?;
            let recorded = rb.info.get("config_file").map(PathBuf::from);
            let beside = source.recording.with_file_name("config.toml");
            held.into_iter().chain(recorded).chain([beside]).collect()
        }
    };
    // the first place where it loads (its rule bases found); the last error otherwise
    let mut last = None;
    for at in &candidates {
        match RunConfig::parse(text, &at.display().to_string()) {
            Ok(mut config) => {
                if let Some(seed) = rb.info.get("seed").and_then(|s| s.parse().ok()) {
                    config.run.seed = seed;
                }
                return Ok(config);
            }
            Err(e) => last = Some(e),
        }
    }
    match last {
        Some(e) => Err(anyhow::anyhow!(
            "{file}: run/config (read as {}): {}: {}",
            e.file,
            e.field,
            e.message
        )),
        None => Err(anyhow::anyhow!("{file}: run/config: nowhere to load it from")),
    }
}

/// The config text and the files the recording holds, written to `scratch` at the paths the
/// config names them by (relative ones inside it only); `scratch/config.toml`, or `None` when
/// the recording holds no files.
fn write_held_files(rb: &Readback, text: &str, scratch: &Path) -> anyhow::Result<Option<PathBuf>> {
    if rb.files.is_empty() {
        return Ok(None);
    }
    std::fs::create_dir_all(scratch).with_context(|| format!("creating {}", scratch.display()))?;
    for (named, body) in &rb.files {
        let rel = Path::new(named);
        if rel.is_absolute() || rel.components().any(|c| matches!(c, std::path::Component::ParentDir)) {
            continue;
        }
        let to = scratch.join(rel);
        if let Some(parent) = to.parent() {
            std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
        }
        std::fs::write(&to, body).with_context(|| format!("writing {}", to.display()))?;
    }
    let config = scratch.join("config.toml");
    std::fs::write(&config, text).with_context(|| format!("writing {}", config.display()))?;
    Ok(Some(config))
}

/// The per-step record of a recording, up to its last complete step.
pub fn recorded(rb: &Readback, config: RunConfig) -> Recorded {
    let mut gaps = Vec::new();
    let y = rb.scalar_by_step(paths::Y_MEASURED.path);
    let reference = rb.scalar_by_step(paths::REFERENCE.path);
    let measured = rb.rows_by_step(paths::MEASURED_STATE.path);
    let u_cmd = rb.scalar_by_step(paths::U_CMD.path);
    let truth = [
        rb.scalar_by_step(paths::STATE[0].path),
        rb.scalar_by_step(paths::Y.path),
        rb.scalar_by_step(paths::STATE[1].path),
        rb.scalar_by_step(paths::STATE[2].path),
    ];
    let misses = rb.scalar_by_step(paths::MISSES_TOTAL.path);
    // controller-rt publishes telemetry for every sample it steps on, answer sent or not
    let telemetry = rb.scalar_by_step(paths::Q_L.path);
    if telemetry.is_empty() {
        gaps.push(format!(
            "no {} series (a controller without telemetry): the controller is taken to have \
             stepped on the samples it answered and the steps the plant settled with an answer",
            paths::Q_L.path
        ));
    }
    if misses.is_empty() {
        gaps.push(format!(
            "no {} series (an in-process recording): no step was missed",
            paths::MISSES_TOTAL.path
        ));
    }
    let events = step_events(rb);
    let period_s = config.run.controller_period_s;
    let total = (config.run.duration_s / period_s).round() as u64;
    let steps_in = |m: &BTreeMap<u64, f64>| m.keys().next_back().map_or(0, |&s| s + 1);
    // The plant's streams (sensor, truth, timing) have a row for every step. Every stream is
    // sent in windows of its own, so a file cut short (a killed monitor's) ends each at another
    // step; then a step is complete when the controller's sparse streams (answers, telemetry)
    // reached it too. A run whose plant streams reach the end is whole.
    let plant_end = [&y, &truth[1], &misses]
        .into_iter()
        .filter(|m| !m.is_empty())
        .map(steps_in)
        .fold(total, u64::min);
    let complete = if plant_end >= total {
        total
    } else {
        [&telemetry, &u_cmd]
            .into_iter()
            .filter(|m| !m.is_empty())
            .map(steps_in)
            .fold(plant_end, u64::min)
    };
    let mut steps = Vec::with_capacity(complete as usize);
    let mut previous_misses = 0.0;
    for n in 0..complete {
        let reading = match (y.get(&n), reference.get(&n), measured.get(&n)) {
            (Some(&y_m), Some(&reference_m), Some(x)) if x.len() == 4 => Some(SensorReading {
                step: n,
                time_s: n as f64 * period_s,
                y_m,
                state_measured: [x[0], x[1], x[2], x[3]],
                reference_m,
            }),
            _ => None,
        };
        let missed = match misses.get(&n) {
            Some(&m) => {
                let new = m > previous_misses;
                previous_misses = m;
                new
            }
            None => false,
        };
        let state = match (truth[0].get(&n), truth[1].get(&n), truth[2].get(&n), truth[3].get(&n)) {
            (Some(&a), Some(&b), Some(&c), Some(&d)) => Some([a, b, c, d]),
            _ => None,
        };
        let e = events.get(&n).copied().unwrap_or_default();
        let u_command_n = u_cmd.get(&n).copied();
        // an answer, or a step the plant settled with one, was stepped on whatever the
        // recording kept of the telemetry
        let answered = u_command_n.is_some() || !missed;
        let controller_stepped = if telemetry.is_empty() {
            answered || e.fault == Some(StepFault::Drop)
        } else {
            answered || telemetry.contains_key(&n)
        };
        steps.push(RecordedStep {
            reading,
            u_command_n,
            controller_stepped,
            missed,
            fault: e.fault,
            controller_restarted: e.controller_restarted,
            state,
        });
    }
    let lost = steps.iter().filter(|s| s.reading.is_none()).count();
    if lost > 0 {
        gaps.push(format!(
            "{lost} steps without their sensor sample (open-loop replay skips them)"
        ));
    }
    if complete < total {
        gaps.push(format!(
            "the recording ends at step {} of {total}: replayed up to its last complete step",
            complete.saturating_sub(1)
        ));
    }
    Recorded { config, steps, gaps }
}

#[derive(Debug, Clone, Copy, Default)]
struct StepEvents {
    fault: Option<StepFault>,
    controller_restarted: bool,
}

/// Faults and restarts by step, from the `events` lines (`fault injected: #0.3 drop: ...`,
/// `process restarted: controller-rt restarted ...`).
fn step_events(rb: &Readback) -> BTreeMap<u64, StepEvents> {
    let mut out: BTreeMap<u64, StepEvents> = BTreeMap::new();
    let (injected, _) = monitor::recorder::event_label(wire_contract::event_kind::FAULT_INJECTED);
    let (restarted, _) = monitor::recorder::event_label(wire_contract::event_kind::PROCESS_RESTARTED);
    for (step, text) in &rb.events {
        if let Some(rest) = text.strip_prefix(injected).and_then(|r| r.strip_prefix(": ")) {
            // `#<fault>.<occurrence> <kind>: ...`
            let kind = rest.split_whitespace().nth(1).unwrap_or("");
            let fault = match kind {
                "drop:" => Some(StepFault::Drop),
                "corrupt:" => Some(StepFault::Corrupt),
                _ => None,
            };
            if fault.is_some() {
                out.entry(*step).or_default().fault = fault;
            }
        } else if let Some(rest) = text.strip_prefix(restarted).and_then(|r| r.strip_prefix(": "))
            && rest.starts_with("controller-rt")
        {
            out.entry(*step).or_default().controller_restarted = true;
        }
    }
    out
}
