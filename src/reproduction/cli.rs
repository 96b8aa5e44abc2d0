//! The `sweep`, `montecarlo` and `reproduce` subcommands: their arguments (clap) and what
//! they print and write. `src/main.rs` only dispatches to these.

use super::criterion::BoundedCriterion;
use super::grid::{Axis, ParameterDistribution};
use super::montecarlo::{self, MonteCarloSpec};
use super::reproduce::{self, ReproduceOptions};
use super::runner::ScenarioChoice;
use super::shard::{self, ConfigIdentity, Identity, Output, Shard, ShardFile};
use super::sweep::{self, EdgeScan, SweepPieces, SweepSpec};
use hil_runtime::run_config::RunConfig;
use std::io::IsTerminal;
use std::path::PathBuf;

/// The bounded-states criterion, as options.
#[derive(Debug, Clone, clap::Args)]
pub struct CriterionArgs {
    /// Horizon of the bounded-states criterion (QRC stability), s.
    #[arg(long, default_value_t = BoundedCriterion::default().horizon_s)]
    pub horizon_s: f64,
    /// Envelope windows at the end of the horizon.
    #[arg(long, default_value_t = BoundedCriterion::default().windows)]
    pub windows: usize,
    /// Length of each envelope window, s.
    #[arg(long, default_value_t = BoundedCriterion::default().window_s)]
    pub window_s: f64,
    /// Largest allowed growth of the envelope from the first window to the last.
    #[arg(long, default_value_t = BoundedCriterion::default().growth_limit)]
    pub growth_limit: f64,
    /// Envelope below which a loop counts as settled, m.
    #[arg(long, default_value_t = BoundedCriterion::default().floor)]
    pub floor: f64,
    /// Largest fall of the envelope from the first window to the last that still counts as
    /// decaying (converging, i.e. stable), in (0, 1).
    #[arg(long, default_value_t = BoundedCriterion::default().decay_limit)]
    pub decay_limit: f64,
}

impl CriterionArgs {
    fn criterion(&self) -> anyhow::Result<BoundedCriterion> {
        let c = BoundedCriterion {
            horizon_s: self.horizon_s,
            windows: self.windows,
            window_s: self.window_s,
            growth_limit: self.growth_limit,
            decay_limit: self.decay_limit,
            floor: self.floor,
        };
        c.validate().map_err(|e| anyhow::anyhow!("--{}", e.replace('_', "-")))?;
        Ok(c)
    }
}

/// `--scenario`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ScenarioArg {
    /// As in the config.
    Config,
    /// Scenario 1: unit impulse on m2.
    #[value(name = "1", alias = "impulse")]
    One,
    /// Scenario 4: unit step of the reference, |u| <= 1 (added if the config has no limit).
    #[value(name = "4", alias = "step")]
    Four,
}

impl ScenarioArg {
    fn choice(self) -> ScenarioChoice {
        match self {
            ScenarioArg::Config => ScenarioChoice::Config,
            ScenarioArg::One => ScenarioChoice::Impulse,
            ScenarioArg::Four => ScenarioChoice::Step,
        }
    }
}

/// `--noise`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NoiseArg {
    /// As in the config.
    Config,
    /// Noise on.
    On,
    /// Noise off.
    Off,
    /// Every point with and without noise (sweep only).
    Both,
}

