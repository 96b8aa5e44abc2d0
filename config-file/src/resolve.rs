//! `extends`: a config file made of base files plus its own overrides (docs/configs.md).
//!
//! A file may start with `extends = ["a.toml", "b.toml"]`, paths relative to the file that
//! names them. Its document is then, in this order: `a.toml` resolved (its own bases first),
//! `b.toml` resolved, then the file's own keys, each merged over what came before:
//!
//! - tables merge key by key, recursively;
//! - a table whose `kind` differs from the `kind` of the table it lands on replaces that
//!   table instead of merging into it (a `[controller]` of another kind is another
//!   controller, not a patch of the old one); the top level of a file is never replaced;
//! - everything else replaces: values, arrays (`[[faults]]` included), a table over a value
//!   and a value over a table;
//! - a string under a key ending in `_file` written in a base is a path relative to that base;
//!   it is rewritten relative to the file being loaded, so that readers, which resolve such
//!   paths against the loaded file's folder, find the same file.
//!
//! Every value remembers the file and line it came from, so that an error names the base
//! file that wrote a bad value.

use crate::{ConfigFileError, line_of};
use serde::de::DeserializeOwned;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Component, Path, PathBuf};

/// The top-level key that names a file's bases.
pub const EXTENDS: &str = "extends";

/// Most bases in one chain (`a` extends `b` extends `c` ...).
const MAX_DEPTH: usize = 16;

/// One step of a path into a document.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum Seg {
    Key(String),
    Index(usize),
}

/// A value of the merged document and the source that wrote it: tables stay open for
/// merging, everything else (arrays included) is one piece from one source.
#[derive(Debug, Clone)]
enum Node {
    Table(BTreeMap<String, Node>),
    Value(toml::Value, usize),
}

/// A file that took part in a resolution.
#[derive(Debug)]
struct Source {
    /// As shown in errors: the loaded file as given, a base as its folder-relative path
    /// joined to the file that names it.
    display: String,
    /// The line of every key and array element, by path.
    lines: HashMap<Vec<Seg>, usize>,
}

impl Source {
    /// The line of `path`, or of its longest prefix this file writes.
    fn line(&self, path: &[Seg]) -> Option<usize> {
        (1..=path.len()).rev().find_map(|n| self.lines.get(&path[..n]).copied())
    }
}

/// A config file with its `extends` resolved: the merged document and where each of its
/// values came from.
#[derive(Debug)]
pub struct Resolved {
    file: String,
    /// The file's own text when it has no `extends`: it is then deserialized straight from
    /// the text, with the parser's own spans.
    plain: Option<String>,
    root: BTreeMap<String, Node>,
    /// `[0]` is the loaded file, then its bases in the order they were read.
    sources: Vec<Source>,
}

/// Resolves the file at `path` ([`resolve_str`] of its text).
pub fn resolve(path: &Path) -> Result<Resolved, ConfigFileError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| ConfigFileError::new(file.as_str(), "(file)", format!("cannot read: {e}")))?;
    resolve_at(&text, &file, path)
}

/// Resolves config text: `file` names it in errors and is the path its `extends` entries are
/// relative to (its folder).
pub fn resolve_str(text: &str, file: &str) -> Result<Resolved, ConfigFileError> {
    resolve_at(text, file, Path::new(file))
}

fn resolve_at(text: &str, file: &str, path: &Path) -> Result<Resolved, ConfigFileError> {
    let table = parse_table(text, file)?;
    let plain = !table.contains_key(EXTENDS);
    let lines = if plain { HashMap::new() } else { lines_of(text) };
    let mut ctx = Ctx {
        sources: Vec::new(),
        stack: vec![(identity(path), file.to_string())],
    };
    let root = ctx.layer(table, lines, file, path, Path::new(""))?;
    Ok(Resolved {
        file: file.to_string(),
        plain: plain.then(|| text.to_string()),
        root,
        sources: ctx.sources,
    })
}

impl Resolved {
    /// The loaded file, as given.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The files the document was merged from: the loaded file first, then every base in
    /// the order it was read.
    pub fn files(&self) -> impl Iterator<Item = &str> {
        self.sources.iter().map(|s| s.display.as_str())
    }

    /// The merged document, without `extends`.
    pub fn table(&self) -> toml::Table {
        to_table(&self.root)
    }

    /// The values of every `*_file` key of the merged document (at any depth, arrays of
    /// tables included), in key order: the files the config names besides itself (QRC rule
    /// bases), relative paths relative to the loaded file's folder.
    pub fn file_refs(&self) -> Vec<String> {
        let mut out = Vec::new();
        collect_file_refs(&toml::Value::Table(self.table()), &mut out);
        out
    }

