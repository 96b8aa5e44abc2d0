//! `testbench`: one CLI for the ACC benchmark testbench.

use anyhow::Context;
use clap::{Parser, Subcommand};
use hil_runtime::closed_loop::ClosedLoop;
use hil_runtime::run_config::RunConfig;
use std::io::Write;
use std::path::PathBuf;

mod fuzzy_cli;

/// Hardware-in-the-loop testbench for the 1992 ACC robust control benchmark.
///
/// Every command takes a run config (TOML, see configs/). Start with:
///
///   testbench simulate configs/scenario1_comp1.toml --out runs/comp1
///
///   testbench stability configs/scenario1_comp1.toml
#[derive(Parser)]
#[command(name = "testbench", version, about, long_about, verbatim_doc_comment)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the loop for real: plant-rt, controller-rt (and the monitor) as processes over
    /// iceoryx2 shared memory.
    ///
    /// Starts the processes with a fresh instance name, prints a line per second (step,
    /// misses, p99 round trip), stops everything on Ctrl-C or when the scenario ends, and
    /// leaves DIR (default runs/<instance>) with config.toml, summary.json (metrics, misses,
    /// timing; docs/run-summary.md), plant.json, controller.json, timeseries.csv, the logs and,
    /// with the monitor, recording.rrd. Exit status is non-zero if any process failed. See
    /// docs/realtime.md.
    ///
    ///   testbench run configs/scenario1_comp1.toml --mode lockstep --out runs/lockstep
    Run {
        /// Run config (TOML); its [realtime] section sets mode, deadline, wait and miss policy.
        config: PathBuf,
        /// Override [realtime].mode: realtime (wall-clock ticks) or lockstep (deterministic).
        #[arg(long, value_enum)]
        mode: Option<hil_runtime::LoopMode>,
        /// Override [realtime].wait: busy-poll or event.
        #[arg(long, value_enum)]
        wait: Option<hil_runtime::WaitStrategy>,
        /// Run folder (default runs/<instance>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// SCHED_FIFO and mlockall for plant-rt and controller-rt (one-line warning if refused).
        #[arg(long)]
        rt: bool,
        /// Instance name (default: run_<pid>_<unix seconds>).
        #[arg(long)]
        instance: Option<String>,
        /// Start no controller-rt: wait for an external controller (node `controller`).
        #[arg(long)]
        no_controller: bool,
        /// Start no plant-rt: an external plant (node `plant`) runs the loop.
        #[arg(long)]
        no_plant: bool,
        /// Do not start the monitor even if its binary is there.
        #[arg(long)]
        no_monitor: bool,
        /// Inject a fault (repeatable; added after the config's [[faults]]), KIND:key=value,...
        ///
        ///   drop:step=500                         the answer of step 500 is not sent
        ///   drop:from=500,to=510                  nor those of steps 500..509
        ///   delay:from=1000,to=2000,by_ms=2       answers of steps 1000..1999 sent 2 ms late
        ///   corrupt:step=700,value=nan            command NaN (also inf, -inf, huge, a number)
        ///   freeze:step=3000,for_ms=200           controller silent for 200 ms from step 3000
        ///   kill:step=4000,target=controller      SIGKILL when the plant reaches step 4000
        ///   kill:step=1000,every=500,count=20     20 kills, every 500 steps (target: controller,
        ///                                         plant or monitor; with --restart controller
        ///                                         each restarted controller rejoins)
        ///
        /// Every injection is an event (FAULT_INJECTED) in the recording and summary.json,
        /// with when and how it was detected and recovered (docs/faults.md).
        #[arg(long = "fault", value_name = "SPEC", value_parser = parse_fault, verbatim_doc_comment)]
        faults: Vec<hil_runtime::faults::FaultSpec>,
        /// Restart this process when it dies during the run (repeatable; added to the config's
        /// [supervision].restart): controller (rejoins the running plant) or monitor (writes
        /// the next recording segment, recording.1.rrd, ...).
        #[arg(long, value_enum, value_name = "ROLE")]
        restart: Vec<RestartRole>,
        /// plant-rt keeps no time series (no timeseries.csv): long and soak runs.
        #[arg(long)]
        no_timeseries: bool,
    },
    /// Run the closed loop in-process, lockstep, as fast as the machine allows.
    ///
    /// Prints the paper's metrics. With --out, writes DIR/summary.json (metrics, counts,
    /// config; one layout with `testbench run`'s, docs/run-summary.md) and DIR/timeseries.csv
    /// (one row per controller sample, SI units). The same config and seed give the same
    /// files, bit for bit.
    Simulate {
        /// Run config (TOML).
        config: PathBuf,
        /// Output folder for summary.json and timeseries.csv.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override the noise seed of the config.
        #[arg(long)]
        seed: Option<u64>,
        /// Also write a Rerun recording of the run to FILE (.rrd; the same entity paths as the
        /// monitor of a real-time run; open with the rerun-sdk==0.36.3 viewer, docs/monitor.md).
        #[arg(long, value_name = "FILE")]
        rrd: Option<PathBuf>,
    },
    /// Closed-loop poles and the stable ranges of k, m1 and m2 of a linear controller.
    ///
    /// The sampled loop is analysed as it is simulated (plant discretized exactly at the
    /// controller period, actuator lag included, saturation left out). Edges are bisected
    /// to 3 significant digits; k is scanned over [0.01, 1000], masses over [0.01, 100].
    Stability {
        /// Run config (TOML).
        config: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Check the paper's printed linear compensators and gains against the paper itself.
    ///
    /// For Ly, Comp1, Comp3, LQR, LQG and PID (configs/scenario1_*.toml): nominal poles,
    /// stable k/m1/m2 ranges, the k-range where L settles within 15 s, and Scenario 1
    /// metrics at k = 0.5, 1, 2 beside the published ones; a search of single-coefficient
    /// corrections for printed values that cannot be right; a random search showing that no
    /// PID stabilizes the plant. Writes Markdown (the committed docs/linear-references.md is
    /// this command's output) and, with --json, the raw results.
    PaperCheck {
        /// Folder with the scenario1_*.toml configs.
        #[arg(long, default_value = "configs")]
        configs: PathBuf,
        /// The published figures.
        #[arg(long, default_value = "docs/paper-results.toml")]
        published: PathBuf,
        /// Markdown output.
        #[arg(long, default_value = "docs/linear-references.md")]
        out: PathBuf,
        /// Also write the raw results as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Random PID gain sets to try.
        #[arg(long, default_value_t = 20_000)]
        pid_samples: usize,
    },
    /// Write the benchmark plant as an FMI 3.0 co-simulation FMU (two masses, spring, actuator
    /// lag and saturation: the native plant's own code, units declared).
    ///
    /// Load it back as the plant with `[plant] kind = "fmu"` (configs/fmu/, docs/fmu.md), or
    /// in any FMI tool (FMPy, Dymola, OpenModelica, Simulink):
    ///
    ///   testbench export-fmu plants/acc_benchmark.fmu
    ///   testbench simulate configs/fmu/acc_benchmark_comp1.toml
    ExportFmu {
        /// Where to write the .fmu file.
        out: PathBuf,
    },
    /// Describe an FMU before using it as the plant: FMI version, co-simulation, the binary
    /// for this platform, every variable by causality, and whether it can be a plant here.
    ///
    /// With --config, print a [plant] section to start from instead: the first real input
    /// and output mapped, the other roles and the parameters as comments (docs/fmu.md).
    ///
    ///   testbench fmu-info plants/DcMotor.fmu
    ///   testbench fmu-info plants/DcMotor.fmu --config > configs/fmu/my_plant.toml
    #[command(verbatim_doc_comment)]
    FmuInfo {
        /// The .fmu file.
        fmu: PathBuf,
        /// Print a [plant] config skeleton for it instead of the report.
        #[arg(long)]
        config: bool,
    },
    /// Sweep a controller over a grid of k, m1, m2 (noise on/off, seeds), on all cores.
    ///
    /// Every point's metrics and stability verdict (eigenvalues for linear loops, bounded
    /// states over a long horizon for QRC) and whether |L| <= 0.05 after 15 s; with --edges
    /// the edges of both k-ranges, bisected. Writes DIR/sweep.csv and DIR/sweep.json; with
    /// --shard I/N only part I of N, for a cluster's job array (see `testbench merge --help`).
    ///
    ///   testbench sweep configs/scenario1_qrc_a_pfi.toml --k log:0.1:10:21 --m1 0.8,1,1.2 --edges
    Sweep(testbench::reproduction::cli::SweepArgs),
    /// Stochastic robustness: P(unstable), P(t_y > 15 s), P(|u| > 1) with Wilson intervals.
    ///
    /// k, m1, m2 are drawn from the given distributions (the same samples for every config).
    /// With --shard I/N only part I of N of the samples, for a cluster's job array (see
    /// `testbench merge --help`).
    ///
    ///   testbench montecarlo configs/scenario1_comp1.toml configs/scenario1_comp3.toml --k loguniform:0.5:2 --samples 10000
    Montecarlo(testbench::reproduction::cli::MonteCarloArgs),
    /// Merge the shard files of a `sweep --shard I/N` or `montecarlo --shard I/N` job into one run's files.
    ///
    /// A sweep or Monte Carlo run too big for one machine runs as N shards, one per task of a
    /// job array, all with the same arguments but --shard I/N (1-based: 1/N ... N/N), each
    /// writing DIR/sweep.shard-I-of-N.json (or montecarlo.shard-I-of-N.json). This command
    /// takes those files (or DIR itself), checks that they are the N shards of one job, each
    /// once (the same command, configs, grid or draw and options: a shard of another job, a
    /// duplicate, a missing shard or a malformed file is refused, naming the file), and writes
    /// DIR/sweep.csv and DIR/sweep.json (or montecarlo.json and montecarlo.csv) byte for byte
    /// as the unsharded run writes them; a Monte Carlo run's wall_s is the shards' sum.
    ///
    /// SLURM (array task ids 1..N are the shard numbers):
    ///
    ///   sbatch --array=1-16 --wrap 'testbench sweep my.toml --k log:0.1:10:401 --shard $SLURM_ARRAY_TASK_ID/16 --out runs/big --quiet'
    ///   sbatch --dependency=afterok:<array job id> --wrap 'testbench merge runs/big'
    ///
    /// Other schedulers: $SGE_TASK_ID (qsub -t 1-16), $PBS_ARRAY_INDEX (qsub -J 1-16),
    /// $LSB_JOBINDEX (bsub -J "big[1-16]"); 0-based ones (Kubernetes' JOB_COMPLETION_INDEX,
    /// AWS Batch's AWS_BATCH_JOB_ARRAY_INDEX) add one: --shard $((AWS_BATCH_JOB_ARRAY_INDEX + 1))/16.
    /// On one machine: for i in 1 2 3; do testbench sweep my.toml --shard $i/3 --out runs/x; done.
    /// See docs/sweeps.md.
    #[command(verbatim_doc_comment)]
    Merge(testbench::reproduction::cli::MergeArgs),
    /// Every experiment of the paper's section V in one command: report, results and figures.
    ///
    /// Writes DIR/report.md (measured beside published, with verdicts), DIR/results.json and
    /// the Figure 5-10 analogues as SVG and PNG. The committed docs/reproduction is this
    /// command's output.
    Reproduce(testbench::reproduction::cli::ReproduceArgs),
    /// Replay a recorded run in process through its own or another controller (what-if).
    ///
    /// Re-runs the recorded experiment (its config, seed and plant) with the recorded deadline
    /// misses, the controller's recorded sampling and the injected faults re-applied at the
    /// same steps under the same miss policy. Through the recorded controller it reproduces the
    /// recording bit for bit (the summary says whether it did); through --controller it shows
    /// what that controller would have done on the same run. --open-loop feeds the recorded
    /// sensor samples to the controller instead and compares its commands with the recorded
    /// ones. Writes DIR/summary.json (both runs' metrics, the divergence; docs/run-summary.md),
    /// DIR/replay.csv and DIR/replay.rrd (original and replay overlaid). Exit status 3 when a
    /// --tolerance fails, so a recorded run can be kept as a regression test (docs/replay.md).
    ///
    ///   testbench replay runs/run_123 --controller configs/scenario1_comp3.toml
    ///   testbench replay recording.rrd --open-loop
    ///   testbench replay runs/run_123 --controller my.toml --tolerance t_y=0.05 --tolerance y_max=0.01
    #[command(verbatim_doc_comment)]
    Replay(testbench::replay::ReplayArgs),
    /// Rule bases as MATLAB .fis and fuzzylite .fll files: export, import, eval.
    ///
    ///   testbench fuzzy export configs/qrc/spring_model.toml --format fll
    ///
    ///   testbench fuzzy eval configs/qrc/spring_model.fis --grid 11 --json
    #[command(subcommand)]
    Fuzzy(fuzzy_cli::FuzzyCommand),
    /// Timing and jitter test: is this host good enough for the loop at this rate?
    ///
    /// In rounds, one after the other: the host's floor (cyclictest from Debian's rt-tests
    /// where installed, else the same measurement of the project's own: a thread sleeping to
    /// absolute times), the bare iceoryx2 ping-pong, and the full loop (plant-rt with
    /// controller-rt or an external controller, the monitor off, on or both). Prints each
    /// round cyclictest-style and the loop's ratios to the floors at p50, p99, p99.9 and max
    /// (the median over the rounds), and writes DIR/latency.json, DIR/latency.svg (latency
    /// histograms with log-scale counts) and each loop's run folder. With --check, exit status
    /// 3 when a threshold fails, so a rig's CI can gate on it (docs/latency.md).
    ///
    ///   testbench latency --rt --check configs/latency/check.toml
    ///   testbench latency configs/default.toml --rate 10000 --wait busy-poll --rt --duration 15
    ///   testbench latency --monitor both --rounds 5 --out runs/latency
    #[command(verbatim_doc_comment)]
    Latency(testbench::latency::LatencyArgs),
    /// One host's end of the Zenoh bridge: plant and controller on two hosts.
    ///
    /// Carries every stream of the wire contract between this host's iceoryx2 instance and
    /// the other host (docs/cross-host.md; key expressions in docs/wire-contract.md). One
    /// bridge runs on each host, with the same run config and instance name. On the plant's
    /// host `testbench run` starts it itself when [bridge] says remote_controller = true; on
    /// the controller's host start it by hand, next to the unchanged controller:
    ///
    ///   # plant host (10.0.0.1): [bridge] remote_controller = true, listen = ["tcp/10.0.0.1:7447"]
    ///   testbench run run.toml --instance rig1
    ///   # controller host
    ///   testbench bridge --side controller --instance rig1 --config run.toml --connect tcp/10.0.0.1:7447 &
    ///   controller-rt --instance rig1 --config run.toml
    ///
    /// It listens only on --listen, connects only to --connect (or [bridge]'s lists), scouts
    /// nothing, and with the TLS files speaks mutual TLS. --delay-s injects a link delay (a
    /// fault). It runs until SIGINT or SIGTERM; exit status 0, or 1 after one line on error.
    #[command(verbatim_doc_comment)]
    Bridge(testbench::bridge_cli::BridgeArgs),
    /// The ping-pong's answering end (started by `testbench latency`).
    #[command(hide = true)]
    LatencyPong {
        instance: String,
        #[arg(value_enum)]
        wait: hil_runtime::WaitStrategy,
        period_ns: u64,
        spin_margin_ns: u64,
        #[arg(long)]
        rt_priority: Option<i32>,
        #[arg(long)]
        cpu: Option<usize>,
    },
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// `testbench run --restart`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum RestartRole {
    /// controller-rt.
    Controller,
    /// The monitor.
    Monitor,
}