/// `testbench sweep`.
#[derive(Debug, Clone, clap::Args)]
pub struct SweepArgs {
    /// Run config (TOML).
    pub config: PathBuf,
    /// Spring constants: lin:A:B:N, log:A:B:N, list:V1,V2,... or V1,V2,... (default: the config's).
    #[arg(long)]
    pub k: Option<String>,
    /// Masses m1, same forms (default: the config's).
    #[arg(long)]
    pub m1: Option<String>,
    /// Masses m2, same forms (default: the config's).
    #[arg(long)]
    pub m2: Option<String>,
    /// Scenario of every point.
    #[arg(long, value_enum, default_value = "config")]
    pub scenario: ScenarioArg,
    /// Measurement noise.
    #[arg(long, value_enum, default_value = "config")]
    pub noise: NoiseArg,
    /// Noise seeds, comma separated (default: the config's).
    #[arg(long, value_delimiter = ',')]
    pub seeds: Vec<u64>,
    /// Also judge linear loops by the simulated bounded-states criterion.
    #[arg(long)]
    pub simulated_stability: bool,
    /// Bisect the edges of the stable and the L-settling k-ranges for every m1, m2, noise, seed.
    #[arg(long)]
    pub edges: bool,
    /// Scan of the edge search: K_LOW:K_HIGH:POINTS (log-spaced).
    #[arg(long, default_value = "0.01:1000:41")]
    pub edge_scan: String,
    /// Output folder for sweep.csv and sweep.json (default runs/sweep-<config stem>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only shard I of N of the sweep (1-based: the shards of a 3-way split are 1/3, 2/3
    /// and 3/3; shard I runs the grid points, then edge searches, numbered I-1 modulo N).
    /// Writes DIR/sweep.shard-I-of-N.json instead of sweep.csv and sweep.json; once all N
    /// have run, `testbench merge DIR` writes those, byte for byte as one unsharded run.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// The stability criterion for QRC.
    #[command(flatten)]
    pub criterion: CriterionArgs,
}

fn parse_scan(text: &str) -> anyhow::Result<EdgeScan> {
    let parts: Vec<&str> = text.split(':').collect();
    let bad = || {
        anyhow::anyhow!(
            "--edge-scan: expected K_LOW:K_HIGH:POINTS with 0 < K_LOW < K_HIGH and POINTS >= 2, got {text:?}"
        )
    };
    let [lo, hi, n] = parts.as_slice() else {
        return Err(bad());
    };
    let (lo, hi, n): (f64, f64, usize) = (
        lo.parse().map_err(|_| bad())?,
        hi.parse().map_err(|_| bad())?,
        n.parse().map_err(|_| bad())?,
    );
    if !(lo > 0.0 && hi > lo && hi.is_finite() && n >= 2) {
        return Err(bad());
    }
    Ok(EdgeScan {
        k_low: lo,
        k_high: hi,
        points: n,
        ..EdgeScan::default()
    })
}

fn show_progress(quiet: bool) -> bool {
    !quiet && std::io::stderr().is_terminal()
}

/// Runs `testbench sweep`.
pub fn sweep(args: SweepArgs) -> anyhow::Result<()> {
    let shard = parse_shard(args.shard.as_deref())?;
    let config = RunConfig::load(&args.config)?;
    let plant = config
        .plant
        .require_benchmark("a sweep over k, m1, m2")
        .map_err(|e| anyhow::anyhow!("{}: {}: {}", args.config.display(), e.field, e.message))?;
    let mut spec = SweepSpec::at(&config, plant);
    if let Some(k) = &args.k {
        spec.k = Axis::parse("--k", k).map_err(anyhow::Error::msg)?;
    }
    if let Some(m1) = &args.m1 {
        spec.m1 = Axis::parse("--m1", m1).map_err(anyhow::Error::msg)?;
    }
    if let Some(m2) = &args.m2 {
        spec.m2 = Axis::parse("--m2", m2).map_err(anyhow::Error::msg)?;
    }
    spec.scenario = args.scenario.choice();
    spec.noise = match args.noise {
        NoiseArg::Config => vec![config.noise.enabled],
        NoiseArg::On => vec![true],
        NoiseArg::Off => vec![false],
        NoiseArg::Both => vec![true, false],
    };
    if !args.seeds.is_empty() {
        spec.seeds = args.seeds.clone();
    }
    spec.simulated_stability_for_linear = args.simulated_stability;
    spec.criterion = args.criterion.criterion()?;
    if args.edges {
        spec.edges = Some(parse_scan(&args.edge_scan)?);
    }
    let stem = args
        .config
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "config".into());
    let out = args.out.unwrap_or_else(|| PathBuf::from(format!("runs/sweep-{stem}")));
    let started = std::time::Instant::now();
    if let Some(shard) = shard {
        let run = sweep::run_items(&args.config, &spec, |i| shard.holds(i), show_progress(args.quiet))?;
        let elapsed = started.elapsed().as_secs_f64();
        let pieces = SweepPieces::of(&run)?;
        let (n, stable, settles) = pieces.counts();
        let identity = Identity::new(
            "sweep",
            vec![ConfigIdentity::of(&args.config, &config)?],
            &pieces.head_text()?,
            run.items(),
        );
        let file = ShardFile::new(shard, identity, Output::Sweep(pieces))?;
        let path = file.write(&out)?;
        println!(
            "{} ({}): shard {shard} of sweep job {}",
            run.name,
            args.config.display(),
            file.job
        );
        println!(
            "  {n} of {} points and {} of {} edge searches in {elapsed:.2} s on {} threads: {stable} stable, {settles} with |L| <= band after {} s",
            run.total_points,
            run.edges.len(),
            run.total_edges,
            rayon::current_num_threads(),
            spec.l_within_s
        );
        println!("  wrote {}", path.display());
        println!(
            "  once all {} shards have run: testbench merge {}",
            shard.count,
            out.display()
        );
        return Ok(());
    }
    let result = sweep::run(&args.config, &spec, show_progress(args.quiet))?;
    let elapsed = started.elapsed().as_secs_f64();
    let (csv_path, json_path) = SweepPieces::of_result(&result)?.write(&out)?;
    let n = result.points.len();
    let stable = result.points.iter().filter(|p| p.stable).count();
    let settles = result.points.iter().filter(|p| p.l_settles).count();
    println!("{} ({})", result.name, args.config.display());
    println!(
        "  {n} points in {elapsed:.2} s on {} threads: {stable} stable ({}), {settles} with |L| <= band after {} s",
        rayon::current_num_threads(),
        if result.linear { "eigenvalues" } else { "converging" },
        spec.l_within_s
    );
    for e in &result.edges {
        println!("  {}", sweep::edge_line(e));
    }
    println!("  wrote {} and {}", csv_path.display(), json_path.display());
    Ok(())
}

