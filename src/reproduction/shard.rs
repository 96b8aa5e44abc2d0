//! Sweeps and Monte Carlo runs split over machines: `--shard I/N` runs one deterministic
//! part of the work and writes a shard file; `testbench merge` checks that a set of shard
//! files are the N parts of one job, each once, and writes what the unsharded run writes.
//!
//! Which work a shard runs: the job's work items (a sweep's grid points and then its edge
//! searches; a Monte Carlo run's samples) are numbered 0, 1, ... in the order the unsharded
//! run evaluates them, and shard I of N (1-based) runs the items whose number is I - 1 modulo
//! N. Round robin rather than contiguous blocks: the cost of a point varies along the grid
//! (a sweep's k axis runs fastest, and diverging or slowly converging loops cost differently
//! from settling ones), so blocks would give one shard all the expensive corner, while every
//! N-th item gives each shard a sample of every region.
//!
//! Exactness: every item's result is evaluated on its own (no state is carried from one item
//! to the next), so a shard computes the same bits for an item as the unsharded run. A shard
//! file holds each item's output already rendered (its JSON text and its CSV row), and the
//! output files are assembled from those pieces by the same code whether they come from one
//! run or from N shards ([`pretty`], [`csv_header`], [`csv_record`]), so the merged files are
//! the unsharded run's, byte for byte. Numbers the merge computes with (a Monte Carlo run's z)
//! are read back exactly (serde_json's `float_roundtrip`).
//!
//! Identity: a shard file records the job it belongs to ([`Identity`]: the command, the
//! testbench version, each config's path as given and a hash of its resolved content, a hash
//! of the output's head, which holds the grid or the draw and every option, and the number of
//! work items), a hash of that ([`ShardFile::job`]), and which shard of how many it is. The
//! merge refuses shards of another job, duplicates, missing shards and malformed files with
//! one-line errors that name the file and what was expected.

use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The `format` of every shard file this version writes and reads.
pub const FORMAT: &str = "testbench-shard/1";

/// Which part of a job a run does: shard `index` (1-based) of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1 ..= count.
    pub index: usize,
    /// Number of shards, >= 1.
    pub count: usize,
}

impl Shard {
    /// Parses `--shard I/N` (1-based: the shards of a 3-way split are 1/3, 2/3 and 3/3).
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || {
            format!(
                "--shard: expected I/N with 1 <= I <= N (1-based: the shards of a 3-way split are 1/3, 2/3 and 3/3), got {text:?}"
            )
        };
        let (i, n) = text.trim().split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// Whether work item `item` (0-based, in the unsharded run's order) is this shard's.
    pub fn holds(&self, item: usize) -> bool {
        item % self.count == self.index - 1
    }

    /// The numbers of this shard's items among `items` work items, in order.
    pub fn items(&self, items: usize) -> impl Iterator<Item = usize> {
        (self.index - 1..items).step_by(self.count.max(1))
    }

    /// How many of `items` work items this shard holds.
    pub fn share(&self, items: usize) -> usize {
        items / self.count + usize::from(self.index - 1 < items % self.count)
    }