fn parse_fault(text: &str) -> Result<hil_runtime::faults::FaultSpec, String> {
    hil_runtime::faults::FaultSpec::parse(text).map_err(|e| e.message)
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Simulate { config, out, seed, rrd } => simulate(config, out, seed, rrd),
        Command::Bridge(args) => {
            testbench::bridge_cli::run(&args)?;
            Ok(())
        }
        Command::Stability { config, json } => stability(config, json),
        Command::Run {
            config,
            mode,
            wait,
            out,
            rt,
            instance,
            no_controller,
            no_plant,
            no_monitor,
            faults,
            restart,
            no_timeseries,
        } => {
            let code = hil_runtime::launcher::run(&hil_runtime::launcher::RunOptions {
                config,
                mode,
                wait,
                out,
                rt,
                instance,
                no_controller,
                no_plant,
                no_monitor,
                faults,
                restart: restart
                    .into_iter()
                    .map(|r| match r {
                        RestartRole::Controller => hil_runtime::faults::FaultTarget::Controller,
                        RestartRole::Monitor => hil_runtime::faults::FaultTarget::Monitor,
                    })
                    .collect(),
                no_timeseries,
                quiet: false,
            })?;
            if code != 0 {
                std::process::exit(i32::from(code));
            }
            Ok(())
        }
        Command::PaperCheck {
            configs,
            published,
            out,
            json,
            pid_samples,
        } => paper_check(configs, published, out, json, pid_samples),
        Command::ExportFmu { out } => {
            let exe = std::env::current_exe()?;
            let library = benchmark_fmu::export::library_beside(&exe)?;
            benchmark_fmu::export::write_fmu(&out, &library)?;
            println!(
                "wrote {} (FMI 3.0 co-simulation, model identifier {})",
                out.display(),
                benchmark_fmu::export::MODEL_IDENTIFIER
            );
            Ok(())
        }
        Command::FmuInfo { fmu, config } => {
            let i = fmu_plant::inspect::inspect(&fmu, &hil_runtime::plant_model::default_unpack_folder())
                .map_err(|e| anyhow::anyhow!("{}", e.message))?;
            if config {
                print!("{}", i.config_skeleton(&fmu));
            } else {
                print!("{}", i.report(&fmu));
            }
            Ok(())
        }
        Command::Sweep(args) => testbench::reproduction::cli::sweep(args),
        Command::Montecarlo(args) => testbench::reproduction::cli::montecarlo(args),
        Command::Merge(args) => testbench::reproduction::cli::merge(args),
        Command::Reproduce(args) => testbench::reproduction::cli::reproduce(args),
        Command::Replay(args) => {
            let code = testbench::replay::replay(&args)?;
            if code != 0 {
                std::process::exit(i32::from(code));
            }
            Ok(())
        }
        Command::Fuzzy(command) => fuzzy_cli::run(command),
        Command::Latency(args) => {
            let code = testbench::latency::latency(&args)?;
            if code != 0 {
                std::process::exit(i32::from(code));
            }
            Ok(())
        }
        Command::LatencyPong {
            instance,
            wait,
            period_ns,
            spin_margin_ns,
            rt_priority,
            cpu,
        } => testbench::latency::ping_pong::pong(&instance, wait, period_ns, spin_margin_ns, rt_priority, cpu),
    }
}

