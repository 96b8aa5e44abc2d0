//! `testbench replay`: a recorded run replayed in process through its own or another
//! controller, compared with the recording, written as a summary, a CSV and an overlay
//! recording, and judged against tolerances (docs/replay.md).

pub mod recording;

use anyhow::Context;
use controller_rt::ControllerConfig;
use hil_runtime::replay::{self, Divergence, OpenLoopStep, Recorded, ReplayOutcome};
use hil_runtime::run_config::RunConfig;
use hil_runtime::run_summary::{ReplayDetails, ReplayedRun, RunSummary, Tolerance};
use monitor::overlay::{Line, Panel};
use plant_rt::metrics::Metrics;
use recording::Source;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `testbench replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    /// A run folder of `testbench run` (its recording.rrd, config.toml and rule bases) or a
    /// bare recording (.rrd).
    pub source: PathBuf,
    /// The controller to replay through: a run config whose [controller] is used (default:
    /// the recorded one).
    #[arg(long, value_name = "CONFIG")]
    pub controller: Option<PathBuf>,
    /// Feed the recorded sensor samples into the controller instead of closing the loop, and
    /// compare its commands with the recorded ones.
    #[arg(long)]
    pub open_loop: bool,
    /// Output folder: summary.json, replay.csv and replay.rrd (the original and the replay
    /// overlaid). Default: replays/<source name>.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Fail (exit status 3) when a replayed metric differs from the original's by more than
    /// this (repeatable), NAME=ABS with NAME one of t_y, t_l (s), y_max (m), u_max (N),
    /// effort (N s), delta_y (largest |y difference|, m), delta_u (largest |u difference|, N).
    /// A settling time that is absent in one run and not the other always fails.
    #[arg(long = "tolerance", value_name = "NAME=ABS", value_parser = parse_tolerance)]
    pub tolerances: Vec<(String, f64)>,
    /// Do not write replay.rrd.
    #[arg(long)]
    pub no_rrd: bool,
}

const TOLERANCE_NAMES: [&str; 7] = ["t_y", "t_l", "y_max", "u_max", "effort", "delta_y", "delta_u"];

fn parse_tolerance(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=ABS, got `{text}`"))?;
    if !TOLERANCE_NAMES.contains(&name) {
        return Err(format!(
            "unknown metric `{name}`: expected one of {}",
            TOLERANCE_NAMES.join(", ")
        ));
    }
    let v: f64 = value
        .parse()
        .map_err(|_| format!("{name}: expected a number >= 0, got `{value}`"))?;
    if !(v.is_finite() && v >= 0.0) {
        return Err(format!("{name}: expected a number >= 0, got `{value}`"));
    }
    Ok((name.to_string(), v))
}

/// Runs `testbench replay`; the exit status: 0, or 3 when a tolerance failed.
pub fn replay(args: &ReplayArgs) -> anyhow::Result<u8> {
    let source = Source::of(&args.source)?;
    let read_started = Instant::now();
    let rb = monitor::readback::read(&source.recording)?;
    let read_s = read_started.elapsed().as_secs_f64();
    if let Some(why) = &rb.truncated {
        eprintln!(
            "warning: {}: the recording ends early ({why})",
            source.recording.display()
        );
    }
    if let Some(v) = rb.info.get("contract_version")
        && *v != wire_contract::CONTRACT_VERSION.to_string()
    {
        anyhow::bail!(
            "{}: run/info.contract_version: recorded with wire contract {v}, this build speaks {}",
            source.recording.display(),
            wire_contract::CONTRACT_VERSION
        );
    }
    let out = args.out.clone().unwrap_or_else(|| {
        let name = args
            .source
            .file_stem()
            .map_or("replay".into(), |s| s.to_string_lossy().to_string());
        PathBuf::from("replays").join(name)
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let config = recording::config_of(&rb, &source, &out.join("recorded-config"))?;
    let recorded = recording::recorded(&rb, config);
    for gap in &recorded.gaps {
        eprintln!("note: {gap}");
    }
    anyhow::ensure!(
        !recorded.steps.is_empty(),
        "{}: no complete step in the recording",
        source.recording.display()
    );
    let controller = match &args.controller {
        Some(path) => Some(controller_of(path, &recorded.config)?),
        None => None,
    };
    let started = Instant::now();
    let original = replay::closed_loop(&recorded, None)?;
    let reproduces = Divergence::of(against_recording(&recorded, &original));
    let (replayed, open_loop) = if args.open_loop {
        (None, Some(replay::open_loop(&recorded, controller.as_ref())?))
    } else if controller.is_some() {
        (Some(replay::closed_loop(&recorded, controller.as_ref())?), None)
    } else {
        (None, None)
    };
    let replay_s = started.elapsed().as_secs_f64();
    let the_replay = replayed.as_ref().unwrap_or(&original);
    let divergence = Divergence::of(between(&original, the_replay));
    let open = open_loop.as_deref().map(open_loop_report);
    let tolerances = judge(
        &args.tolerances,
        &original.metrics,
        &the_replay.metrics,
        &divergence,
        open.as_ref(),
    );
    let failed: Vec<&Tolerance> = tolerances.iter().filter(|t| !t.ok).collect();
    let rrd = (!args.no_rrd).then(|| out.join("replay.rrd"));
    let details = ReplayDetails {
        source: args.source.display().to_string(),
        recording: source.recording.display().to_string(),
        controller: args
            .controller
            .as_ref()
            .map_or("recorded".to_string(), |p| p.display().to_string()),
        open_loop: args.open_loop,
        original: ReplayedRun::of(&original),
        reproduces_recording: reproduces,
        divergence: (!args.open_loop).then_some(divergence),
        open_loop_commands: open,
        gaps: recorded.gaps.clone(),
        tolerances: tolerances.clone(),
        read_recording_s: read_s,
        replay_s,
    };
    let mut config = recorded.config.clone();
    if let Some(c) = &controller {
        config.controller = c.clone();
    }
    let summary = RunSummary::replay(
        args.source.display().to_string(),
        config,
        ReplayedRun::of(the_replay),
        details,
        rrd.iter().map(|p| p.display().to_string()).collect(),
    );
    summary.write(&out).context("writing summary.json")?;
    write_csv(
        &out.join("replay.csv"),
        &recorded,
        &original,
        the_replay,
        open_loop.as_deref(),
    )?;
    if let Some(path) = &rrd {
        let panels = overlay_panels(&recorded, &original, the_replay, open_loop.as_deref());
        let text = summary_markdown(&summary);
        monitor::overlay::write(path, "replay", recorded.config.run.controller_period_s, &panels, &text)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    print_report(&summary, &out);
    Ok(if failed.is_empty() { 0 } else { 3 })
}

/// The `[controller]` of a run config file.
fn controller_of(path: &Path, recorded: &RunConfig) -> anyhow::Result<ControllerConfig> {
    let other = RunConfig::load(path)?;
    // a controller made for other sensors or another period cannot stand in for this one
    anyhow::ensure!(
        other.run.controller_period_s == recorded.run.controller_period_s,
        "{}: run.controller_period_s: expected the recorded run's {} s, got {} s",
        path.display(),
        recorded.run.controller_period_s,
        other.run.controller_period_s
    );
    Ok(other.controller)
}

type Pair = (u64, Option<(f64, [f64; 4])>, (f64, [f64; 4]));

/// The recorded true state beside the replay's, step by step (`u`: the force on m1).
fn against_recording<'a>(recorded: &'a Recorded, replay: &'a ReplayOutcome) -> impl Iterator<Item = Pair> + 'a {
    recorded
        .steps
        .iter()
        .zip(&replay.trajectory)
        .enumerate()
        .map(|(n, (r, p))| {
            let original = r.state.map(|x| (p.record.u_applied_n, x));
            (n as u64, original, (p.record.u_applied_n, p.record.state))
        })
}

/// Two replays beside each other, step by step (`u`: the command held).
fn between<'a>(a: &'a ReplayOutcome, b: &'a ReplayOutcome) -> impl Iterator<Item = Pair> + 'a {
    a.trajectory.iter().zip(&b.trajectory).map(|(x, y)| {
        (
            x.record.step,
            Some((x.record.u_command_n, x.record.state)),
            (y.record.u_command_n, y.record.state),
        )
    })
}

fn open_loop_report(steps: &[OpenLoopStep]) -> hil_runtime::run_summary::OpenLoopCommands {
    let mut r = hil_runtime::run_summary::OpenLoopCommands::default();
    for s in steps {
        let Some(u) = s.recorded_u_n else { continue };
        r.compared += 1;
        if u.to_bits() == s.replayed_u_n.to_bits() {
            r.identical += 1;
        } else if r.first_differing_step.is_none() {
            r.first_differing_step = Some(s.step);
        }
        r.max_abs_delta_u_n = r.max_abs_delta_u_n.max((s.replayed_u_n - u).abs());
    }
    r
}

fn judge(
    wanted: &[(String, f64)],
    original: &Metrics,
    replay: &Metrics,
    divergence: &Divergence,
    open: Option<&hil_runtime::run_summary::OpenLoopCommands>,
) -> Vec<Tolerance> {
    wanted
        .iter()
        .map(|(name, tol)| {
            let (a, b) = match name.as_str() {
                "t_y" => (original.t_y.time_s(), replay.t_y.time_s()),
                "t_l" => (original.t_l.time_s(), replay.t_l.time_s()),
                "y_max" => (Some(original.y_max_m), Some(replay.y_max_m)),
                "u_max" => (Some(original.u_abs_max_n), Some(replay.u_abs_max_n)),
                "effort" => (Some(original.effort_abs_n_s), Some(replay.effort_abs_n_s)),
                "delta_y" => (Some(0.0), Some(divergence.max_abs_delta_y_m)),
                _ => (
                    Some(0.0),
                    Some(open.map_or(divergence.max_abs_delta_u_n, |o| o.max_abs_delta_u_n)),
                ),
            };
            let ok = match (a, b) {
                (Some(a), Some(b)) => (b - a).abs() <= *tol,
                (None, None) => true,
                _ => false,
            };
            Tolerance {
                name: name.clone(),
                original: a,
                replay: b,
                tolerance: *tol,
                ok,
            }
        })
        .collect()
}

fn write_csv(
    path: &Path,
    recorded: &Recorded,
    original: &ReplayOutcome,
    replay: &ReplayOutcome,
    open: Option<&[OpenLoopStep]>,
) -> anyhow::Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(
        w,
        "step,time_s,missed,recorded_u_command_n,recorded_y_m,original_u_n,original_y_m,original_spring_length_m,replay_u_n,replay_y_m,replay_spring_length_m,open_loop_u_n"
    )?;
    let mut open = open.unwrap_or(&[]).iter().peekable();
    for (n, r) in recorded.steps.iter().enumerate() {
        let (Some(o), Some(p)) = (original.trajectory.get(n), replay.trajectory.get(n)) else {
            break;
        };
        let opt = |v: Option<f64>| v.map(|x| format!("{x:?}")).unwrap_or_default();
        let ol = match open.peek() {
            Some(s) if s.step == n as u64 => open.next().map(|s| s.replayed_u_n),
            _ => None,
        };
        writeln!(
            w,
            "{n},{:?},{},{},{},{:?},{:?},{:?},{:?},{:?},{:?},{}",
            o.record.time_s,
            u8::from(r.missed),
            opt(r.u_command_n),
            opt(r.state.map(|x| x[1])),
            o.record.u_command_n,
            o.record.state[1],
            o.record.spring_length_m,
            p.record.u_command_n,
            p.record.state[1],
            p.record.spring_length_m,
            opt(ol),
        )?;
    }
    w.flush()?;
    Ok(())
}

fn overlay_panels(
    recorded: &Recorded,
    original: &ReplayOutcome,
    replay: &ReplayOutcome,
    open: Option<&[OpenLoopStep]>,
) -> Vec<Panel> {
    const BLUE: [u8; 3] = [31, 119, 180];
    const ORANGE: [u8; 3] = [255, 127, 14];
    const RED: [u8; 3] = [214, 39, 40];
    let line = |path: &str, name: &str, rgb, points: Vec<(u64, f64)>| Line {
        path: path.to_string(),
        name: name.to_string(),
        rgb,
        points,
    };
    let of = |r: &ReplayOutcome, f: fn(&replay::ReplayStep) -> f64| -> Vec<(u64, f64)> {
        r.trajectory.iter().map(|s| (s.record.step, f(s))).collect()
    };
    let y = |s: &replay::ReplayStep| s.record.state[1];
    let l = |s: &replay::ReplayStep| s.record.spring_length_m;
    let u = |s: &replay::ReplayStep| s.record.u_command_n;
    let diff = |f: fn(&replay::ReplayStep) -> f64| -> Vec<(u64, f64)> {
        original
            .trajectory
            .iter()
            .zip(&replay.trajectory)
            .map(|(a, b)| (a.record.step, f(b) - f(a)))
            .collect()
    };
    let mut u_lines = vec![
        line("original/u", "u original [N]", BLUE, of(original, u)),
        line("replay/u", "u replay [N]", ORANGE, of(replay, u)),
    ];
    let mut diff_lines = vec![
        line("difference/y", "y replay - original [m]", BLUE, diff(y)),
        line("difference/u", "u replay - original [N]", ORANGE, diff(u)),
    ];
    if let Some(open) = open {
        let recorded_u: Vec<(u64, f64)> = recorded
            .steps
            .iter()
            .enumerate()
            .filter_map(|(n, s)| s.u_command_n.map(|u| (n as u64, u)))
            .collect();
        u_lines = vec![
            line("original/u", "u recorded [N]", BLUE, recorded_u),
            line(
                "replay/u",
                "u open-loop replay [N]",
                ORANGE,
                open.iter().map(|s| (s.step, s.replayed_u_n)).collect(),
            ),
        ];
        diff_lines = vec![line(
            "difference/u",
            "u open-loop replay - recorded [N]",
            RED,
            open.iter()
                .filter_map(|s| s.recorded_u_n.map(|u| (s.step, s.replayed_u_n - u)))
                .collect(),
        )];
    }
    vec![
        Panel {
            title: "y: original and replay".into(),
            lines: vec![
                line("original/y", "y original [m]", BLUE, of(original, y)),
                line("replay/y", "y replay [m]", ORANGE, of(replay, y)),
            ],
        },
        Panel {
            title: "spring length L: original and replay".into(),
            lines: vec![
                line("original/spring_length", "L original [m]", BLUE, of(original, l)),
                line("replay/spring_length", "L replay [m]", ORANGE, of(replay, l)),
            ],
        },
        Panel {
            title: "u: original and replay".into(),
            lines: u_lines,
        },
        Panel {
            title: "difference".into(),
            lines: diff_lines,
        },
    ]
}

fn summary_markdown(s: &RunSummary) -> String {
    let mut md = String::from("# Replay\n\n");
    if let Some(d) = s.replay_details() {
        md.push_str(&format!(
            "| | |\n|---|---|\n| source | `{}` |\n| controller | `{}` |\n| open loop | {} |\n",
            d.source, d.controller, d.open_loop
        ));
        let r = &d.reproduces_recording;
        md.push_str(&format!(
            "| reproduces the recording | {} |\n",
            r.first_differing_step.map_or("bit for bit".to_string(), |n| format!(
                "no: first difference at step {n}"
            ))
        ));
        if let Some(dv) = &d.divergence {
            md.push_str(&format!(
                "| first differing step | {} |\n| max abs delta u | {} N |\n| max abs delta y | {} m |\n",
                dv.first_differing_step.map_or("-".to_string(), |n| n.to_string()),
                dv.max_abs_delta_u_n,
                dv.max_abs_delta_y_m
            ));
        }
    }
    md
}

fn print_report(s: &RunSummary, out: &Path) {
    let Some(d) = s.replay_details() else { return };
    let secs = |t: Option<f64>| t.map_or(">horizon".to_string(), |v| format!("{v:.2} s"));
    println!(
        "replay of {} through the {} controller ({}): {} steps",
        d.source,
        d.controller,
        if d.open_loop { "open loop" } else { "closed loop" },
        s.steps
    );
    let r = &d.reproduces_recording;
    match r.first_differing_step {
        None => println!(
            "the recorded controller reproduces the recording bit for bit ({} steps compared)",
            r.steps_compared
        ),
        Some(n) => println!(
            "the recorded controller departs from the recording at step {n} (max |delta y| {:.3e} m): {}",
            r.max_abs_delta_y_m,
            d.gaps.first().map_or("see docs/replay.md", String::as_str)
        ),
    }
    let o = &d.original.metrics;
    if let Some(m) = &s.metrics {
        println!("            t_y        t_L        y_max      |u|max     effort");
        for (name, m) in [("original", o), ("replay", m)] {
            println!(
                "{name:<10}  {:<10} {:<10} {:<10.4} {:<10.4} {:.4}",
                secs(m.t_y.time_s()),
                secs(m.t_l.time_s()),
                m.y_max_m,
                m.u_abs_max_n,
                m.effort_abs_n_s
            );
        }
    }
    if let Some(dv) = &d.divergence {
        println!(
            "divergence: first differing step {}, max |delta u| {:.4e} N, max |delta y| {:.4e} m",
            dv.first_differing_step.map_or("none".to_string(), |n| n.to_string()),
            dv.max_abs_delta_u_n,
            dv.max_abs_delta_y_m
        );
    }
    if let Some(ol) = &d.open_loop_commands {
        println!(
            "open loop: {} of {} recorded commands identical, max |delta u| {:.4e} N",
            ol.identical, ol.compared, ol.max_abs_delta_u_n
        );
    }
    for t in &d.tolerances {
        println!(
            "tolerance {} <= {}: {}",
            t.name,
            t.tolerance,
            if t.ok { "ok" } else { "FAILED" }
        );
    }
    println!(
        "read {:.1} ms, replayed {:.1} ms; wrote {}",
        d.read_recording_s * 1e3,
        d.replay_s * 1e3,
        out.display()
    );
}