    /// The shard file's name: `<command>.shard-<I>-of-<N>.json`.
    pub fn file_name(&self, command: &str) -> String {
        format!("{command}.shard-{}-of-{}.json", self.index, self.count)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// 64-bit FNV-1a: a stable hash (the same on every machine and Rust version) for telling
/// jobs apart, not a cryptographic one.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// [`fnv1a64`] as 16 hex digits.
pub fn hash_hex(bytes: &[u8]) -> String {
    format!("{:016x}", fnv1a64(bytes))
}

/// Pretty JSON assembled from pieces, exactly as `serde_json::to_string_pretty` writes the
/// whole value: two-space indent, `"key": value`, `[]` and `{}` when empty. Every piece is a
/// value's pretty text at depth 0; it is indented where it is placed (a JSON string never
/// holds a raw newline, so every newline of a piece is one of the layout's).
pub mod pretty {
    use serde::Serialize;

    /// A value's pretty JSON text.
    pub fn value<T: Serialize + ?Sized>(v: &T) -> serde_json::Result<String> {
        serde_json::to_string_pretty(v)
    }

    fn indented(piece: &str) -> String {
        piece.replace('\n', "\n  ")
    }

    /// An array of pieces.
    pub fn array<S: AsRef<str>>(items: &[S]) -> String {
        if items.is_empty() {
            return "[]".into();
        }
        let body: Vec<String> = items.iter().map(|i| format!("  {}", indented(i.as_ref()))).collect();
        format!("[\n{}\n]", body.join(",\n"))
    }

    /// An object of (key, piece) fields, in order.
    pub fn object<K: AsRef<str>, S: AsRef<str>>(fields: &[(K, S)]) -> serde_json::Result<String> {
        if fields.is_empty() {
            return Ok("{}".into());
        }
        let mut body = Vec::with_capacity(fields.len());
        for (k, v) in fields {
            body.push(format!(
                "  {}: {}",
                serde_json::to_string(k.as_ref())?,
                indented(v.as_ref())
            ));
        }
        Ok(format!("{{\n{}\n}}", body.join(",\n")))
    }
}

/// One record (line) of a CSV file as the `csv` crate writes it, without the header.
pub fn csv_record<T: Serialize>(row: &T) -> anyhow::Result<String> {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    w.serialize(row)?;
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("csv: {}", e.error()))?;
    Ok(String::from_utf8(bytes)?)
}

/// The header line the `csv` crate writes before the first row of type `T` (taken from a
/// default row: the header holds only the field names).
pub fn csv_header<T: Serialize + Default>() -> anyhow::Result<String> {
    let row = T::default();
    let mut w = csv::Writer::from_writer(Vec::new());
    w.serialize(&row)?;
    let all = String::from_utf8(w.into_inner().map_err(|e| anyhow::anyhow!("csv: {}", e.error()))?)?;
    let record = csv_record(&row)?;
    all.strip_suffix(record.as_str())
        .map(str::to_owned)
        .ok_or_else(|| anyhow::anyhow!("csv: the header is not a prefix of the first row"))
}

/// A CSV file of records: the header and the records, or nothing at all when there are none
/// (as the `csv` crate writes a file with no rows).
pub fn csv_text<S: AsRef<str>>(header: &str, records: impl IntoIterator<Item = S>) -> String {
    let mut text = String::new();
    for r in records {
        if text.is_empty() {
            text.push_str(header);
        }
        text.push_str(r.as_ref());
    }
    text
}

/// A config of a job: its path as given (it is written into the output) and a hash of its
/// resolved content.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigIdentity {
    /// The path as given on the command line.
    pub path: String,
    /// [`hash_hex`] of the resolved config (its `extends` merged) as JSON.
    pub fnv1a64: String,
}

impl ConfigIdentity {
    /// The identity of the config at `path` (loaded and resolved).
    pub fn of(path: &Path, config: &hil_runtime::run_config::RunConfig) -> anyhow::Result<Self> {
        Ok(Self {
            path: path.display().to_string(),
            fnv1a64: hash_hex(serde_json::to_string(config)?.as_bytes()),
        })
    }
}

/// What makes two shards parts of the same job.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Identity {
    /// `sweep` or `montecarlo`.
    pub command: String,
    /// The testbench version that ran it.
    pub testbench: String,
    /// The configs.
    pub configs: Vec<ConfigIdentity>,
    /// [`hash_hex`] of the output's head: the spec (grid or draw, every option) and the
    /// config's name, as written into the output.
    pub head_fnv1a64: String,
    /// Work items of the whole job.
    pub items: usize,
}

impl Identity {
    /// A new identity of this testbench version.
    pub fn new(command: &str, configs: Vec<ConfigIdentity>, head: &str, items: usize) -> Self {
        Self {
            command: command.into(),
            testbench: env!("CARGO_PKG_VERSION").into(),
            configs,
            head_fnv1a64: hash_hex(head.as_bytes()),
            items,
        }
    }

    /// The job hash: [`hash_hex`] of the identity as JSON.
    pub fn job(&self) -> anyhow::Result<String> {
        Ok(hash_hex(serde_json::to_string(self)?.as_bytes()))
    }

