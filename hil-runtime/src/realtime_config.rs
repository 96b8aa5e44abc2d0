//! `[realtime]`: how the processes run the loop. Read by plant-rt, controller-rt and the
//! launcher; every field has a default, so a config without the section runs in real time
//! at the defaults below.

use serde::{Deserialize, Serialize};
use std::time::Duration;

/// How the plant paces the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum LoopMode {
    /// Wall-clock ticks of `run.controller_period_s` on CLOCK_MONOTONIC; an answer must
    /// arrive within the deadline.
    #[default]
    Realtime,
    /// The plant waits for each answer (up to `lockstep_timeout_s`): deterministic, as fast
    /// as the two processes allow.
    Lockstep,
}

impl LoopMode {
    /// `"realtime"` or `"lockstep"`.
    pub fn name(self) -> &'static str {
        match self {
            LoopMode::Realtime => "realtime",
            LoopMode::Lockstep => "lockstep",
        }
    }
}

/// How a process waits for the sample it answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum WaitStrategy {
    /// Spin on the subscriber (lowest latency, one core busy while waiting; in real-time mode
    /// the controller sleeps until shortly before the next sample is due and spins only then).
    #[default]
    BusyPoll,
    /// Block on the iceoryx2 event service (`sensor_ready` / `actuator_ready`): no spinning,
    /// a wake-up costs tens of microseconds.
    Event,
}

impl WaitStrategy {
    /// `"busy_poll"` or `"event"`.
    pub fn name(self) -> &'static str {
        match self {
            WaitStrategy::BusyPoll => "busy_poll",
            WaitStrategy::Event => "event",
        }
    }
}

/// The command the plant holds over a period whose answer was a miss.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MissPolicy {
    /// Hold the last command that was applied (the in-process loop does the same with a
    /// non-finite command).
    #[default]
    HoldLast,
    /// Apply zero force.
    Zero,
}

impl MissPolicy {
    /// `"hold_last"` or `"zero"`.
    pub fn name(self) -> &'static str {
        match self {
            MissPolicy::HoldLast => "hold_last",
            MissPolicy::Zero => "zero",
        }
    }
}

/// `[realtime]` section. Unknown fields are refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealtimeConfig {
    /// `realtime` or `lockstep`.
    #[serde(default)]
    pub mode: LoopMode,
    /// Time after a sensor sample's tick by which its answer must have arrived, s. Default:
    /// half of `run.controller_period_s`. Must be in `(0, period]`.
    #[serde(default)]
    pub deadline_s: Option<f64>,
    /// How plant-rt waits for answers and controller-rt for sensor samples.
    #[serde(default)]
    pub wait: WaitStrategy,
    /// Command held over a period whose answer was a miss.
    #[serde(default)]
    pub on_miss: MissPolicy,
    /// Stop safely (zero force, end of run) after this many consecutive misses; absent: never.
    #[serde(default)]
    pub stop_after_consecutive_misses: Option<u64>,
    /// Plausibility range of a command: `|u| <= command_limit_n`, N. An answer outside it is
    /// a miss (`OUT_OF_RANGE`) and is never applied.
    #[serde(default = "default_command_limit")]
    pub command_limit_n: f64,
    /// The plant sleeps (clock_nanosleep, absolute) until this long before each tick and
    /// spins the rest, s. Must be in `[0, period)`. Absent: 150 us, or half the period when
    /// that is shorter (a 10 kHz loop sleeps 50 us and spins 50 us of its 100 us; see
    /// [`RealtimeConfig::spin_margin_s`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spin_margin_s: Option<f64>,
    /// A real-time busy-polling controller sleeps after each answer until this long before
    /// the next sample is due and spins the rest, s; `>= period`: it spins the whole period.
    /// Absent: it spins the whole period (one core busy, the lowest latency), except under
    /// SCHED_FIFO (`--rt`), where it sleeps to `spin_margin_s`: the kernel throttles a
    /// real-time task that spins for 95 % of a second. Must be `>= 0`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller_spin_margin_s: Option<f64>,
    /// How long plant-rt waits at start for a controller (and recorder) to join, s.
    #[serde(default = "default_startup_timeout")]
    pub startup_timeout_s: f64,
    /// Lockstep only: how long the plant waits for one answer before it counts a miss, s.
    #[serde(default = "default_lockstep_timeout")]
    pub lockstep_timeout_s: f64,
    /// While a peer stays silent, its node liveness is checked again every this many
    /// seconds (the first check is at the first miss), s.
    #[serde(default = "default_liveness_interval")]
    pub liveness_check_interval_s: f64,
    /// CPU to pin plant-rt to; absent: no pinning.
    #[serde(default)]
    pub plant_cpu: Option<usize>,
    /// CPU to pin controller-rt to; absent: no pinning.
    #[serde(default)]
    pub controller_cpu: Option<usize>,
    /// SCHED_FIFO priority used with `--rt` (1..=99).
    #[serde(default = "default_rt_priority")]
    pub rt_priority: i32,
}