fn parse_shard(text: Option<&str>) -> anyhow::Result<Option<Shard>> {
    text.map(Shard::parse).transpose().map_err(anyhow::Error::msg)
}

/// `testbench montecarlo`.
#[derive(Debug, Clone, clap::Args)]
pub struct MonteCarloArgs {
    /// Run configs (TOML), one per controller; all see the same samples.
    #[arg(required = true)]
    pub configs: Vec<PathBuf>,
    /// Distribution of k: fixed:V, uniform:A:B, loguniform:A:B or normal:MEAN:STD.
    #[arg(long, default_value = "loguniform:0.5:2")]
    pub k: String,
    /// Distribution of m1.
    #[arg(long, default_value = "fixed:1")]
    pub m1: String,
    /// Distribution of m2.
    #[arg(long, default_value = "fixed:1")]
    pub m2: String,
    /// Number of samples.
    #[arg(long, default_value_t = 1000)]
    pub samples: usize,
    /// Seed of the draws.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Measurement noise (each sample has its own noise seed).
    #[arg(long, value_enum, default_value = "config")]
    pub noise: NoiseArg,
    /// Scenario.
    #[arg(long, value_enum, default_value = "config")]
    pub scenario: ScenarioArg,
    /// Length of the metric run, s (default: the config's metric horizon, 40 s).
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Settling specification: t_y above this misses it, s.
    #[arg(long, default_value_t = 15.0)]
    pub t_y_limit_s: f64,
    /// Effort specification: |u| above this misses it, N.
    #[arg(long, default_value_t = 1.0)]
    pub u_limit_n: f64,
    /// Normal quantile of the Wilson intervals (1.96: 95 %).
    #[arg(long, default_value_t = 1.96)]
    pub z: f64,
    /// Output folder for montecarlo.json and montecarlo.csv.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only shard I of N of the samples (1-based: the shards of a 3-way split are 1/3,
    /// 2/3 and 3/3; shard I runs the samples numbered I-1 modulo N, for every config). Needs
    /// --out: writes DIR/montecarlo.shard-I-of-N.json; once all N have run, `testbench merge
    /// DIR` writes montecarlo.json and montecarlo.csv as one unsharded run (wall_s: the sum
    /// over the shards).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// The stability criterion for QRC.
    #[command(flatten)]
    pub criterion: CriterionArgs,
}

