//! What replay costs: reading a 60 s, 1 kHz recording, and replaying it in process, beside the
//! in-process run of the same config (`testbench simulate`'s loop) in the same run.
//!
//! `cargo bench --bench replay [-- --repeat N]`: records `testbench simulate CONFIG --rrd`
//! for each config, then times, N times each, `monitor::readback::read` of that file, the
//! conversion to a replay input, a closed-loop replay through the recorded controller and
//! the plain in-process run. Prints min / median / max in ms; figures in docs/BENCHMARKS.md.

use hil_runtime::closed_loop::ClosedLoop;
use hil_runtime::replay;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;
use testbench::replay::recording::{self, Source};

fn stats(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2], v[v.len() - 1])
}

fn time<T>(repeat: usize, mut f: impl FnMut() -> T) -> (f64, f64, f64) {
    let mut ms = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        let t = Instant::now();
        std::hint::black_box(f());
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    stats(ms)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let repeat = args
        .iter()
        .position(|a| a == "--repeat")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(20usize);
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    // Scratch files in the cargo target dir this bench was built into (CARGO_TARGET_DIR
    // respected), beside the binaries.
    let exe = std::env::current_exe().expect("bench binary path");
    let target = exe
        .ancestors()
        .find(|p| p.join("CACHEDIR.TAG").is_file())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| repo.join("target"));
    let dir: PathBuf = target.join("bench-replay");
    std::fs::create_dir_all(&dir).expect("bench folder");
    println!("| config | what | min ms | median ms | max ms |");
    println!("|---|---|---|---|---|");
    for name in ["scenario1_comp1.toml", "scenario1_lqg.toml", "scenario1_qrc_b_pfi.toml"] {
        let config = repo.join("configs").join(name);
        let rrd = dir.join(name.replace(".toml", ".rrd"));
        let st = Command::new(env!("CARGO_BIN_EXE_testbench"))
            .arg("simulate")
            .arg(&config)
            .arg("--rrd")
            .arg(&rrd)
            .stdout(std::process::Stdio::null())
            .status()
            .expect("testbench simulate");
        assert!(st.success(), "simulate {name}: {st}");
        let source = Source::of(&rrd).expect("source");
        let read = time(repeat, || monitor::readback::read(&rrd).expect("reads"));
        let rb = monitor::readback::read(&rrd).expect("reads");
        let run_config = recording::config_of(&rb, &source, &dir.join("recorded-config")).expect("config");
        let convert = time(repeat, || recording::recorded(&rb, run_config.clone()));
        let recorded = recording::recorded(&rb, run_config.clone());
        let steps = recorded.steps.len();
        let closed = time(repeat, || replay::closed_loop(&recorded, None).expect("replays"));
        let open = time(repeat, || replay::open_loop(&recorded, None).expect("replays"));
        let direct = time(repeat, || ClosedLoop::new(&run_config).expect("builds").run(|_| {}));
        let label = name.trim_end_matches(".toml");
        for (what, (lo, med, hi)) in [
            ("read the .rrd", read),
            ("recording to replay input", convert),
            ("closed-loop replay", closed),
            ("open-loop replay", open),
            ("in-process run (simulate's loop)", direct),
        ] {
            println!("| {label} ({steps} steps) | {what} | {lo:.2} | {med:.2} | {hi:.2} |");
        }
    }
}