fn simulate(path: PathBuf, out: Option<PathBuf>, seed: Option<u64>, rrd: Option<PathBuf>) -> anyhow::Result<()> {
    use plant_rt::rig::Rig as _;
    let mut config = RunConfig::load(&path)?;
    if let Some(s) = seed {
        config.run.seed = s;
    }
    // An FMU plant is unpacked into the output folder (or under $TMPDIR without one).
    let unpack_into = out
        .clone()
        .unwrap_or_else(hil_runtime::plant_model::default_unpack_folder);
    let lp = config
        .rig_in(&unpack_into)
        .and_then(|rig| ClosedLoop::with_rig(&config, rig))
        .map_err(|e| anyhow::anyhow!("{}: {}: {}", path.display(), e.field, e.message))?;
    let mut recorder = match &rrd {
        Some(file) => {
            let mut info = monitor::RunInfo::new(monitor::Source::InProcess);
            info.config_file = Some(path.display().to_string());
            // the resolved config (the text `testbench run` records and keeps in its run
            // folder); the seed that ran is `seed` beside it (`--seed` may override the file's)
            let doc = config_file::resolve(&path)?;
            info.config_text = Some(doc.text()?);
            info.config_files = monitor::listener::named_files(&path, &doc);
            info.seed = Some(config.run.seed);
            info.git_revision = monitor::listener::git_revision();
            info.controller_period_s = Some(config.run.controller_period_s);
            info.rule_names = lp.controller().rule_names();
            info.name = Some(config.display_name());
            let rig = lp.rig();
            info.plant_outputs = !rig.output_names().is_empty();
            let mut rec = monitor::Recorder::create(file, &info, monitor::RecorderOptions::default())
                .with_context(|| format!("creating {}", file.display()))?;
            if info.plant_outputs {
                rec.plant_info(&wire_contract::PlantInfo::new(rig.plant_name(), rig.output_names(), 0))
                    .with_context(|| format!("writing {}", file.display()))?;
            }
            Some(rec)
        }
        None => None,
    };
    let mut record_error = None;
    let started = std::time::Instant::now();
    let mut writer = match &out {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let f = std::fs::File::create(dir.join("timeseries.csv")).context("creating timeseries.csv")?;
            let mut w = std::io::BufWriter::new(f);
            writeln!(w, "{}", hil_runtime::timeseries::CSV_HEADER)?;
            Some(w)
        }
        None => None,
    };
    let mut write_error = None;
    let mut write_csv = |s: &hil_runtime::closed_loop::Sample| {
        if let Some(w) = writer.as_mut()
            && write_error.is_none()
            && let Err(e) = hil_runtime::timeseries::write_row(w, s)
        {
            write_error = Some(e);
        }
    };
    let outcome = match recorder.as_mut() {
        None => lp.run(write_csv),
        Some(r) => lp.run_observed(|step| {
            write_csv(&step.sample);
            record_step(r, &mut record_error, step);
        }),
    };
    if let Some(e) = write_error {
        return Err(e).context("writing timeseries.csv");
    }
    if let Some(e) = record_error {
        return Err(e).context("writing the recording");
    }
    if let (Some(r), Some(file)) = (recorder, &rrd) {
        r.finish().with_context(|| format!("writing {}", file.display()))?;
    }
    let elapsed = started.elapsed();
    let plant_fault = outcome.plant_fault.clone();
    let m = &outcome.metrics;
    println!("{} ({})", config.display_name(), path.display());
    println!(
        "  t_y = {} s   t_L = {} s   y_max = {:.3} m   effort |u| = {:.3} N s   effort u = {:.3} N s{}",
        m.t_y,
        m.t_l,
        m.y_max_m,
        m.effort_abs_n_s,
        m.effort_signed_n_s,
        m.overshoot_percent
            .map(|o| format!("   overshoot = {o:.1} %"))
            .unwrap_or_default()
    );
    println!(
        "  {} controller steps, {} plant steps in {:.1} ms{}",
        outcome.controller_steps,
        outcome.plant_steps,
        elapsed.as_secs_f64() * 1e3,
        if outcome.non_finite_commands > 0 {
            format!(", {} non-finite commands held", outcome.non_finite_commands)
        } else {
            String::new()
        }
    );
    if let Some(dir) = out {
        if let Some(mut w) = writer {
            w.flush().context("writing timeseries.csv")?;
        }
        let recording = rrd.as_ref().map(|f| f.display().to_string());
        hil_runtime::run_summary::RunSummary::simulate(path.display().to_string(), config, &outcome, recording)
            .write(&dir)
            .context("writing summary.json")?;
        println!("  wrote {}/summary.json and timeseries.csv", dir.display());
    }
    if let Some(file) = &rrd {
        println!("  wrote {} (open with: rerun {})", file.display(), file.display());
    }
    if let Some(fault) = plant_fault {
        anyhow::bail!("{}: the plant failed: {fault}", path.display());
    }
    Ok(())
}

