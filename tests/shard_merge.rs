//! `testbench sweep --shard I/N`, `testbench montecarlo --shard I/N` and `testbench merge` as
//! a job array runs them: the merged files are the unsharded run's, byte for byte, and the
//! merge refuses shards that are not the N shards of one job with a one-line error.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn testbench() -> Command {
    Command::new(env!("CARGO_BIN_EXE_testbench"))
}

fn config(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("configs")
        .join(name)
        .display()
        .to_string()
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

fn run(args: &[&str], out: &Path) -> Output {
    testbench().args(args).arg("--out").arg(out).output().expect("runs")
}

fn ok(output: &Output) -> String {
    assert!(
        output.status.success(),
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// The one line of a failed command's stderr.
fn refused(output: &Output) -> String {
    assert!(!output.status.success(), "{}", String::from_utf8_lossy(&output.stdout));
    let stderr = String::from_utf8_lossy(&output.stderr).trim().to_string();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn merge(paths: &[&Path]) -> Output {
    testbench().arg("merge").args(paths).output().expect("runs")
}

/// A small sweep of Ly with both edge searches: 6 points and 2 searches, 8 work items.
fn sweep_args() -> Vec<String> {
    [
        "sweep",
        &config("scenario1_ly.toml"),
        "--k",
        "log:0.2:5:3",
        "--m2",
        "1,1.2",
        "--edges",
        "--edge-scan",
        "2:4:2",
        "--quiet",
    ]
    .map(String::from)
    .to_vec()
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// Shards `which` of an `n`-way split of a small 3-point sweep with grid `k`, into `dir`.
fn small_sweep_shards(dir: &Path, k: &str, n: usize, which: &[usize]) -> Vec<PathBuf> {
    which
        .iter()
        .map(|i| {
            let shard = format!("{i}/{n}");
            ok(&run(
                &[
                    "sweep",
                    &config("scenario1_ly.toml"),
                    "--k",
                    k,
                    "--quiet",
                    "--shard",
                    &shard,
                ],
                dir,
            ));
            let path = dir.join(format!("sweep.shard-{i}-of-{n}.json"));
            assert!(path.is_file(), "{}", path.display());
            path
        })
        .collect()
}

#[test]
fn three_sweep_shards_merge_to_exactly_one_run() {
    let dir = tmp();
    let one = dir.path().join("one");
    let shards = dir.path().join("shards");
    let args = sweep_args();
    ok(&run(&strs(&args), &one));
    // Shards run in any order (as a job array's tasks do).
    for i in [3, 1, 2] {
        let mut a = args.clone();
        a.extend(["--shard".into(), format!("{i}/3")]);
        let stdout = ok(&run(&strs(&a), &shards));
        assert!(stdout.contains(&format!("shard {i}/3 of sweep job")), "{stdout}");
        assert!(
            !shards.join("sweep.json").exists(),
            "a shard writes only its shard file"
        );
    }
    let stdout = ok(&merge(&[&shards]));
    assert!(stdout.contains("3 shards of sweep job"), "{stdout}");
    assert!(stdout.contains("6 points"), "{stdout}");
    for file in ["sweep.json", "sweep.csv"] {
        assert!(read(&one.join(file)) == read(&shards.join(file)), "{file} differs");
    }
    // The edge searches went to shards too (items 6 and 7: shards 1 and 2).
    let json: serde_json::Value = serde_json::from_slice(&read(&shards.join("sweep.json"))).expect("json");
    assert_eq!(json["edges"].as_array().map(Vec::len), Some(2));
}

#[test]
fn three_montecarlo_shards_merge_to_exactly_one_run() {
    let dir = tmp();
    let one = dir.path().join("one");
    let shards = dir.path().join("shards");
    let args: Vec<String> = [
        "montecarlo",
        &config("scenario1_comp1.toml"),
        &config("scenario1_comp3.toml"),
        "--k",
        "loguniform:0.3:2",
        "--m1",
        "uniform:0.9:1.1",
        "--samples",
        "10",
        "--seed",
        "4",
        "--duration-s",
        "20",
        "--quiet",
    ]
    .map(String::from)
    .to_vec();
    ok(&run(&strs(&args), &one));
    for i in 1..=3 {
        let mut a = args.clone();
        a.extend(["--shard".into(), format!("{i}/3")]);
        ok(&run(&strs(&a), &shards));
    }
    // The shard files given one by one, the merged files elsewhere.
    let merged = dir.path().join("merged");
    let files: Vec<PathBuf> = (1..=3)
        .map(|i| shards.join(format!("montecarlo.shard-{i}-of-3.json")))
        .collect();
    let out = testbench()
        .arg("merge")
        .args(&files)
        .arg("--out")
        .arg(&merged)
        .output()
        .expect("runs");
    let stdout = ok(&out);
    assert_eq!(stdout.matches("P(unstable)").count(), 2, "{stdout}");
    assert!(read(&one.join("montecarlo.csv")) == read(&merged.join("montecarlo.csv")));
    // montecarlo.json is the same bytes but for the wall times (the merge's: the shards' sum).
    let without_wall = |path: &Path| -> String {
        String::from_utf8(read(path))
            .expect("utf-8")
            .lines()
            .map(|l| {
                if l.trim_start().starts_with("\"wall_s\":") {
                    "wall_s"
                } else {
                    l
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let (a, b) = (
        without_wall(&one.join("montecarlo.json")),
        without_wall(&merged.join("montecarlo.json")),
    );
    assert_eq!(a, b);
    assert_eq!(a.matches("wall_s").count(), 2);
}

#[test]
fn merge_refuses_a_missing_shard() {
    let dir = tmp();
    small_sweep_shards(dir.path(), "0.5,1,2", 3, &[1, 3]);
    let e = refused(&merge(&[dir.path()]));
    let expected = dir.path().join("sweep.shard-2-of-3.json");
    assert!(
        e.contains(&format!("{}: missing: shard 2/3", expected.display())),
        "{e}"
    );
    assert!(!dir.path().join("sweep.json").exists());
}

#[test]
fn merge_refuses_a_duplicate_shard() {
    let dir = tmp();
    let files = small_sweep_shards(dir.path(), "0.5,1,2", 3, &[1, 2, 3]);
    let copy = dir.path().join("copy-of-2.json");
    std::fs::copy(&files[1], &copy).expect("copy");
    let e = refused(&merge(&[&files[0], &files[1], &copy, &files[2]]));
    assert!(
        e.contains(&format!(
            "{}: a duplicate of shard 2/3 (also in {})",
            copy.display(),
            files[1].display()
        )),
        "{e}"
    );
}

#[test]
fn merge_refuses_a_shard_of_another_job() {
    let dir = tmp();
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    let mine = small_sweep_shards(&a, "0.5,1,2", 3, &[1, 2]);
    // Another grid: another job, even with the same config and shard count.
    let other = small_sweep_shards(&b, "0.5,1,3", 3, &[3]);
    let e = refused(&merge(&[&mine[0], &mine[1], &other[0]]));
    assert!(
        e.starts_with(&format!("error: {}: a shard of another job", other[0].display())),
        "{e}"
    );
    assert!(e.contains("its grid, draw or options differ"), "{e}");
    assert!(e.contains(&mine[0].display().to_string()), "{e}");
    // The same job split another way.
    let four = small_sweep_shards(&b, "0.5,1,2", 4, &[3]);
    let e = refused(&merge(&[&mine[0], &mine[1], &four[0]]));
    assert!(
        e.contains("shard 3/4 of a 4-way split; expected one of 3 shards"),
        "{e}"
    );
    // Shards in two folders and no --out: where should the files go?
    let rest = small_sweep_shards(&b, "0.5,1,2", 3, &[3]);
    let e = refused(&merge(&[&mine[0], &mine[1], &rest[0]]));
    assert!(e.contains("--out: the shards are in more than one folder"), "{e}");
}

#[test]
fn merge_refuses_malformed_files() {
    let dir = tmp();
    let files = small_sweep_shards(dir.path(), "0.5,1,2", 3, &[1, 2, 3]);
    let text = String::from_utf8(read(&files[0])).expect("utf-8");
    let bad = dir.path().join("bad");
    std::fs::create_dir_all(&bad).expect("dir");
    let cases: [(&str, String, &str); 5] = [
        ("truncated.json", text[..text.len() / 2].to_string(), "not a shard file"),
        ("other.json", "{\"points\": []}".into(), "not a shard file"),
        (
            "future.json",
            text.replace("testbench-shard/1", "testbench-shard/9"),
            "format \"testbench-shard/9\", expected \"testbench-shard/1\"",
        ),
        (
            "edited.json",
            text.replace("\"index\": 0,", "\"index\": 1,"),
            "malformed shard file",
        ),
        (
            "retyped.json",
            text.replace("\"total_points\": 3", "\"total_points\": \"3\""),
            "malformed shard file",
        ),
    ];
    for (name, content, expected) in cases {
        let path = bad.join(name);
        std::fs::write(&path, content).expect("write");
        let e = refused(&merge(&[&path, &files[1], &files[2]]));
        assert!(e.starts_with(&format!("error: {}: ", path.display())), "{name}: {e}");
        assert!(e.contains(expected), "{name}: {e}");
    }
    let missing = dir.path().join("nowhere.json");
    let e = refused(&merge(&[&missing]));
    assert!(e.contains(&missing.display().to_string()), "{e}");
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).expect("dir");
    let e = refused(&merge(&[&empty]));
    assert!(e.contains("no shard files in this folder"), "{e}");
}

#[test]
fn bad_shard_arguments_are_one_line_errors() {
    let dir = tmp();
    for bad in ["0/3", "4/3", "x", "1/0", "2"] {
        for command in [
            vec!["sweep".to_string(), config("scenario1_ly.toml")],
            vec!["montecarlo".to_string(), config("scenario1_comp1.toml")],
        ] {
            let out = testbench()
                .args(&command)
                .args(["--shard", bad, "--out"])
                .arg(dir.path())
                .output()
                .expect("runs");
            let e = refused(&out);
            assert!(e.contains("--shard: expected I/N with 1 <= I <= N (1-based"), "{e}");
            assert!(e.contains(&format!("got {bad:?}")), "{e}");
        }
    }
    let out = testbench()
        .args(["montecarlo", &config("scenario1_comp1.toml"), "--shard", "1/2"])
        .output()
        .expect("runs");
    assert!(refused(&out).contains("--shard: needs --out DIR"));
    assert!(std::fs::read_dir(dir.path()).map(|d| d.count()).unwrap_or(0) == 0);
}

#[test]
fn more_shards_than_points_merge_too() {
    let dir = tmp();
    let one = dir.path().join("one");
    ok(&run(
        &["sweep", &config("scenario1_ly.toml"), "--k", "0.5,1,2", "--quiet"],
        &one,
    ));
    // 3 points in 5 shards: shards 4 and 5 hold none, and must still be there.
    let shards = dir.path().join("shards");
    let files = small_sweep_shards(&shards, "0.5,1,2", 5, &[1, 2, 3, 4, 5]);
    let e = refused(&merge(&[&files[0], &files[1], &files[2], &files[3]]));
    assert!(e.contains("missing: shard 5/5"), "{e}");
    ok(&merge(&[&shards]));
    for file in ["sweep.json", "sweep.csv"] {
        assert!(read(&one.join(file)) == read(&shards.join(file)), "{file} differs");
    }
}