fn percent(e: &montecarlo::Estimate) -> String {
    format!("{:.2} % [{:.2}, {:.2}]", 100.0 * e.p, 100.0 * e.low, 100.0 * e.high)
}

/// Runs `testbench montecarlo`.
pub fn montecarlo(args: MonteCarloArgs) -> anyhow::Result<()> {
    let shard = parse_shard(args.shard.as_deref())?;
    if let (Some(s), None) = (shard, &args.out) {
        anyhow::bail!(
            "--shard: needs --out DIR, the folder shard {s} writes {} into (the same for every shard)",
            s.file_name("montecarlo")
        );
    }
    let mut spec = MonteCarloSpec::new(args.samples, args.seed);
    spec.k = ParameterDistribution::parse("--k", &args.k).map_err(anyhow::Error::msg)?;
    spec.m1 = ParameterDistribution::parse("--m1", &args.m1).map_err(anyhow::Error::msg)?;
    spec.m2 = ParameterDistribution::parse("--m2", &args.m2).map_err(anyhow::Error::msg)?;
    spec.noise = match args.noise {
        NoiseArg::Config => None,
        NoiseArg::On => Some(true),
        NoiseArg::Off => Some(false),
        NoiseArg::Both => anyhow::bail!("--noise: expected config, on or off for a Monte Carlo run"),
    };
    spec.scenario = args.scenario.choice();
    if let Some(d) = args.duration_s
        && !(d.is_finite() && d > 0.0)
    {
        anyhow::bail!("--duration-s: expected a finite number > 0, got {d}");
    }
    spec.duration_s = args.duration_s;
    spec.t_y_limit_s = args.t_y_limit_s;
    spec.u_limit_n = args.u_limit_n;
    spec.z = args.z;
    spec.criterion = args.criterion.criterion()?;
    if spec.samples == 0 {
        anyhow::bail!("--samples: expected at least 1");
    }
    if let (Some(shard), Some(out)) = (shard, &args.out) {
        let result = montecarlo::run_samples(&args.configs, &spec, |i| shard.holds(i), show_progress(args.quiet))?;
        let pieces = montecarlo::MonteCarloPieces::of(&result)?;
        let title = pieces.title.clone();
        let configs = args
            .configs
            .iter()
            .map(|path| ConfigIdentity::of(path, &RunConfig::load(path)?))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let identity = Identity::new("montecarlo", configs, &pieces.head_text()?, spec.samples);
        let file = ShardFile::new(shard, identity, Output::Montecarlo(pieces))?;
        let path = file.write(out)?;
        println!("shard {shard} of montecarlo job {}: {title}", file.job);
        for c in &result.controllers {
            println!(
                "  {}: {} of {} samples in {:.3} s wall on {} threads",
                c.name,
                c.outcomes.len(),
                spec.samples,
                c.wall_s,
                rayon::current_num_threads()
            );
        }
        println!("  wrote {}", path.display());
        println!(
            "  once all {} shards have run: testbench merge {}",
            shard.count,
            out.display()
        );
        return Ok(());
    }
    let result = montecarlo::run(&args.configs, &spec, show_progress(args.quiet))?;
    println!(
        "{} samples: k {}, m1 {}, m2 {} (seed {}); 95 % Wilson intervals at z = {}",
        spec.samples,
        spec.k.describe(),
        spec.m1.describe(),
        spec.m2.describe(),
        spec.seed,
        spec.z
    );
    for c in &result.controllers {
        println!("{} ({})", c.name, c.config_file);
        println!("  P(unstable)     = {}   ({})", percent(&c.p_unstable), c.stability_by);
        println!("  P(t_y > {} s)   = {}", spec.t_y_limit_s, percent(&c.p_t_y_exceeds));
        println!("  P(|u| > {} N)    = {}", spec.u_limit_n, percent(&c.p_u_exceeds));
        println!(
            "  {:.3} s wall on {} threads ({:.1} us per sample)",
            c.wall_s,
            rayon::current_num_threads(),
            1e6 * c.wall_s / spec.samples as f64
        );
    }
    if let Some(out) = args.out {
        let (json, csv_path) = montecarlo::MonteCarloPieces::of(&result)?.write(&out)?;
        println!("  wrote {} and {}", json.display(), csv_path.display());
    }
    Ok(())
}

