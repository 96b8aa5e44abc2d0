//! What-if replay: a recorded run re-run in process, deterministically, through the recorded
//! controller or another one (docs/replay.md).
//!
//! A real-time run is not reproducible by running it again (the machine's misses differ every
//! time), but what made it what it was is recorded: the config and seed (so the plant and its
//! noise), and per step whether the plant got its answer in time, which samples the controller
//! stepped on, and the faults injected. [`closed_loop`] re-runs the experiment with those
//! re-applied at the same steps and the same miss policy ([`Settler`]); through the recorded
//! controller it reproduces the recorded trajectory bit for bit. [`open_loop`] feeds the
//! recorded sensor samples to a controller and compares its commands with the recorded ones.
//!
//! The recording is read elsewhere (the monitor's `.rrd` reader); this module takes it as a
//! [`Recorded`]: plain per-step data.

use crate::plant_loop::{Settler, StepAnswer};
use crate::run_config::RunConfig;
use controller_rt::{Controller, ControllerConfig};
use plant_rt::SensorReading;
use plant_rt::metrics::Metrics;
use plant_rt::rig::{Rig, StepRecord};
use serde::Serialize;
use wire_contract::Answer;

/// A fault that changed what a step's answer did, as the recording shows it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StepFault {
    /// The controller computed the answer but it was not sent.
    Drop,
    /// The controller's command was replaced by this value before it was sent.
    Corrupt,
}

/// One recorded controller step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedStep {
    /// The sensor sample the controller was sent (absent when the recording lost it).
    pub reading: Option<SensorReading>,
    /// The command the controller sent for this step, as the monitor received it.
    pub u_command_n: Option<f64>,
    /// The controller stepped on this sample (its telemetry of the step, or, for a controller
    /// that publishes none, an answer or an answered step): whether or not its answer was
    /// sent, on time or at all.
    pub controller_stepped: bool,
    /// The plant did not get a valid answer in time: it applied its miss policy.
    pub missed: bool,
    /// A fault injected at this step.
    pub fault: Option<StepFault>,
    /// The controller process was restarted before this step (a fresh controller answers it).
    pub controller_restarted: bool,
    /// The true state at this step, `[x1, x2, x1_dot, x2_dot]`.
    pub state: Option<[f64; 4]>,
}

/// A recorded run, as replay needs it.
#[derive(Debug, Clone)]
pub struct Recorded {
    /// The run config that ran (the resolved config of the recording, its seed applied).
    pub config: RunConfig,
    /// Step `n` at index `n`, up to the last step the recording holds completely.
    pub steps: Vec<RecordedStep>,
    /// What the recording lacks that replay would need, one line each (empty: nothing).
    pub gaps: Vec<String>,
}

/// One step of a replay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReplayStep {
    /// The step record (measured, true, the command held over the next period).
    pub record: StepRecord,
    /// The controller's own command at this step, if it stepped (before faults and policy).
    pub controller_u_n: Option<f64>,
}

/// A replay's result.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayOutcome {
    /// The paper's metrics of the replayed trajectory.
    pub metrics: Metrics,
    /// Steps replayed.
    pub steps: u64,
    /// Steps settled by the miss policy: the recorded misses, plus answers of the replayed
    /// controller the plant would have refused (not finite, out of range).
    pub misses: u64,
    /// Of [`Self::misses`], answers of the replayed controller that were refused.
    pub refused_answers: u64,
    /// Every step.
    #[serde(skip)]
    pub trajectory: Vec<ReplayStep>,
}

/// Why a replay cannot start: one line naming what is wrong.
pub type ReplayError = config_file::FieldError;

/// Closed-loop replay: the recorded experiment re-run with the recorded misses, the
/// controller's recorded sampling and the injected faults re-applied at their steps, through
/// `controller` (the recorded one when `None`).
pub fn closed_loop(recorded: &Recorded, controller: Option<&ControllerConfig>) -> Result<ReplayOutcome, ReplayError> {
    let config = &recorded.config;
    let period_s = config.run.controller_period_s;
    let controller_config = controller.unwrap_or(&config.controller);
    let mut controller = Controller::from_config(controller_config, period_s)?;
    let mut rig = config.rig()?;
    let rt = &config.realtime;
    let mut settler = Settler::new(rt.on_miss, rt.stop_after_consecutive_misses);
    let mut trajectory = Vec::with_capacity(recorded.steps.len());
    let mut refused = 0u64;
    for rec in &recorded.steps {
        if rig.finished() {
            break;
        }
        if rec.controller_restarted {
            controller = Controller::from_config(controller_config, period_s)?;
        }
        let reading = rig.reading();
        let truth = rig.true_state();
        let controller_u_n = rec.controller_stepped.then(|| controller.step(&reading));
        let answer = match (rec.missed, rec.fault, controller_u_n) {
            (true, _, _) | (false, _, None) => Answer::Missing,
            (false, Some(StepFault::Corrupt), Some(_)) => Answer::OnTime,
            (false, _, Some(u)) if acceptable(u, rt.command_limit_n) => Answer::OnTime,
            (false, _, Some(u)) => {
                refused += 1;
                if u.is_finite() {
                    Answer::OutOfRange
                } else {
                    Answer::NotFinite
                }
            }
        };
        let u_n = match (rec.fault, rec.u_command_n) {
            (Some(StepFault::Corrupt), Some(sent)) => sent,
            _ => controller_u_n.unwrap_or(0.0),
        };
        let settled = settler.settle(&StepAnswer {
            code: answer,
            u_n,
            ..StepAnswer::NONE
        });
        trajectory.push(ReplayStep {
            record: StepRecord::new(&reading, &truth, settled.applied_n),
            controller_u_n,
        });
        rig.advance(settled.applied_n);
        if settled.safe_stop {
            break;
        }
    }
    Ok(ReplayOutcome {
        metrics: rig.metrics(),
        steps: trajectory.len() as u64,
        misses: settler.misses.total,
        refused_answers: refused,
        trajectory,
    })
}