    /// What differs between two identities, for a message: `its grid or options differ`.
    pub fn difference(&self, expected: &Identity) -> String {
        if self.command != expected.command {
            return format!("it is a {} job, not a {} job", self.command, expected.command);
        }
        if self.testbench != expected.testbench {
            return format!("testbench {} wrote it, not {}", self.testbench, expected.testbench);
        }
        let paths = |i: &Identity| i.configs.iter().map(|c| c.path.clone()).collect::<Vec<_>>();
        if paths(self) != paths(expected) {
            return format!(
                "its configs are {}, not {}",
                paths(self).join(" "),
                paths(expected).join(" ")
            );
        }
        if let Some(c) = self.configs.iter().zip(&expected.configs).find(|(a, b)| a != b) {
            return format!("its {} has other content", c.0.path);
        }
        if self.items != expected.items {
            return format!("it has {} work items, not {}", self.items, expected.items);
        }
        "its grid, draw or options differ".into()
    }

    /// `sweep of configs/a.toml, 24 work items` (for messages).
    pub fn describe(&self) -> String {
        let configs: Vec<&str> = self.configs.iter().map(|c| c.path.as_str()).collect();
        format!("{} of {}, {} work items", self.command, configs.join(" "), self.items)
    }
}

/// The output a shard holds, by command.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Output {
    /// `testbench sweep`.
    Sweep(super::sweep::SweepPieces),
    /// `testbench montecarlo`.
    Montecarlo(super::montecarlo::MonteCarloPieces),
}

impl Output {
    fn command(&self) -> &'static str {
        match self {
            Output::Sweep(_) => "sweep",
            Output::Montecarlo(_) => "montecarlo",
        }
    }

    /// The work items present (0-based, the unsharded run's numbering).
    fn items(&self) -> Vec<usize> {
        match self {
            Output::Sweep(p) => p.items(),
            Output::Montecarlo(p) => p.items(),
        }
    }

    fn head(&self) -> anyhow::Result<String> {
        match self {
            Output::Sweep(p) => p.head_text(),
            Output::Montecarlo(p) => p.head_text(),
        }
    }
}

/// A shard file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardFile {
    /// [`FORMAT`].
    pub format: String,
    /// [`Identity::job`] of `identity`.
    pub job: String,
    /// Which shard of how many.
    pub shard: Shard,
    /// The job.
    pub identity: Identity,
    /// The command line that wrote it (for people; not part of the identity).
    pub command_line: String,
    /// The shard's work items, rendered.
    pub output: Output,
}

impl ShardFile {
    /// A shard file of `output`.
    pub fn new(shard: Shard, identity: Identity, output: Output) -> anyhow::Result<Self> {
        Ok(Self {
            format: FORMAT.into(),
            job: identity.job()?,
            shard,
            identity,
            command_line: std::env::args().collect::<Vec<_>>().join(" "),
            output,
        })
    }

    /// Writes `dir/<command>.shard-I-of-N.json`; returns its path.
    pub fn write(&self, dir: &Path) -> anyhow::Result<PathBuf> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join(self.shard.file_name(self.output.command()));
        std::fs::write(&path, serde_json::to_string_pretty(self)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(path)
    }