/// `testbench merge`.
#[derive(Debug, Clone, clap::Args)]
pub struct MergeArgs {
    /// Shard files, or folders holding them (every <command>.shard-I-of-N.json in a folder).
    #[arg(required = true, value_name = "SHARD")]
    pub shards: Vec<PathBuf>,
    /// Output folder for the merged files (default: the shards' folder, if they are all in
    /// one).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs `testbench merge`.
pub fn merge(args: MergeArgs) -> anyhow::Result<()> {
    let paths = shard::shard_paths(&args.shards)?;
    let shards = shard::collect(&paths)?;
    let (Some(first_path), Some((_, first_file))) = (paths.first(), shards.files.first()) else {
        anyhow::bail!("merge: expected shard files or folders holding them");
    };
    let job = first_file.job.clone();
    let out = match args.out {
        Some(out) => out,
        None => {
            let folder = |p: &PathBuf| {
                p.parent()
                    .filter(|f| !f.as_os_str().is_empty())
                    .map(std::path::Path::to_path_buf)
                    .unwrap_or_else(|| PathBuf::from("."))
            };
            let first = folder(first_path);
            if let Some(other) = paths.iter().map(folder).find(|f| f != &first) {
                anyhow::bail!(
                    "--out: the shards are in more than one folder ({} and {}); expected --out DIR for the merged files",
                    first.display(),
                    other.display()
                );
            }
            first
        }
    };
    let count = shards.files.len();
    let mut sweeps = Vec::new();
    let mut runs = Vec::new();
    for (path, file) in shards.files {
        match file.output {
            Output::Sweep(p) => sweeps.push(p),
            Output::Montecarlo(p) => runs.push(p),
        }
        if !sweeps.is_empty() && !runs.is_empty() {
            anyhow::bail!("{}: a shard of another command than the others", path.display());
        }
    }
    if !sweeps.is_empty() {
        let all = SweepPieces::merge(sweeps)?;
        let (csv_path, json_path) = all.write(&out)?;
        let (n, stable, settles) = all.counts();
        println!(
            "{} ({}): {count} shards of sweep job {job} merged",
            all.name, all.config_file
        );
        println!(
            "  {n} points: {stable} stable ({}), {settles} with |L| <= band after {} s",
            if all.linear { "eigenvalues" } else { "converging" },
            all.l_within_s
        );
        for e in &all.edges {
            println!("  {}", e.line);
        }
        println!("  wrote {} and {}", csv_path.display(), json_path.display());
    } else {
        let all = montecarlo::MonteCarloPieces::merge(runs)?;
        let (json, csv_path) = all.write(&out)?;
        println!("{count} shards of montecarlo job {job} merged");
        for line in all.summary_lines() {
            println!("{line}");
        }
        println!("  wrote {} and {}", json.display(), csv_path.display());
    }
    Ok(())
}

/// `testbench reproduce`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReproduceArgs {
    /// Output folder: report.md, results.json and the figures (SVG and PNG).
    #[arg(long, default_value = "docs/reproduction")]
    pub out: PathBuf,
    /// Folder of the run configs.
    #[arg(long, default_value = "configs")]
    pub configs: PathBuf,
    /// The published figures.
    #[arg(long, default_value = "docs/paper-results.toml")]
    pub published: PathBuf,
    /// Only these controllers (comma separated keys, e.g. comp1,qrc_a_pfi).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Skip the Figure 10 range searches.
    #[arg(long)]
    pub no_ranges: bool,
    /// Two values per family instead of the paper's (a fast smoke run).
    #[arg(long)]
    pub quick: bool,
    /// Scan of the range searches: K_LOW:K_HIGH:POINTS (log-spaced; refined to 3 % where
    /// neighbouring verdicts differ or a metric is near its threshold).
    #[arg(long, default_value = "0.01:1000:41")]
    pub edge_scan: String,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Print what each experiment cost (simulations, simulated time, wall time of its jobs).
    #[arg(long)]
    pub timings: bool,
    /// Samples per controller of the stochastic-robustness (Monte Carlo) section; 0 leaves
    /// it out.
    #[arg(long, default_value_t = reproduce::MONTECARLO_SAMPLES)]
    pub mc_samples: usize,
    /// Seed of the Monte Carlo draws.
    #[arg(long, default_value_t = reproduce::MONTECARLO_SEED)]
    pub mc_seed: u64,
    /// Noise seeds (1..=N) of every table entry with a published value, judged by their
    /// spread; 0 judges the config's seed alone.
    #[arg(long, default_value_t = reproduce::TABLE_SEEDS)]
    pub seeds: u64,
    /// The stability criterion for QRC.
    #[command(flatten)]
    pub criterion: CriterionArgs,
}