/// What the plant accepts as a command (`check_actuator`'s value rule).
fn acceptable(u: f64, limit_n: f64) -> bool {
    u.is_finite() && u.abs() <= limit_n
}

/// One step of an open-loop replay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OpenLoopStep {
    /// Step.
    pub step: u64,
    /// The recorded command, N.
    pub recorded_u_n: Option<f64>,
    /// The replayed controller's command, N.
    pub replayed_u_n: f64,
}

/// Open-loop replay: the recorded sensor samples, in order, into `controller` (the recorded
/// one when `None`), on the samples the recorded controller stepped on.
pub fn open_loop(recorded: &Recorded, controller: Option<&ControllerConfig>) -> Result<Vec<OpenLoopStep>, ReplayError> {
    let period_s = recorded.config.run.controller_period_s;
    let controller_config = controller.unwrap_or(&recorded.config.controller);
    let mut controller = Controller::from_config(controller_config, period_s)?;
    let mut out = Vec::with_capacity(recorded.steps.len());
    for (n, rec) in recorded.steps.iter().enumerate() {
        if rec.controller_restarted {
            controller = Controller::from_config(controller_config, period_s)?;
        }
        let Some(reading) = rec.reading.filter(|_| rec.controller_stepped) else {
            continue;
        };
        out.push(OpenLoopStep {
            step: n as u64,
            recorded_u_n: rec.u_command_n,
            replayed_u_n: controller.step(&reading),
        });
    }
    Ok(out)
}

/// Where two runs part.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Divergence {
    /// Steps compared.
    pub steps_compared: u64,
    /// The first step whose command or true state differs (absent: bit for bit equal).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_differing_step: Option<u64>,
    /// Largest |delta u| of the commands held, N.
    pub max_abs_delta_u_n: f64,
    /// Largest |delta y| of the true `y = x2`, m.
    pub max_abs_delta_y_m: f64,
}