/// One step of an in-process run into the recording: the samples a monitor would
/// receive for it, the controller's telemetry as controller-rt publishes it
/// ([`hil_runtime::controller_loop::telemetry_of`]) and its execution time. The first recording
/// error stops the recording (the run and its CSV go on); the caller reports it.
fn record_step(
    r: &mut monitor::Recorder,
    record_error: &mut Option<monitor::RecorderError>,
    step: &hil_runtime::closed_loop::StepView<'_>,
) {
    use wire_contract::{StepTiming, answer};
    if record_error.is_some() {
        return;
    }
    let sequence = step.reading.step;
    let telemetry = hil_runtime::controller_loop::telemetry_of(step.controller, sequence, step.execution_ns);
    let timing = StepTiming {
        contract_version: wire_contract::CONTRACT_VERSION,
        answer: answer::ON_TIME,
        sequence,
        tick_monotonic_ns: 0,
        wakeup_error_ns: 0,
        round_trip_ns: 0,
        controller_execution_ns: step.execution_ns,
        misses_total: 0,
    };
    if let Err(e) = record_in_process(r, &step.sample, &step.reading.state_measured)
        .and_then(|()| r.telemetry(&telemetry))
        .and_then(|()| r.timing(&timing))
        .and_then(|()| match step.outputs {
            [] => Ok(()),
            values => r.plant_outputs(&wire_contract::PlantOutputs::new(sequence, step.sample.time_s, values)),
        })
    {
        *record_error = Some(e);
    }
}