    /// The merged document as TOML text, keys sorted, comments dropped: the same values give
    /// the same text however they were split into files. This is the text a run folder keeps
    /// and a recording holds.
    pub fn text(&self) -> Result<String, ConfigFileError> {
        toml::to_string(&self.table())
            .map_err(|e| ConfigFileError::new(self.file.as_str(), "(top level)", e.to_string()))
    }

    /// The merged document as a `T`. Unknown fields are refused where `T`'s types deny them;
    /// sections `T` does not declare are ignored. An error names the loaded file, the field,
    /// and the line of the file that wrote the field: `(line N)` when it is the loaded file,
    /// `(in <base> line N)` when it is a base.
    pub fn deserialize<T: DeserializeOwned>(&self) -> Result<T, ConfigFileError> {
        if let Some(text) = &self.plain {
            return crate::deserialize_text(text, &self.file);
        }
        serde_path_to_error::deserialize(toml::Value::Table(self.table())).map_err(|e| {
            let path = e.path().to_string();
            let segs = segs_of_path(e.path());
            let field = if segs.is_empty() {
                "(top level)".to_string()
            } else {
                path
            };
            let at = self.origin(&segs, true);
            ConfigFileError::new(self.file.as_str(), format!("{field}{at}"), e.into_inner().message())
        })
    }

    /// An error at `field` (dotted, `a.b[2].c`) found after loading, e.g. by validation:
    /// names the loaded file, and the base and line that wrote the field when a base did.
    pub fn error(&self, field: &str, message: impl AsRef<str>) -> ConfigFileError {
        if self.plain.is_some() {
            return ConfigFileError::new(self.file.as_str(), field, message);
        }
        let at = self.origin(&segs_of_field(field), false);
        ConfigFileError::new(self.file.as_str(), format!("{field}{at}"), message)
    }

    /// ` (line N)`, ` (in <base> line N)`, ` (in <a> line N, <b> line M)` or nothing: who
    /// wrote `path`. `line_for_own`: give the line also when only the loaded file wrote it.
    /// Nothing for the whole document: every file wrote it.
    fn origin(&self, path: &[Seg], line_for_own: bool) -> String {
        if path.is_empty() {
            return String::new();
        }
        let mut writers = BTreeSet::new();
        let mut table = &self.root;
        let mut leaf = None;
        for seg in path {
            let Seg::Key(k) = seg else { break };
            match table.get(k) {
                Some(Node::Table(t)) => table = t,
                Some(Node::Value(_, src)) => {
                    leaf = Some(*src);
                    break;
                }
                None => break,
            }
        }
        match leaf {
            Some(src) => {
                writers.insert(src);
            }
            None => collect_sources(table, &mut writers),
        }
        let own_only = writers.iter().all(|&s| s == 0);
        if own_only {
            return match self.sources[0].line(path) {
                Some(l) if line_for_own => format!(" (line {l})"),
                _ => String::new(),
            };
        }
        let at: Vec<String> = writers
            .iter()
            .map(|&s| {
                let src = &self.sources[s];
                match src.line(path) {
                    Some(l) => format!("{} line {l}", src.display),
                    None => src.display.clone(),
                }
            })
            .collect();
        format!(" (in {})", at.join(", "))
    }
}

/// The resolution in progress: the sources read so far and the chain of files being
/// resolved (for cycles).
struct Ctx {
    sources: Vec<Source>,
    /// (identity, display) of each file from the loaded one down to the one being read.
    stack: Vec<(PathBuf, String)>,
}

impl Ctx {
    /// The document of one file with its bases merged under it, in the loaded file's frame.
    /// `dir_from_top`: this file's folder relative to the loaded file's folder.
    fn layer(
        &mut self,
        mut table: toml::Table,
        lines: HashMap<Vec<Seg>, usize>,
        display: &str,
        path: &Path,
        dir_from_top: &Path,
    ) -> Result<BTreeMap<String, Node>, ConfigFileError> {
        let src = self.sources.len();
        self.sources.push(Source {
            display: display.to_string(),
            lines,
        });
        let entries = match table.remove(EXTENDS) {
            None => Vec::new(),
            Some(v) => extends_entries(v, &self.sources[src], display)?,
        };
        let mut merged = BTreeMap::new();
        for (i, entry) in entries.iter().enumerate() {
            let at = match self.sources[src].line(&[Seg::Key(EXTENDS.into()), Seg::Index(i)]) {
                Some(l) => format!("{EXTENDS}[{i}] (line {l})"),
                None => format!("{EXTENDS}[{i}]"),
            };
            let base = self
                .base(entry, display, path, dir_from_top)
                .map_err(|m| ConfigFileError::new(display, at, m))?;
            merge(&mut merged, base);
        }
        let mut own = toml::Value::Table(table);
        if src != 0 {
            rebase_files(&mut own, dir_from_top);
        }
        if let Node::Table(own) = node(own, src) {
            merge(&mut merged, own);
        }
        Ok(merged)
    }