fn default_command_limit() -> f64 {
    1e4
}
/// The spin margin at 1 kHz and slower, s: longer than this VM's usual sleep overshoot.
const SPIN_MARGIN_CAP_S: f64 = 150e-6;
fn default_startup_timeout() -> f64 {
    10.0
}
fn default_lockstep_timeout() -> f64 {
    5.0
}
fn default_liveness_interval() -> f64 {
    0.1
}
fn default_rt_priority() -> i32 {
    80
}

impl Default for RealtimeConfig {
    fn default() -> Self {
        Self {
            mode: LoopMode::default(),
            deadline_s: None,
            wait: WaitStrategy::default(),
            on_miss: MissPolicy::default(),
            stop_after_consecutive_misses: None,
            command_limit_n: default_command_limit(),
            spin_margin_s: None,
            controller_spin_margin_s: None,
            startup_timeout_s: default_startup_timeout(),
            lockstep_timeout_s: default_lockstep_timeout(),
            liveness_check_interval_s: default_liveness_interval(),
            plant_cpu: None,
            controller_cpu: None,
            rt_priority: default_rt_priority(),
        }
    }
}

/// A `[realtime]` value out of range: the dotted field and what was expected.
pub type RealtimeConfigError = config_file::FieldError;

fn err(field: &str, message: String) -> RealtimeConfigError {
    RealtimeConfigError::new(field, message)
}

fn positive(field: &str, v: f64) -> Result<(), RealtimeConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(err(field, format!("expected a finite number > 0, got {v}")))
    }
}

impl RealtimeConfig {
    /// The answer deadline after each tick, s (default half the period).
    pub fn deadline_s(&self, period_s: f64) -> f64 {
        self.deadline_s.unwrap_or(0.5 * period_s)
    }

    /// How long before each tick the plant stops sleeping and spins, s: `spin_margin_s` if
    /// set, else 150 us or a share of the period, whichever is shorter. The share is half the
    /// period in busy-poll: that keeps a spinning SCHED_FIFO task far from the kernel's
    /// real-time throttling (by default a real-time task may run 950 ms of each second:
    /// `/proc/sys/kernel/sched_rt_runtime_us`), and a default longer than the period would
    /// refuse every config faster than 6.7 kHz. In event mode it is 0.7 of the period: the
    /// plant blocks while it waits for the answer, which comes about 30 us after the tick over
    /// events, and at 10 kHz half the period left it a sleep of about 20 us before the next
    /// tick's margin. With that sleep its wake-up p99.9 was 3.0-3.1x the floor's; spinning
    /// from the answer on (a 70 us margin) gave 0.30x and 0.11x, every check passed
    /// (docs/BENCHMARKS.md, issue 16). At 1 kHz both are 150 us.
    pub fn spin_margin_s(&self, period_s: f64) -> f64 {
        let share = match self.wait {
            WaitStrategy::BusyPoll => 0.5,
            WaitStrategy::Event => 0.7,
        };
        self.spin_margin_s.unwrap_or(SPIN_MARGIN_CAP_S.min(share * period_s))
    }

    /// Checks every value against the controller period.
    pub fn validate(&self, period_s: f64) -> Result<(), RealtimeConfigError> {
        positive("run.controller_period_s", period_s)?;
        if let Some(d) = self.deadline_s
            && !(d.is_finite() && d > 0.0 && d <= period_s)
        {
            return Err(err(
                "realtime.deadline_s",
                format!("expected a number in (0, run.controller_period_s = {period_s}] s, got {d}"),
            ));
        }
        if let Some(m) = self.spin_margin_s
            && !(m.is_finite() && m >= 0.0 && m < period_s)
        {
            return Err(err(
                "realtime.spin_margin_s",
                format!("expected a number in [0, run.controller_period_s = {period_s}) s, got {m}"),
            ));
        }
        if let Some(m) = self.controller_spin_margin_s
            && !(m.is_finite() && m >= 0.0)
        {
            return Err(err(
                "realtime.controller_spin_margin_s",
                format!("expected a finite number >= 0 s (>= run.controller_period_s: spin always), got {m}"),
            ));
        }
        if self.stop_after_consecutive_misses == Some(0) {
            return Err(err(
                "realtime.stop_after_consecutive_misses",
                "expected a whole number >= 1 (leave it out to never stop)".into(),
            ));
        }
        positive("realtime.command_limit_n", self.command_limit_n)?;
        positive("realtime.startup_timeout_s", self.startup_timeout_s)?;
        positive("realtime.lockstep_timeout_s", self.lockstep_timeout_s)?;
        positive("realtime.liveness_check_interval_s", self.liveness_check_interval_s)?;
        if !(1..=99).contains(&self.rt_priority) {
            return Err(err(
                "realtime.rt_priority",
                format!("expected a SCHED_FIFO priority in 1..=99, got {}", self.rt_priority),
            ));
        }
        Ok(())
    }