/// One in-process sample as the wire samples a monitor would receive for that step (what
/// the in-process loop does not know is left out by the recorder for `Source::InProcess`).
fn record_in_process(
    r: &mut monitor::Recorder,
    s: &hil_runtime::closed_loop::Sample,
    state_measured: &[f64; 4],
) -> Result<(), monitor::RecorderError> {
    use wire_contract::{ActuatorSample, CONTRACT_VERSION, GroundTruth, SensorSample};
    r.sensor(&SensorSample {
        contract_version: CONTRACT_VERSION,
        flags: 0,
        sequence: s.step,
        sim_time_s: s.time_s,
        published_monotonic_ns: 0,
        y_measured_m: s.y_measured_m,
        state_measured: *state_measured,
        reference_m: s.reference_m,
    })?;
    r.ground_truth(&GroundTruth {
        contract_version: CONTRACT_VERSION,
        flags: 0,
        sequence: s.step,
        sim_time_s: s.time_s,
        state: s.state,
        spring_length_m: s.spring_length_m,
        u_held_n: f64::NAN,
        u_applied_n: s.u_applied_n,
    })?;
    r.actuator(&ActuatorSample {
        contract_version: CONTRACT_VERSION,
        flags: 0,
        answers_sequence: s.step,
        u_command_n: s.u_command_n,
        sensor_published_monotonic_ns: 0,
        received_monotonic_ns: 0,
        published_monotonic_ns: 0,
    })
}