/// Runs `testbench reproduce`.
pub fn reproduce(args: ReproduceArgs) -> anyhow::Result<()> {
    let mut options = ReproduceOptions::new(&args.configs, &args.published);
    options.only = args.only.clone();
    options.ranges = !args.no_ranges;
    options.quick = args.quick;
    options.scan = parse_scan(&args.edge_scan)?;
    options.criterion = args.criterion.criterion()?;
    options.progress = show_progress(args.quiet);
    options.seeds = args.seeds;
    options.montecarlo = (args.mc_samples > 0).then(|| {
        let mut spec = MonteCarloSpec::reproduction(args.mc_samples, args.mc_seed);
        spec.criterion = options.criterion;
        spec
    });
    let mut command = format!("testbench reproduce --out {}", args.out.display());
    if args.configs.as_path() != std::path::Path::new("configs") {
        command += &format!(" --configs {}", args.configs.display());
    }
    if args.published.as_path() != std::path::Path::new("docs/paper-results.toml") {
        command += &format!(" --published {}", args.published.display());
    }
    if !args.only.is_empty() {
        command += &format!(" --only {}", args.only.join(","));
    }
    if args.no_ranges {
        command += " --no-ranges";
    }
    if args.quick {
        command += " --quick";
    }
    if args.mc_samples != reproduce::MONTECARLO_SAMPLES {
        command += &format!(" --mc-samples {}", args.mc_samples);
    }
    if args.seeds != reproduce::TABLE_SEEDS {
        command += &format!(" --seeds {}", args.seeds);
    }
    if args.mc_seed != reproduce::MONTECARLO_SEED {
        command += &format!(" --mc-seed {}", args.mc_seed);
    }
    if args.edge_scan != "0.01:1000:41" {
        command += &format!(" --edge-scan {}", args.edge_scan);
    }
    if options.criterion != BoundedCriterion::default() {
        let c = options.criterion;
        command += &format!(
            " --horizon-s {} --windows {} --window-s {} --growth-limit {} --floor {}",
            c.horizon_s, c.windows, c.window_s, c.growth_limit, c.floor
        );
    }
    let started = std::time::Instant::now();
    let reproduction = reproduce::run(&options, &command)?;
    let files = reproduce::write(&reproduction, &args.out)?;
    let (agree, differ) = super::report::tally(&reproduction);
    println!(
        "reproduced {} controllers: {} simulated points reported, {agree} published numbers agree, {differ} differ",
        reproduction.controllers.len(),
        reproduction.points.len()
    );
    println!(
        "  simulations {:.2} s, total {:.2} s wall on {} threads",
        reproduction.wall_s,
        started.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    println!("  wrote {} files into {}", files.len(), args.out.display());
    if args.timings {
        let mut t = reproduction.timings.clone();
        t.sort_by(|a, b| b.job_wall_s.total_cmp(&a.job_wall_s));
        println!(
            "  {:<28} {:>5} {:>6} {:>12} {:>10}",
            "experiment", "jobs", "runs", "simulated s", "job wall s"
        );
        for x in &t {
            println!(
                "  {:<28} {:>5} {:>6} {:>12.0} {:>10.2}",
                x.experiment, x.jobs, x.runs, x.simulated_s, x.job_wall_s
            );
        }
    }
    Ok(())
}
