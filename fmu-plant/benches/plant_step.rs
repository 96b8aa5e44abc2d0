//! Cost of one plant step (one controller period of 1 ms, one `doStep`), in one run: the
//! native benchmark plant, the same plant through its exported FMI 3.0 FMU, and a DC motor
//! written in Python (pythonfmu, FMI 2.0). Each rig is stepped 20 000 times with the same
//! commands; the time of every `Rig::advance` is kept and reported as percentiles.
//!
//!   cargo bench -p fmu-plant --bench plant_step
//!
//! The Python FMU needs pythonfmu: the venv tests/fmu_plant.rs makes (target/pyenv-fmu), or
//! the interpreter in `$FMU_PYTHON`; without either its row is skipped, saying so.

use fmu_plant::{FmuOutputs, FmuPlantConfig, FmuRig};
use plant_rt::rig::Rig;
use plant_rt::{ActuatorConfig, MetricsConfig, NoiseConfig, PlantConfig, RunSection, Scenario, SimulatedRig};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

const STEPS: usize = 20_000;

fn run_section() -> RunSection {
    RunSection {
        name: None,
        duration_s: STEPS as f64 * 1e-3 + 1.0,
        plant_step_s: 1e-3,
        controller_period_s: 1e-3,
        seed: 1,
    }
}

fn time_steps(rig: &mut impl Rig) -> Vec<f64> {
    let mut ns = Vec::with_capacity(STEPS);
    for i in 0..STEPS {
        let u = (i as f64 * 1e-3 * 2.1).sin();
        let t = Instant::now();
        rig.advance(u);
        ns.push(t.elapsed().as_nanos() as f64);
        std::hint::black_box(rig.reading());
    }
    ns.sort_by(f64::total_cmp);
    ns
}

fn row(name: &str, ns: &[f64]) {
    let q = |p: f64| ns[((ns.len() as f64 - 1.0) * p).round() as usize] / 1e3;
    println!(
        "{name:<34} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>9.2}",
        q(0.0),
        q(0.5),
        q(0.99),
        q(0.999),
        q(1.0)
    );
}

fn fmu_config(
    file: PathBuf,
    input: &str,
    outputs: FmuOutputs,
    start: &[(&str, f64)],
    python: Option<PathBuf>,
) -> FmuPlantConfig {
    FmuPlantConfig {
        fmu_file: file,
        input: input.into(),
        outputs,
        start_values: start
            .iter()
            .map(|(k, v)| (k.to_string(), *v))
            .collect::<BTreeMap<_, _>>(),
        impulse_parameter: None,
        python,
    }
}

fn python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("FMU_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let exe = std::env::current_exe().ok()?;
    let target = exe.ancestors().find(|p| p.join("CACHEDIR.TAG").is_file())?;
    let py = target.join("pyenv-fmu/bin/python");
    py.is_file().then_some(py)
}

fn main() {
    let dir = std::env::temp_dir().join(format!("fmu-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let run = run_section();
    let scenario = Scenario::ReferenceStep { reference_m: 1.0 };
    let noise = NoiseConfig::default();
    let metrics = MetricsConfig::default();
    println!("plant step (one 1 ms period, one doStep), {STEPS} steps each, us:");
    println!(
        "{:<34} {:>8} {:>8} {:>8} {:>8} {:>9}",
        "plant", "min", "p50", "p99", "p99.9", "max"
    );

    let plant = PlantConfig {
        m1_kg: 1.0,
        m2_kg: 1.0,
        k_n_per_m: 1.0,
        actuator: ActuatorConfig {
            lag_bandwidth_rad_s: Some(40.0),
            saturation_n: None,
        },
    };
    let mut native = SimulatedRig::new(&run, &plant, scenario, &noise, metrics).expect("native rig");
    row("native (plant_rt::Plant)", &time_steps(&mut native));

    let exe = std::env::current_exe().expect("bench exe");
    let library = benchmark_fmu::export::library_beside(&exe).expect("libbenchmark_fmu.so");
    let fmu = dir.join("acc_benchmark.fmu");
    benchmark_fmu::export::write_fmu(&fmu, &library).expect("exported FMU");
    let outputs = FmuOutputs {
        y: "x2".into(),
        state: Some(["x1".into(), "x2".into(), "v1".into(), "v2".into()]),
        spring_length: Some("spring_length".into()),
        force: Some("force".into()),
        record: None,
    };
    let cfg = fmu_config(fmu, "u", outputs, &[("lag_bandwidth", 40.0), ("step", 1e-3)], None);
    let mut exported = FmuRig::new(&run, &cfg, scenario, &noise, metrics, &dir).expect("FMU rig");
    row("same plant as FMI 3.0 FMU", &time_steps(&mut exported));

    match python() {
        None => println!(
            "{:<34} skipped: no pythonfmu venv (run tests/fmu_plant.rs first, or set FMU_PYTHON)",
            "DC motor, pythonfmu FMI 2.0 FMU"
        ),
        Some(py) => {
            let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/support/dc_motor_fmu.py");
            let st = std::process::Command::new(&py)
                .args(["-m", "pythonfmu", "build", "-f"])
                .arg(&script)
                .arg("-d")
                .arg(&dir)
                .status()
                .expect("pythonfmu runs");
            assert!(st.success(), "pythonfmu build failed");
            let outputs = FmuOutputs {
                y: "angle".into(),
                state: None,
                spring_length: None,
                force: None,
                record: None,
            };
            let cfg = fmu_config(dir.join("DcMotor.fmu"), "voltage", outputs, &[], Some(py));
            let mut motor = FmuRig::new(&run, &cfg, scenario, &noise, metrics, &dir).expect("Python FMU rig");
            row("DC motor, pythonfmu FMI 2.0 FMU", &time_steps(&mut motor));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