    /// Reads and checks one shard file: its format, that its job hash is its identity's, and
    /// that it holds exactly the work items of its shard. Errors are one line naming `path`.
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        let p = path.display();
        let text =
            std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{p}: cannot read the shard file: {e}"))?;
        // The format first, so that a file of another kind or version says so.
        let format = serde_json::from_str::<serde_json::Value>(&text)
            .ok()
            .and_then(|v| v.get("format").and_then(|f| f.as_str()).map(str::to_owned));
        match format.as_deref() {
            Some(FORMAT) => {}
            Some(other) => {
                anyhow::bail!("{p}: not a shard file of this testbench: format {other:?}, expected {FORMAT:?}")
            }
            None => anyhow::bail!(
                "{p}: not a shard file: expected the JSON that `testbench sweep --shard` or `montecarlo --shard` writes, with \"format\": {FORMAT:?}"
            ),
        }
        let file: ShardFile =
            serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{p}: malformed shard file: {e}"))?;
        let shard = file.shard;
        if shard.count == 0 || shard.index == 0 || shard.index > shard.count {
            anyhow::bail!("{p}: malformed shard file: shard {shard}, expected I/N with 1 <= I <= N");
        }
        if file.identity.command != file.output.command() {
            anyhow::bail!(
                "{p}: malformed shard file: identity of a {} job holding {} output",
                file.identity.command,
                file.output.command()
            );
        }
        let job = file.identity.job()?;
        if job != file.job {
            anyhow::bail!(
                "{p}: malformed shard file: job {} is not the hash of its identity ({job}); was it edited?",
                file.job
            );
        }
        let head = hash_hex(file.output.head()?.as_bytes());
        if head != file.identity.head_fnv1a64 {
            anyhow::bail!(
                "{p}: malformed shard file: its output's head hashes to {head}, its identity says {}; was it edited?",
                file.identity.head_fnv1a64
            );
        }
        let found = file.output.items();
        if found.len() != shard.share(file.identity.items)
            || !found.iter().copied().eq(shard.items(file.identity.items))
        {
            let expected: Vec<usize> = shard.items(file.identity.items).take(7).collect();
            anyhow::bail!(
                "{p}: malformed shard file: shard {shard} of {} work items must hold items {} (those numbered {} modulo {}, in order), it holds {}",
                file.identity.items,
                items_text(&expected),
                shard.index - 1,
                shard.count,
                items_text(&found)
            );
        }
        file.output.check(path)?;
        Ok(file)
    }
}

impl Output {
    /// Checks what [`ShardFile::read`] cannot see from the item numbers alone.
    fn check(&self, path: &Path) -> anyhow::Result<()> {
        match self {
            Output::Sweep(p) => p.check(path),
            Output::Montecarlo(p) => p.check(path),
        }
    }
}

fn items_text(items: &[usize]) -> String {
    let shown: Vec<String> = items.iter().take(6).map(usize::to_string).collect();
    if items.len() > 6 {
        format!("{}, ...", shown.join(", "))
    } else if items.is_empty() {
        "none".into()
    } else {
        shown.join(", ")
    }
}

/// Whether a file name is a shard file's: `<command>.shard-<I>-of-<N>.json`.
pub fn is_shard_file_name(name: &str) -> bool {
    let Some(rest) = name.strip_suffix(".json") else {
        return false;
    };
    let Some((command, numbers)) = rest.split_once(".shard-") else {
        return false;
    };
    let Some((i, n)) = numbers.split_once("-of-") else {
        return false;
    };
    !command.is_empty()
        && !i.is_empty()
        && !n.is_empty()
        && i.bytes().all(|b| b.is_ascii_digit())
        && n.bytes().all(|b| b.is_ascii_digit())
}