impl Divergence {
    /// Compares `(u, state)` pairs of the original and the replay, step by step.
    pub fn of(pairs: impl Iterator<Item = (u64, Option<(f64, [f64; 4])>, (f64, [f64; 4]))>) -> Self {
        let mut d = Divergence::default();
        for (step, original, replay) in pairs {
            let Some((u0, x0)) = original else { continue };
            let (u1, x1) = replay;
            d.steps_compared += 1;
            let same = u0.to_bits() == u1.to_bits() && x0.iter().zip(&x1).all(|(a, b)| a.to_bits() == b.to_bits());
            if !same && d.first_differing_step.is_none() {
                d.first_differing_step = Some(step);
            }
            d.max_abs_delta_u_n = d.max_abs_delta_u_n.max((u1 - u0).abs());
            d.max_abs_delta_y_m = d.max_abs_delta_y_m.max((x1[1] - x0[1]).abs());
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closed_loop::ClosedLoop;
    use std::path::Path;

    fn config(name: &str) -> RunConfig {
        let mut c =
            RunConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs").join(name)).expect("config");
        c.run.duration_s = 2.0;
        c
    }

    /// A recording of an in-process run with the given per-step misses and faults, made by
    /// running the same logic forwards (the plant's settler) and writing down what it saw.
    fn record(config: &RunConfig, missed: impl Fn(u64) -> bool, fault: impl Fn(u64) -> Option<StepFault>) -> Recorded {
        let mut rig = config.rig().expect("rig");
        let mut c = Controller::from_config(&config.controller, config.run.controller_period_s).expect("controller");
        let mut settler = Settler::new(config.realtime.on_miss, None);
        let mut steps = Vec::new();
        while !rig.finished() {
            let n = rig.sample();
            let reading = rig.reading();
            let truth = rig.true_state();
            let u = c.step(&reading);
            let f = fault(n);
            let sent = match f {
                Some(StepFault::Corrupt) => 0.25,
                _ => u,
            };
            let miss = missed(n) || f == Some(StepFault::Drop);
            let s = settler.settle(&StepAnswer {
                code: if miss { Answer::Late } else { Answer::OnTime },
                u_n: sent,
                ..StepAnswer::NONE
            });
            steps.push(RecordedStep {
                reading: Some(reading),
                u_command_n: (f != Some(StepFault::Drop)).then_some(sent),
                controller_stepped: true,
                missed: miss,
                fault: f,
                controller_restarted: false,
                state: Some(truth.state),
            });
            rig.advance(s.applied_n);
        }
        Recorded {
            config: config.clone(),
            steps,
            gaps: Vec::new(),
        }
    }

    #[test]
    fn a_run_without_misses_replays_to_the_in_process_run_bit_for_bit() {
        let c = config("scenario1_comp1.toml");
        let rec = record(&c, |_| false, |_| None);
        let replay = closed_loop(&rec, None).expect("replays");
        let mut direct = Vec::new();
        let outcome = ClosedLoop::new(&c).expect("builds").run(|s| direct.push(*s));
        assert_eq!(replay.trajectory.len(), direct.len());
        for (p, d) in replay.trajectory.iter().zip(&direct) {
            assert_eq!(&p.record, d, "step {}", d.step);
        }
        assert_eq!(format!("{:?}", replay.metrics), format!("{:?}", outcome.metrics));
    }

    #[test]
    fn misses_drops_and_corrupt_commands_are_reapplied_at_their_steps() {
        let c = config("scenario1_qrc_b_pfi.toml");
        let missed = |n: u64| (100..130).contains(&n) || n % 97 == 5;
        let fault = |n: u64| match n {
            300 | 301 => Some(StepFault::Drop),
            400 => Some(StepFault::Corrupt),
            _ => None,
        };
        let rec = record(&c, missed, fault);
        let replay = closed_loop(&rec, None).expect("replays");
        let misses = rec.steps.iter().filter(|s| s.missed).count() as u64;
        assert_eq!(replay.misses, misses);
        for (n, (r, p)) in rec.steps.iter().zip(&replay.trajectory).enumerate() {
            assert_eq!(Some(p.record.state), r.state, "state of step {n}");
        }
        // a changed controller through the same misses: a different trajectory, same misses
        let lqr = config("scenario1_lqr.toml").controller;
        let changed = closed_loop(&rec, Some(&lqr)).expect("replays");
        assert_eq!(changed.misses, misses);
        assert_ne!(
            changed.trajectory[200].record.state,
            replay.trajectory[200].record.state
        );
    }

    #[test]
    fn open_loop_through_the_recorded_controller_gives_every_recorded_command() {
        let c = config("scenario1_qrc_a_pfi.toml");
        let rec = record(&c, |n| n % 50 == 0, |n| (n == 70).then_some(StepFault::Drop));
        let steps = open_loop(&rec, None).expect("replays");
        assert_eq!(steps.len(), rec.steps.len(), "every sample was stepped on");
        for s in &steps {
            if let Some(u) = s.recorded_u_n {
                assert_eq!(u.to_bits(), s.replayed_u_n.to_bits(), "step {}", s.step);
            }
        }
    }

    #[test]
    fn samples_the_controller_skipped_are_skipped_again() {
        let c = config("scenario1_lqg.toml");
        let mut rec = record(&c, |_| false, |_| None);
        // the controller stalled over steps 10..13: those were missed and never answered
        for s in &mut rec.steps[10..13] {
            s.missed = true;
            s.u_command_n = None;
            s.controller_stepped = false;
        }
        let steps = open_loop(&rec, None).expect("replays");
        assert_eq!(steps.len(), rec.steps.len() - 3);
        assert!(steps.iter().all(|s| !(10..13).contains(&s.step)));
        let replay = closed_loop(&rec, None).expect("replays");
        assert!(replay.trajectory[10..13].iter().all(|s| s.controller_u_n.is_none()));
        assert_eq!(replay.misses, 3);
    }

    #[test]
    fn divergence_names_the_first_differing_step_and_the_largest_deltas() {
        let x = [0.0, 1.0, 0.0, 0.0];
        let y = [0.0, 1.5, 0.0, 0.0];
        let d = Divergence::of(
            [
                (0, Some((1.0, x)), (1.0, x)),
                (1, None, (9.0, y)),
                (2, Some((1.0, x)), (0.5, y)),
                (3, Some((1.0, x)), (2.0, x)),
            ]
            .into_iter(),
        );
        assert_eq!(d.steps_compared, 3);
        assert_eq!(d.first_differing_step, Some(2));
        assert_eq!(d.max_abs_delta_u_n, 1.0);
        assert_eq!(d.max_abs_delta_y_m, 0.5);
        assert_eq!(Divergence::of(std::iter::empty()).first_differing_step, None);
    }
}
