//! The summary of a `testbench run`: the children's reports read back (typed, the fields the
//! summary uses) and merged with what the launcher saw into a [`RunSummary`].

use crate::LoopMode;
use crate::WaitStrategy;
use crate::run_config::RunConfig;
use crate::run_summary::{
    BridgeTimingSummary, CommandDetails, ControllerSource, Ended, Events, FaultsReport, LauncherDetails, Misses,
    PlantSource, ProcessEnd, RunSummary, SCHEMA_VERSION, Scheduling, Sources, Supervision, Timing,
};
use crate::stats::LatencySummary;
use plant_rt::metrics::Metrics;
use serde::Deserialize;
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::path::Path;

/// plant-rt's `plant.json` (`crate::plant_loop::PlantReport`), the fields the summary
/// takes from it.
#[derive(Debug, Clone, Deserialize)]
pub(super) struct PlantFile {
    ended: Ended,
    steps: u64,
    metrics: Metrics,
    misses: Misses,
    refused_samples: u64,
    timing: PlantFileTiming,
}

/// `plant.json`'s `timing`.
#[derive(Debug, Clone, Deserialize)]
struct PlantFileTiming {
    clock_source: String,
    scheduling: Scheduling,
    period_s: f64,
    deadline_s: f64,
    wakeup_error: Option<LatencySummary>,
    round_trip: LatencySummary,
    controller_execution: LatencySummary,
}

/// controller-rt's `controller.json` (`crate::controller_loop::ControllerReport`), the
/// fields the summary takes from it.
#[derive(Debug, Clone, Deserialize)]
pub(super) struct ControllerFile {
    scheduling: Scheduling,
    execution: LatencySummary,
    sensor_latency: LatencySummary,
}

/// Reads a child's JSON report: `None` if it wrote none, or (with a warning) if it cannot be
/// read as one.
pub(super) fn read_report<T: DeserializeOwned>(path: &Path) -> Option<T> {
    let text = std::fs::read_to_string(path).ok()?;
    match serde_json::from_str(&text) {
        Ok(r) => Some(r),
        Err(e) => {
            eprintln!("testbench: {}: not a report this launcher reads: {e}", path.display());
            None
        }
    }
}

/// The plant side of the summary: from plant.json, or from the `timing` stream when there is
/// none ([`super::tally::TimingTally::plant_side`]).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct PlantSide {
    pub source: PlantSource,
    pub ended: Ended,
    pub steps: u64,
    pub metrics: Option<Metrics>,
    pub misses: Misses,
    pub refused_samples: Option<u64>,
    pub timing_samples_lost: Option<u64>,
    pub clock_source: Option<String>,
    pub scheduling: Option<Scheduling>,
    pub period_s: f64,
    pub deadline_s: Option<f64>,
    pub wakeup_error: Option<LatencySummary>,
    pub round_trip: LatencySummary,
    pub controller_execution: LatencySummary,
}

impl From<PlantFile> for PlantSide {
    fn from(p: PlantFile) -> Self {
        PlantSide {
            source: PlantSource::PlantJson,
            ended: p.ended,
            steps: p.steps,
            metrics: Some(p.metrics),
            misses: p.misses,
            refused_samples: Some(p.refused_samples),
            timing_samples_lost: None,
            clock_source: Some(p.timing.clock_source),
            scheduling: Some(p.timing.scheduling),
            period_s: p.timing.period_s,
            deadline_s: Some(p.timing.deadline_s),
            wakeup_error: p.timing.wakeup_error,
            round_trip: p.timing.round_trip,
            controller_execution: p.timing.controller_execution,
        }
    }
}

/// The timing section: the plant's view of the loop, controller-rt's of itself.
fn timing(plant: &PlantSide, controller: Option<&ControllerFile>, bridge: Option<BridgeTimingSummary>) -> Timing {
    Timing {
        clock_source: plant.clock_source.clone(),
        plant_scheduling: plant.scheduling.clone(),
        controller_scheduling: controller.map(|c| c.scheduling.clone()),
        period_s: plant.period_s,
        deadline_s: plant.deadline_s,
        wakeup_error: plant.wakeup_error.clone(),
        round_trip: plant.round_trip.clone(),
        controller_execution: controller.map(|c| c.execution.clone()),
        controller_receive_to_publish: plant.controller_execution.clone(),
        sensor_latency: controller.map(|c| c.sensor_latency.clone()),
        bridge,
    }
}