    /// How long before a sample is due a real-time busy-polling controller stops sleeping and
    /// spins, ns, given the scheduling policy in force; `None`: it spins the whole period.
    pub fn controller_spin_margin_ns(&self, period_s: f64, sched_fifo: bool) -> Option<u64> {
        let margin_s = match self.controller_spin_margin_s {
            Some(m) => m,
            None if sched_fifo => self.spin_margin_s(period_s),
            None => return None,
        };
        (margin_s < period_s).then(|| (margin_s * 1e9).round() as u64)
    }

    /// The deadline property of the `sensor_ready` and `actuator_ready` event services:
    /// `period + deadline` (a notifier that stays silent longer has missed it), in both modes,
    /// so that a peer needs the period and the deadline to open them, not the plant's mode
    /// (iceoryx2 compares the property exactly). In lockstep mode a missed one means nothing
    /// (the loop runs as fast as the answers come) and is not counted.
    pub fn event_service_deadline(&self, period_s: f64) -> Duration {
        Duration::from_secs_f64(period_s + self.deadline_s(period_s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_the_deadline_is_half_the_period() {
        let c = RealtimeConfig::default();
        c.validate(0.001).expect("valid");
        assert_eq!(c.deadline_s(0.001), 0.0005);
        assert_eq!(c.event_service_deadline(0.001), Duration::from_micros(1500));
        // The same in lockstep mode: a peer need not know the mode to open the services.
        let lockstep = RealtimeConfig {
            mode: LoopMode::Lockstep,
            ..Default::default()
        };
        assert_eq!(lockstep.event_service_deadline(0.001), Duration::from_micros(1500));
    }

    #[test]
    fn a_deadline_longer_than_the_period_is_refused() {
        let c = RealtimeConfig {
            deadline_s: Some(0.002),
            ..Default::default()
        };
        let e = c.validate(0.001).expect_err("refused");
        assert_eq!(e.field, "realtime.deadline_s");
        let c = RealtimeConfig {
            spin_margin_s: Some(0.001),
            ..Default::default()
        };
        assert_eq!(c.validate(0.001).expect_err("refused").field, "realtime.spin_margin_s");
    }

    #[test]
    fn the_default_spin_margin_scales_with_the_period() {
        let c = RealtimeConfig::default();
        assert_eq!(c.spin_margin_s(1e-3), 150e-6);
        assert_eq!(c.spin_margin_s(1e-4), 50e-6);
        // Every period gets a valid default: a 10 kHz config needs no hand-set margin.
        for period_s in [1e-2, 1e-3, 2e-4, 1e-4, 5e-5] {
            c.validate(period_s).expect("default valid");
            assert!(c.spin_margin_s(period_s) < period_s);
        }
        let set = RealtimeConfig {
            spin_margin_s: Some(20e-6),
            ..Default::default()
        };
        assert_eq!(set.spin_margin_s(1e-4), 20e-6);
        assert_eq!(set.controller_spin_margin_ns(1e-4, true), Some(20_000));
        assert_eq!(c.controller_spin_margin_ns(1e-4, true), Some(50_000));
        // Event mode: 0.7 of the period, the same 150 us at 1 kHz.
        let event = RealtimeConfig {
            wait: WaitStrategy::Event,
            ..Default::default()
        };
        assert_eq!(event.spin_margin_s(1e-3), 150e-6);
        assert!((event.spin_margin_s(1e-4) - 70e-6).abs() < 1e-12);
        for period_s in [1e-2, 1e-3, 2e-4, 1e-4, 5e-5] {
            event.validate(period_s).expect("default valid");
            assert!(event.spin_margin_s(period_s) < period_s);
        }
    }

    #[test]
    fn a_busy_polling_controller_spins_the_whole_period_unless_sched_fifo_or_told_otherwise() {
        let c = RealtimeConfig::default();
        assert_eq!(c.controller_spin_margin_ns(0.001, false), None);
        assert_eq!(c.controller_spin_margin_ns(0.001, true), Some(150_000));
        let told = RealtimeConfig {
            controller_spin_margin_s: Some(400e-6),
            ..Default::default()
        };
        assert_eq!(told.controller_spin_margin_ns(0.001, false), Some(400_000));
        assert_eq!(told.controller_spin_margin_ns(0.001, true), Some(400_000));
        let always = RealtimeConfig {
            controller_spin_margin_s: Some(0.001),
            ..Default::default()
        };
        assert_eq!(always.controller_spin_margin_ns(0.001, true), None);
        let bad = RealtimeConfig {
            controller_spin_margin_s: Some(-1e-6),
            ..Default::default()
        };
        assert_eq!(
            bad.validate(0.001).expect_err("refused").field,
            "realtime.controller_spin_margin_s"
        );
    }
}