    /// The resolved document of the base `entry` named by the file `display` at `path`, or
    /// what is wrong with it (the message of an `extends[i]` error).
    fn base(
        &mut self,
        entry: &str,
        display: &str,
        path: &Path,
        dir_from_top: &Path,
    ) -> Result<BTreeMap<String, Node>, String> {
        let rel = Path::new(entry);
        let base_path = path.parent().unwrap_or(Path::new("")).join(rel);
        let base_display = normalize(&Path::new(display).parent().unwrap_or(Path::new("")).join(rel))
            .display()
            .to_string();
        let id = identity(&base_path);
        if let Some(first) = self.stack.iter().position(|(p, _)| *p == id) {
            let chain: Vec<&str> = self.stack[first..].iter().map(|(_, d)| d.as_str()).collect();
            return Err(format!("a cycle: {} -> {base_display}", chain.join(" -> ")));
        }
        if self.stack.len() > MAX_DEPTH {
            return Err(format!("{base_display}: bases nested more than {MAX_DEPTH} deep"));
        }
        let text = std::fs::read_to_string(&base_path).map_err(|e| format!("cannot read {base_display}: {e}"))?;
        let table = parse_table(&text, &base_display).map_err(|e| e.to_string())?;
        let dir = normalize(&dir_from_top.join(rel.parent().unwrap_or(Path::new(""))));
        self.stack.push((id, base_display.clone()));
        let layer = self.layer(table, lines_of(&text), &base_display, &base_path, &dir);
        self.stack.pop();
        layer.map_err(|e| e.to_string())
    }
}

/// The entries of an `extends` value: an array of file names.
fn extends_entries(v: toml::Value, src: &Source, display: &str) -> Result<Vec<String>, ConfigFileError> {
    let at = |path: &[Seg], field: String| match src.line(path) {
        Some(l) => format!("{field} (line {l})"),
        None => field,
    };
    let key = Seg::Key(EXTENDS.into());
    let toml::Value::Array(items) = v else {
        return Err(ConfigFileError::new(
            display,
            at(std::slice::from_ref(&key), EXTENDS.into()),
            format!("expected an array of file names, got a {}", v.type_str()),
        ));
    };
    items
        .into_iter()
        .enumerate()
        .map(|(i, item)| match item {
            toml::Value::String(s) => Ok(s),
            other => Err(ConfigFileError::new(
                display,
                at(&[key.clone(), Seg::Index(i)], format!("{EXTENDS}[{i}]")),
                format!("expected a file name (a string), got a {}", other.type_str()),
            )),
        })
        .collect()
}

/// Merges `over` into `base` (the rules of the module documentation).
fn merge(base: &mut BTreeMap<String, Node>, over: BTreeMap<String, Node>) {
    for (key, o) in over {
        match (base.get_mut(&key), o) {
            (Some(Node::Table(b)), Node::Table(o)) => {
                if kind_differs(b, &o) {
                    *b = o;
                } else {
                    merge(b, o);
                }
            }
            (Some(slot), o) => *slot = o,
            (None, o) => {
                base.insert(key, o);
            }
        }
    }
}

/// Both tables name a `kind`, and not the same one.
fn kind_differs(a: &BTreeMap<String, Node>, b: &BTreeMap<String, Node>) -> bool {
    match (a.get("kind"), b.get("kind")) {
        (Some(Node::Value(x, _)), Some(Node::Value(y, _))) => x != y,
        (Some(_), Some(_)) => true,
        _ => false,
    }
}

/// `v` as a node tree written by `src`.
fn node(v: toml::Value, src: usize) -> Node {
    match v {
        toml::Value::Table(t) => Node::Table(t.into_iter().map(|(k, v)| (k, node(v, src))).collect()),
        other => Node::Value(other, src),
    }
}

fn to_table(t: &BTreeMap<String, Node>) -> toml::Table {
    t.iter()
        .map(|(k, n)| {
            let v = match n {
                Node::Table(t) => toml::Value::Table(to_table(t)),
                Node::Value(v, _) => v.clone(),
            };
            (k.clone(), v)
        })
        .collect()
}