/// Everything a `testbench run` summary is made of.
pub(super) struct RunParts {
    /// The config file as given.
    pub config_file: String,
    pub config: RunConfig,
    pub instance: String,
    pub mode: LoopMode,
    pub wait: WaitStrategy,
    pub rt_requested: bool,
    pub interrupted: bool,
    pub processes: BTreeMap<String, ProcessEnd>,
    pub plant: PlantSide,
    pub controller: Option<ControllerFile>,
    /// The bridge's timing; `None` without a remote controller.
    pub bridge: Option<BridgeTimingSummary>,
    pub events: Events,
    /// `None` when the run had no faults.
    pub faults: Option<FaultsReport>,
    pub supervision: Supervision,
    pub recordings: Vec<String>,
    pub shm_leftovers_removed: usize,
}

/// The summary of a `testbench run`.
pub(super) fn build(p: RunParts) -> RunSummary {
    let ok = p.processes.values().all(|e| e.ok) && !p.interrupted;
    let details = CommandDetails::Run(Box::new(LauncherDetails {
        instance: p.instance,
        wait: p.wait,
        rt_requested: p.rt_requested,
        interrupted: p.interrupted,
        misses: p.plant.misses,
        refused_samples: p.plant.refused_samples,
        timing_samples_lost: p.plant.timing_samples_lost,
        timing: timing(&p.plant, p.controller.as_ref(), p.bridge),
        sources: Sources {
            plant: p.plant.source,
            controller: p.controller.as_ref().map(|_| ControllerSource::ControllerJson),
        },
        processes: p.processes,
        events: p.events,
        faults: p.faults,
        supervision: p.supervision,
        shm_leftovers_removed: p.shm_leftovers_removed,
    }));
    RunSummary {
        schema_version: SCHEMA_VERSION,
        command: details.command(),
        config_file: p.config_file,
        mode: p.mode.into(),
        ok,
        ended: p.plant.ended,
        steps: p.plant.steps,
        metrics: p.plant.metrics,
        details,
        recordings: p.recordings,
        config: p.config,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller_loop::{ControllerEnd, ControllerReport, InjectedCounts};
    use crate::launcher::tally::TimingTally;
    use crate::launcher::tally::tests::timing as step_timing;
    use crate::os::SchedulingReport;
    use crate::plant_loop::{EndReason, MissCounts, PlantReport, PlantTiming};
    use crate::run_summary::SummaryCommand;
    use crate::stats::LatencyRecorder;
    use plant_rt::metrics::Settling;
    use wire_contract::answer;

    fn latency(values: &[u64]) -> LatencySummary {
        let mut r = LatencyRecorder::new();
        for v in values {
            r.record(*v);
        }
        r.summary()
    }

    fn scheduling(policy: &str) -> SchedulingReport {
        SchedulingReport {
            policy: policy.into(),
            priority: Some(80),
            memory_locked: true,
            cpu: Some(1),
            warnings: vec!["a warning".into()],
        }
    }

    fn metrics() -> Metrics {
        Metrics {
            t_y: Settling::Settled { time_s: 9.5 },
            t_l: Settling::Unstable,
            y_max_m: 0.25,
            y_abs_max_m: 0.3,
            u_abs_max_n: 1.5,
            effort_abs_n_s: 2.5,
            effort_signed_n_s: -1.0,
            overshoot_percent: Some(3.0),
            diverged_at_s: None,
            simulated_s: 10.0,
        }
    }

    /// plant-rt's report as plant-rt writes it.
    fn plant_json() -> String {
        let report = PlantReport {
            instance: "i".into(),
            mode: "realtime",
            wait: "busy_poll",
            on_miss: "hold_last",
            ended: EndReason::SafeStop,
            plant_fault: None,
            steps: 1234,
            total_steps: 10_000,
            metrics: metrics(),
            misses: MissCounts {
                total: 7,
                late: 1,
                missing: 2,
                wrong_sequence: 0,
                not_finite: 3,
                out_of_range: 1,
                bad_version: 0,
                max_consecutive: 4,
            },
            refused_samples: 5,
            stale_answers: 0,
            receive_errors: 0,
            liveness_errors: 0,
            publish_errors: 0,
            events: Vec::new(),
            timing: PlantTiming {
                clock_source: "CLOCK_MONOTONIC",
                scheduling: scheduling("SCHED_FIFO"),
                period_s: 1e-3,
                deadline_s: 5e-4,
                spin_margin_s: 5e-5,
                wakeup_error: Some(latency(&[1_000, 2_000])),
                round_trip: latency(&[40_000, 60_000, 80_000]),
                controller_execution: latency(&[10_000]),
                liveness_check: latency(&[]),
                event_deadline_overruns: 0,
                wall_time_s: 1.2,
            },
            recorded: Vec::new(),
        };
        serde_json::to_string(&report).expect("json")
    }

    /// controller-rt's report as controller-rt writes it.
    fn controller_json() -> String {
        let report = ControllerReport {
            instance: "i".into(),
            mode: "realtime",
            wait: "busy_poll",
            ended: ControllerEnd::EndOfRun,
            answered: 1234,
            skipped_samples: 0,
            refused_samples: 0,
            resets: 0,
            event_deadline_overruns: 0,
            port_errors: 0,
            clock_source: "CLOCK_MONOTONIC",
            scheduling: scheduling("SCHED_OTHER"),
            execution: latency(&[3_000]),
            sensor_latency: latency(&[5_000, 6_000]),
            receive_to_publish: latency(&[9_000]),
            faults: InjectedCounts::default(),
            rule_names: Vec::new(),
        };
        serde_json::to_string(&report).expect("json")
    }

    fn parts(plant: PlantSide, controller: Option<ControllerFile>) -> RunParts {
        let config_file = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/scenario1_comp1.toml");
        let mut processes = BTreeMap::new();
        processes.insert(
            "plant-rt".to_string(),
            ProcessEnd {
                status: "exit status 0".into(),
                exit_code: Some(0),
                ok: true,
            },
        );
        RunParts {
            config_file: "configs/scenario1_comp1.toml".into(),
            config: RunConfig::load(Path::new(config_file)).expect("config"),
            instance: "inst".into(),
            mode: LoopMode::Realtime,
            wait: WaitStrategy::Event,
            rt_requested: true,
            interrupted: false,
            processes,
            plant,
            controller,
            bridge: None,
            events: Events {
                received: Vec::new(),
                deadline_misses_not_kept: 0,
            },
            faults: None,
            supervision: Supervision {
                config: Default::default(),
                restarts: Vec::new(),
                ended_before_restart: Vec::new(),
            },
            recordings: Vec::new(),
            shm_leftovers_removed: 3,
        }
    }

    fn json(s: &RunSummary) -> serde_json::Value {
        serde_json::from_str(&s.to_json().expect("json")).expect("parse")
    }

    #[test]
    fn plant_and_controller_reports_as_the_processes_write_them_read_back() {
        let plant: PlantFile = serde_json::from_str(&plant_json()).expect("plant.json");
        let controller: ControllerFile = serde_json::from_str(&controller_json()).expect("controller.json");
        let side = PlantSide::from(plant);
        assert_eq!(side.ended, Ended::SafeStop);
        assert_eq!(side.steps, 1234);
        assert_eq!(side.metrics, Some(metrics()));
        assert_eq!(
            (side.misses.total, side.misses.not_finite, side.misses.max_consecutive),
            (7, 3, 4)
        );
        assert_eq!(side.refused_samples, Some(5));
        assert_eq!(side.scheduling.as_ref().map(|s| s.policy.as_str()), Some("SCHED_FIFO"));
        assert_eq!(side.round_trip, latency(&[40_000, 60_000, 80_000]));
        assert_eq!(controller.sensor_latency, latency(&[5_000, 6_000]));
    }

    #[test]
    fn a_run_summary_puts_every_report_value_at_its_place() {
        let plant = PlantSide::from(serde_json::from_str::<PlantFile>(&plant_json()).expect("plant"));
        let controller = serde_json::from_str::<ControllerFile>(&controller_json()).expect("controller");
        let s = build(parts(plant, Some(controller)));
        assert_eq!(s.command, SummaryCommand::Run);
        let v = json(&s);
        assert_eq!(v["schema_version"], SCHEMA_VERSION);
        assert_eq!(v["command"], "run");
        assert_eq!(v["mode"], "realtime");
        assert_eq!(v["wait"], "event");
        assert_eq!(v["instance"], "inst");
        assert_eq!(v["ok"], true);
        assert_eq!(v["ended"], "safe_stop");
        assert_eq!(v["steps"], 1234);
        assert_eq!(v["metrics"]["t_y"]["time_s"], 9.5);
        assert_eq!(v["misses"]["out_of_range"], 1);
        assert_eq!(v["refused_samples"], 5);
        assert!(v.get("timing_samples_lost").is_none(), "plant.json has every step");
        let t = &v["timing"];
        assert_eq!(t["clock_source"], "CLOCK_MONOTONIC");
        assert_eq!(t["plant_scheduling"]["policy"], "SCHED_FIFO");
        assert_eq!(t["controller_scheduling"]["policy"], "SCHED_OTHER");
        assert_eq!(t["deadline_s"], 5e-4);
        assert_eq!(t["wakeup_error"]["count"], 2);
        assert_eq!(t["round_trip"]["count"], 3);
        assert_eq!(t["controller_execution"]["count"], 1, "controller-rt's own step time");
        assert_eq!(t["controller_receive_to_publish"]["count"], 1, "the plant's view");
        assert_eq!(t["sensor_latency"]["count"], 2);
        assert_eq!(v["sources"]["plant"], "plant.json");
        assert_eq!(v["sources"]["controller"], "controller.json");
        assert_eq!(v["processes"]["plant-rt"]["exit_code"], 0);
        assert_eq!(v["supervision"]["max_restarts"], 100);
        assert_eq!(v["shm_leftovers_removed"], 3);
        assert!(v.get("faults").is_none(), "no faults configured");
        assert!(v.get("recordings").is_none(), "no monitor");
        assert!(v.get("simulation").is_none());
        assert!(v["config"]["run"].is_object());
    }

    #[test]
    fn absent_reports_are_absent_not_named() {
        let mut tally = TimingTally::new(4);
        tally.add(&step_timing(0, answer::ON_TIME, 40_000));
        tally.add(&step_timing(1, answer::MISSING, 0));
        let mut p = parts(tally.plant_side(false, 1e-3, 5e-4, true), None);
        p.interrupted = true;
        let v = json(&build(p));
        assert_eq!(v["ok"], false, "interrupted");
        assert_eq!(v["sources"]["plant"], "timing stream (no plant.json: external plant)");
        assert!(v["sources"].get("controller").is_none());
        assert_eq!(v["ended"], "run_ended_event");
        assert_eq!(v["steps"], 2);
        assert_eq!(v["timing_samples_lost"], 0);
        assert_eq!(v["misses"]["missing"], 1);
        for absent in ["metrics", "refused_samples"] {
            assert!(v.get(absent).is_none(), "{absent}");
        }
        for absent in [
            "clock_source",
            "plant_scheduling",
            "controller_scheduling",
            "deadline_s",
            "wakeup_error",
            "controller_execution",
            "sensor_latency",
        ] {
            assert!(v["timing"].get(absent).is_none(), "timing.{absent}");
        }
        assert_eq!(v["timing"]["round_trip"]["count"], 1);
        assert_eq!(v["timing"]["controller_receive_to_publish"]["count"], 1);
    }

    #[test]
    fn a_failed_process_makes_the_run_not_ok() {
        let plant = PlantSide::from(serde_json::from_str::<PlantFile>(&plant_json()).expect("plant"));
        let mut p = parts(plant, None);
        p.processes.insert(
            "controller-rt".into(),
            ProcessEnd {
                status: "killed by signal 9".into(),
                exit_code: None,
                ok: false,
            },
        );
        let v = json(&build(p));
        assert_eq!(v["ok"], false);
        assert!(v["processes"]["controller-rt"].get("exit_code").is_none());
    }

    #[test]
    fn a_report_that_is_not_one_is_not_read() {
        let dir = std::env::temp_dir().join(format!("launcher_summary_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let bad = dir.join("plant.json");
        std::fs::write(&bad, "{\"steps\": 1}").expect("write");
        assert!(read_report::<PlantFile>(&bad).is_none());
        assert!(read_report::<PlantFile>(&dir.join("missing.json")).is_none());
        std::fs::write(&bad, plant_json()).expect("write");
        assert!(read_report::<PlantFile>(&bad).is_some());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