fn stability(path: PathBuf, json: bool) -> anyhow::Result<()> {
    let config = RunConfig::load(&path)?;
    let report = testbench::stability::analyse(&config).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!("{} ({})", config.display_name(), path.display());
    println!(
        "  configured plant: {} (spectral radius {:.6})",
        if report.stable { "stable" } else { "UNSTABLE" },
        report.spectral_radius
    );
    println!("  closed-loop poles (continuous equivalent, 1/s):");
    for p in &report.poles {
        println!("    {:>10.4} {:+.4}j", p[0], p[1]);
    }
    for r in &report.ranges {
        let list: Vec<String> = r.intervals.iter().map(|i| i.to_string()).collect();
        println!(
            "  stable {:<2} in {} (scanned [{}, {}])",
            r.parameter.name(),
            if list.is_empty() {
                "nowhere".to_string()
            } else {
                list.join(" and ")
            },
            r.scan[0],
            r.scan[1]
        );
    }
    Ok(())
}

fn paper_check(
    configs: PathBuf,
    published: PathBuf,
    out: PathBuf,
    json: Option<PathBuf>,
    pid_samples: usize,
) -> anyhow::Result<()> {
    let paper = testbench::paper_check::Published::load(&published)?;
    let check = testbench::paper_check::run(&configs, pid_samples)?;
    let command = format!(
        "testbench paper-check --configs {} --published {} --out {} --pid-samples {pid_samples}",
        configs.display(),
        published.display(),
        out.display()
    );
    let text = testbench::paper_check::render(&check, &paper, &command);
    std::fs::write(&out, &text).with_context(|| format!("writing {}", out.display()))?;
    println!("wrote {}", out.display());
    if let Some(j) = json {
        std::fs::write(&j, serde_json::to_string_pretty(&check)? + "\n")
            .with_context(|| format!("writing {}", j.display()))?;
        println!("wrote {}", j.display());
    }
    Ok(())
}