fn collect_sources(t: &BTreeMap<String, Node>, out: &mut BTreeSet<usize>) {
    for n in t.values() {
        match n {
            Node::Table(t) => collect_sources(t, out),
            Node::Value(_, s) => {
                out.insert(*s);
            }
        }
    }
}

fn collect_file_refs(v: &toml::Value, out: &mut Vec<String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                match x {
                    toml::Value::String(s) if k.ends_with("_file") => out.push(s.clone()),
                    _ => collect_file_refs(x, out),
                }
            }
        }
        toml::Value::Array(a) => a.iter().for_each(|x| collect_file_refs(x, out)),
        _ => {}
    }
}

/// Rewrites every relative path under a `*_file` key (at any depth, arrays of tables
/// included) to be relative to the loaded file's folder instead of the base's.
pub(crate) fn rebase_files(v: &mut toml::Value, dir_from_top: &Path) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t.iter_mut() {
                match x {
                    toml::Value::String(s) if k.ends_with("_file") && !Path::new(s.as_str()).is_absolute() => {
                        *s = normalize(&dir_from_top.join(s.as_str())).display().to_string();
                    }
                    _ => rebase_files(x, dir_from_top),
                }
            }
        }
        toml::Value::Array(a) => a.iter_mut().for_each(|x| rebase_files(x, dir_from_top)),
        _ => {}
    }
}

/// `p` with `.` dropped and `dir/..` folded, lexically (a symlinked folder followed by `..`
/// is not looked up); `.` for an empty result.
pub(crate) fn normalize(p: &Path) -> PathBuf {
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.last() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                Some(Component::RootDir | Component::Prefix(_)) => {}
                _ => out.push(c),
            },
            c => out.push(c),
        }
    }
    if out.is_empty() {
        PathBuf::from(".")
    } else {
        out.iter().collect()
    }
}

/// What makes two paths the same file for cycle detection: the canonical path, or the
/// lexically normalized absolute path of a file that does not exist.
fn identity(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| {
        let abs = std::env::current_dir()
            .map(|d| d.join(path))
            .unwrap_or_else(|_| path.to_path_buf());
        normalize(&abs)
    })
}

/// Parses TOML text as a table; a syntax error is `<file>: line N: <message>`.
fn parse_table(text: &str, file: &str) -> Result<toml::Table, ConfigFileError> {
    toml::from_str(text).map_err(|e: toml::de::Error| crate::syntax_error(text, file, e.span(), e.message()))
}

/// The line of every key and array element of a TOML text that parses.
fn lines_of(text: &str) -> HashMap<Vec<Seg>, usize> {
    let mut out = HashMap::new();
    if let Ok(doc) = toml::de::DeTable::parse(text) {
        walk_table(text, doc.get_ref(), &mut Vec::new(), &mut out);
    }
    out
}

fn walk_table(text: &str, t: &toml::de::DeTable<'_>, path: &mut Vec<Seg>, out: &mut HashMap<Vec<Seg>, usize>) {
    for (k, v) in t.iter() {
        path.push(Seg::Key(k.get_ref().to_string()));
        out.insert(path.clone(), line_of(text, k.span().start));
        walk_value(text, v.get_ref(), path, out);
        path.pop();
    }
}

fn walk_value(text: &str, v: &toml::de::DeValue<'_>, path: &mut Vec<Seg>, out: &mut HashMap<Vec<Seg>, usize>) {
    match v {
        toml::de::DeValue::Table(t) => walk_table(text, t, path, out),
        toml::de::DeValue::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                out.insert(path.clone(), line_of(text, x.span().start));
                walk_value(text, x.get_ref(), path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn segs_of_path(p: &serde_path_to_error::Path) -> Vec<Seg> {
    use serde_path_to_error::Segment;
    p.iter()
        .map_while(|s| match s {
            Segment::Seq { index } => Some(Seg::Index(*index)),
            Segment::Map { key } | Segment::Enum { variant: key } => Some(Seg::Key(key.clone())),
            Segment::Unknown => None,
        })
        .collect()
}

/// `a.b[2].c` as a path; stops at anything it cannot read.
fn segs_of_field(field: &str) -> Vec<Seg> {
    let mut out = Vec::new();
    for part in field.split('.') {
        let (key, mut rest) = part.split_once('[').map_or((part, ""), |(k, r)| (k, r));
        if !key.is_empty() {
            out.push(Seg::Key(key.to_string()));
        }
        while let Some((index, after)) = rest.split_once(']') {
            match index.parse() {
                Ok(i) => out.push(Seg::Index(i)),
                Err(_) => return out,
            }
            rest = after.strip_prefix('[').unwrap_or(after);
        }
    }
    out
}