/// The shard files named by `paths`: files as given, and in each folder every file named
/// like a shard file ([`is_shard_file_name`]), sorted by name.
pub fn shard_paths(paths: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for path in paths {
        let meta = std::fs::metadata(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        if meta.is_dir() {
            let mut found = Vec::new();
            let entries = std::fs::read_dir(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            for entry in entries {
                let entry = entry.map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
                if entry.file_name().to_str().is_some_and(is_shard_file_name) {
                    found.push(entry.path());
                }
            }
            if found.is_empty() {
                anyhow::bail!(
                    "{}: no shard files in this folder (expected sweep.shard-I-of-N.json or montecarlo.shard-I-of-N.json)",
                    path.display()
                );
            }
            found.sort();
            out.extend(found);
        } else {
            out.push(path.clone());
        }
    }
    if out.is_empty() {
        anyhow::bail!("merge: expected shard files or folders holding them");
    }
    Ok(out)
}

/// All N shards of one job, in shard order.
#[derive(Debug)]
pub struct Shards {
    /// The files, by shard index (1 ..= N).
    pub files: Vec<(PathBuf, ShardFile)>,
}

/// Reads the shard files and checks that they are the N shards of one job, each once: the
/// first file sets the job, every other must have its job hash and shard count, no index may
/// come twice and none may be missing. Errors are one line naming the file and what was
/// expected.
pub fn collect(paths: &[PathBuf]) -> anyhow::Result<Shards> {
    let mut by_index: BTreeMap<usize, (PathBuf, ShardFile)> = BTreeMap::new();
    let mut first: Option<(PathBuf, String, Identity, usize)> = None;
    for path in paths {
        let file = ShardFile::read(path)?;
        let p = path.display();
        match &first {
            None => first = Some((path.clone(), file.job.clone(), file.identity.clone(), file.shard.count)),
            Some((first_path, job, identity, count)) => {
                if &file.job != job {
                    anyhow::bail!(
                        "{p}: a shard of another job ({}: {}); expected job {} ({}) like {}",
                        file.job,
                        file.identity.difference(identity),
                        job,
                        identity.describe(),
                        first_path.display()
                    );
                }
                if file.shard.count != *count {
                    anyhow::bail!(
                        "{p}: shard {} of a {}-way split; expected one of {count} shards like {}",
                        file.shard,
                        file.shard.count,
                        first_path.display()
                    );
                }
            }
        }
        if let Some((other, _)) = by_index.get(&file.shard.index) {
            anyhow::bail!(
                "{p}: a duplicate of shard {} (also in {}); expected each shard once",
                file.shard,
                other.display()
            );
        }
        by_index.insert(file.shard.index, (path.clone(), file));
    }
    let Some((first_path, job, identity, count)) = first else {
        anyhow::bail!("merge: expected shard files or folders holding them");
    };
    let folder = first_path.parent().unwrap_or(Path::new(""));
    for index in 1..=count {
        if !by_index.contains_key(&index) {
            let shard = Shard { index, count };
            anyhow::bail!(
                "{}: missing: shard {shard} of job {job} ({}) was not given; expected it next to {}",
                folder.join(shard.file_name(&identity.command)).display(),
                identity.describe(),
                first_path.display()
            );
        }
    }
    Ok(Shards {
        files: by_index.into_values().collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_parses_one_based_and_refuses_the_rest() {
        assert_eq!(Shard::parse("2/3"), Ok(Shard { index: 2, count: 3 }));
        assert_eq!(Shard::parse("1/1"), Ok(Shard { index: 1, count: 1 }));
        for bad in ["0/3", "4/3", "x", "1", "1/0", "0/0", "-1/3", "1/3/4", "a/3", "", "2/"] {
            let e = Shard::parse(bad).expect_err(bad);
            assert!(e.starts_with("--shard: expected I/N"), "{e}");
            assert!(e.contains(&format!("{bad:?}")), "{e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }

    #[test]
    fn shards_partition_the_items_round_robin() {
        for count in 1..6 {
            for items in 0..20 {
                let mut seen = vec![0; items];
                for index in 1..=count {
                    let s = Shard { index, count };
                    for (i, n) in seen.iter_mut().enumerate() {
                        if s.holds(i) {
                            *n += 1;
                        }
                    }
                    // Balanced: shares differ by at most one item.
                    assert!(s.share(items) == items / count || s.share(items) == items / count + 1);
                    assert_eq!(s.items(items).count(), s.share(items));
                    assert!(s.items(items).all(|i| s.holds(i)));
                }
                assert!(seen.iter().all(|&n| n == 1), "{count} {items}");
            }
        }
        assert_eq!(
            Shard { index: 2, count: 3 }.file_name("sweep"),
            "sweep.shard-2-of-3.json"
        );
    }

    #[test]
    fn fnv1a64_is_the_published_function() {
        // Test vectors of the FNV reference (draft-eastlake-fnv).
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[derive(Serialize)]
    struct Inner {
        x: f64,
        empty: Vec<u8>,
        nothing: Option<f64>,
        map: BTreeMap<String, f64>,
    }

    #[derive(Serialize)]
    struct Whole {
        name: String,
        items: Vec<Inner>,
        none: Vec<Inner>,
        nested: Vec<Vec<u8>>,
    }

    #[test]
    fn pretty_pieces_assemble_to_serde_json_pretty() {
        let inner = |x: f64| Inner {
            x,
            empty: vec![],
            nothing: None,
            map: [("a\nb".to_string(), 1.5), ("c".to_string(), f64::NAN)]
                .into_iter()
                .collect(),
        };
        let whole = Whole {
            name: "a \"quoted\"\nname".into(),
            items: vec![inner(1.0), inner(f64::INFINITY), inner(-0.0)],
            none: vec![],
            nested: vec![vec![1, 2], vec![]],
        };
        let expected = serde_json::to_string_pretty(&whole).expect("json");
        let items: Vec<String> = whole.items.iter().map(|i| pretty::value(i).expect("json")).collect();
        let nested: Vec<String> = whole.nested.iter().map(|i| pretty::value(i).expect("json")).collect();
        let assembled = pretty::object(&[
            ("name", pretty::value(&whole.name).expect("json")),
            ("items", pretty::array(&items)),
            ("none", pretty::array::<String>(&[])),
            ("nested", pretty::array(&nested)),
        ])
        .expect("json");
        assert_eq!(assembled, expected);
        assert_eq!(pretty::object::<&str, &str>(&[]).expect("json"), "{}");
    }

    #[derive(Serialize, Default)]
    struct Row<'a> {
        a: f64,
        b: Option<f64>,
        c: &'a str,
        d: bool,
    }

    #[test]
    fn csv_pieces_assemble_to_the_csv_writer() {
        let rows = [
            Row {
                a: 1.5,
                b: None,
                c: "x, \"y\"",
                d: true,
            },
            Row {
                a: f64::NAN,
                b: Some(f64::NEG_INFINITY),
                c: "line\nbreak",
                d: false,
            },
        ];
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in &rows {
            w.serialize(r).expect("csv");
        }
        let expected = String::from_utf8(w.into_inner().expect("csv")).expect("utf-8");
        let header = csv_header::<Row>().expect("header");
        assert_eq!(header, "a,b,c,d\n");
        let records: Vec<String> = rows.iter().map(|r| csv_record(r).expect("csv")).collect();
        assert_eq!(csv_text(&header, &records), expected);
        assert_eq!(csv_text::<&str>(&header, []), "");
    }

    #[test]
    fn identities_say_what_differs() {
        let config = |path: &str, hash: &str| ConfigIdentity {
            path: path.into(),
            fnv1a64: hash.into(),
        };
        let a = Identity::new("sweep", vec![config("a.toml", "1")], "{head}", 8);
        assert_eq!(a.job().expect("job"), a.clone().job().expect("job"));
        let differs = |b: &Identity| {
            assert_ne!(a.job().expect("job"), b.job().expect("job"));
            b.difference(&a)
        };
        let b = Identity::new("montecarlo", vec![config("a.toml", "1")], "{head}", 8);
        assert_eq!(differs(&b), "it is a montecarlo job, not a sweep job");
        let b = Identity::new("sweep", vec![config("b.toml", "1")], "{head}", 8);
        assert_eq!(differs(&b), "its configs are b.toml, not a.toml");
        let b = Identity::new("sweep", vec![config("a.toml", "2")], "{head}", 8);
        assert_eq!(differs(&b), "its a.toml has other content");
        let b = Identity::new("sweep", vec![config("a.toml", "1")], "{head}", 9);
        assert_eq!(differs(&b), "it has 9 work items, not 8");
        let b = Identity::new("sweep", vec![config("a.toml", "1")], "{other}", 8);
        assert_eq!(differs(&b), "its grid, draw or options differ");
    }

    #[test]
    fn shard_file_names_are_recognized() {
        assert!(is_shard_file_name("sweep.shard-2-of-3.json"));
        assert!(is_shard_file_name("montecarlo.shard-10-of-12.json"));
        for name in [
            "sweep.json",
            "sweep.shard-2-of-3.csv",
            "sweep.shard-x-of-3.json",
            ".shard-1-of-2.json",
        ] {
            assert!(!is_shard_file_name(name), "{name}");
        }
    }
}
