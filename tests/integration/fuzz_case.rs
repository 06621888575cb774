//! Fuzzing the case parser and resolver (issue #7, "Hostile input"): `case::parse`, then
//! `case::resolve`, then the `check` report for the small cases that are accepted.
//!
//! `cargo fuzz` needs nightly, so the generator lives here: a seeded SplitMix64 stream mutates
//! the real case files in `cases/` (every `*.toml`, recursively; the study files are inputs
//! too, which the case schema rejects). A mutation works on the parsed TOML tree (drop, rename
//! and duplicate keys and tables, swap value types, extreme numbers, long strings, empty and
//! huge arrays, deep nesting, subtrees grafted from another case) or on the text (byte flips,
//! truncation, duplicated and deleted lines, deeply nested lines), and may add `--set`
//! overrides. Every input must
//!
//! * not panic (caught with `catch_unwind`; the input is reported),
//! * in the long run and `fuzz_one` only, finish in under [`SLOW`] (measured with `Instant`;
//!   an input slow once is timed again, since the machine may be shared). The default run
//!   asserts nothing about time, so its verdict does not depend on the machine's load; it
//!   reports the slowest input instead,
//! * not allocate absurdly: the process's peak virtual size (`VmPeak`, Linux) must not grow by
//!   more than [`MAX_PEAK_GROWTH`] during the input (the resolver refuses a huge case before
//!   anything per-particle is allocated),
//! * end accepted within its limits (time step, estimates), or rejected with a `CaseError`
//!   whose message names the file and the key (or the line, or the `--set` assignment).
//!
//! `fuzz_case_files` tries [`DEFAULT_INPUTS`] inputs. The long run is
//! `PIPESPH_FUZZ_INPUTS=200000 cargo test --test integration fuzz_case:: -- --ignored --nocapture`
//! (`PIPESPH_FUZZ_SECONDS` stops it early, `PIPESPH_FUZZ_SEED` changes the stream). Before
//! each input its text is written to `$CARGO_TARGET_TMPDIR/fuzz-current.toml`, so an abort
//! that no test can catch (stack overflow, failed allocation) leaves the culprit behind;
//! failing inputs go to `$CARGO_TARGET_TMPDIR/fuzz-failures/`, the slowest one to
//! `fuzz-slowest.toml`. `PIPESPH_FUZZ_FILE=FILE cargo test --test integration fuzz_case::fuzz_one
//! -- --ignored --nocapture` runs one such file. On a shared machine, run under
//! `ulimit -v 8000000`.
//!
//! `tests/fuzz_corpus/*.toml` are inputs worth keeping (each found a bug or covers a distinct
//! error). Header lines `#! set KEY=VALUE` are `--set` overrides; `#! expect accepted` or
//! `#! expect error TEXT` (TEXT in the message) state the outcome.

use crate::common;

use pipesph::case::{self, CaseError, ResolvedCase};
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use toml::{Table, Value};

/// Inputs of the default run (a few seconds in release).
const DEFAULT_INPUTS: usize = 2000;
/// Inputs of the long run without `PIPESPH_FUZZ_INPUTS`.
const LONG_INPUTS: usize = 200_000;
/// Longest time one input may take.
const SLOW: Duration = Duration::from_secs(2);
/// Largest growth of the peak virtual size during one input [bytes].
const MAX_PEAK_GROWTH: u64 = 1 << 30;
/// Accepted cases with at most this many lattice sites also get the `check` report (which
/// builds the particles).
const DESCRIBE_MAX_SITES: f64 = 5000.0;

// ---------------------------------------------------------------------------------------------
// The generator

/// SplitMix64 (Steele, Lea and Flood 2014): a tiny seeded stream, good enough for fuzzing.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        let mut r = Rng(seed);
        r.next();
        r
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (n > 0).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    /// Uniform in `lo..=hi`.
    fn between(&mut self, lo: usize, hi: usize) -> usize {
        lo + self.below(hi - lo + 1)
    }

    fn chance(&mut self, p: f64) -> bool {
        ((self.next() >> 11) as f64 / (1u64 << 53) as f64) < p
    }

    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// One step of a path into a TOML tree.
#[derive(Clone, Debug, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

type TreePath = Vec<Seg>;

fn paths(v: &Value, prefix: &mut TreePath, out: &mut Vec<TreePath>) {
    match v {
        Value::Table(t) => {
            for (k, child) in t {
                prefix.push(Seg::Key(k.clone()));
                out.push(prefix.clone());
                paths(child, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                prefix.push(Seg::Index(i));
                out.push(prefix.clone());
                paths(child, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

fn get_mut<'a>(v: &'a mut Value, path: &[Seg]) -> Option<&'a mut Value> {
    let mut cur = v;
    for seg in path {
        cur = match (cur, seg) {
            (Value::Table(t), Seg::Key(k)) => t.get_mut(k)?,
            (Value::Array(a), Seg::Index(i)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

fn get<'a>(v: &'a Value, path: &[Seg]) -> Option<&'a Value> {
    let mut cur = v;
    for seg in path {
        cur = match (cur, seg) {
            (Value::Table(t), Seg::Key(k)) => t.get(k)?,
            (Value::Array(a), Seg::Index(i)) => a.get(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// Removes the value at `path` (not the root).
fn remove(root: &mut Value, path: &[Seg]) -> Option<Value> {
    let (last, parent) = path.split_last()?;
    match (get_mut(root, parent)?, last) {
        (Value::Table(t), Seg::Key(k)) => t.remove(k),
        (Value::Array(a), Seg::Index(i)) if *i < a.len() => Some(a.remove(*i)),
        _ => None,
    }
}

/// Numbers that break naive arithmetic.
fn extreme_number(rng: &mut Rng) -> Value {
    const FLOATS: [f64; 22] = [
        0.0,
        -0.0,
        -1.0,
        1.0,
        0.5,
        2.0,
        1e300,
        -1e300,
        1e-300,
        -1e-300,
        5e-324,
        f64::MAX,
        f64::MIN,
        f64::MIN_POSITIVE,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e15,
        1e-15,
        4294967296.0,
        1e9,
        -1e-9,
    ];
    const INTS: [i64; 12] = [
        0,
        -1,
        1,
        2,
        3,
        4,
        255,
        256,
        4_294_967_295,
        4_294_967_296,
        i64::MAX,
        i64::MIN,
    ];
    if rng.chance(0.6) {
        Value::Float(*rng.pick(&FLOATS))
    } else {
        Value::Integer(*rng.pick(&INTS))
    }
}

/// Characters that are awkward in keys, messages and spans.
const AWKWARD: [&str; 16] = [
    "é", "𝔘", "🌊", "\u{feff}", "\u{0}", "\r", "\n", "\t", "\"", "'", "\\", "=", "[", "]", "#", ".",
];

fn long_string(rng: &mut Rng) -> String {
    let unit = rng
        .pick(&["a", "x.y", "é", "🌊", "  ", "\\n", "phase"])
        .to_string();
    let n = *rng.pick(&[0usize, 1, 100, 1000, 10_000, 10_000, 200_000]);
    let mut s = unit.repeat(n);
    if rng.chance(0.3) {
        let c: &&str = rng.pick(&AWKWARD);
        s.push_str(c);
    }
    s
}

fn random_value(rng: &mut Rng, dict: &Dictionary, depth: usize) -> Value {
    match rng.below(if depth > 3 { 5 } else { 8 }) {
        0 | 1 => extreme_number(rng),
        // Long strings only at the top: a thousand of them would make a gigabyte.
        2 => Value::String(if depth > 0 || rng.chance(0.5) {
            rng.pick(&dict.strings).clone()
        } else {
            long_string(rng)
        }),
        3 => Value::Boolean(rng.chance(0.5)),
        4 => rng.pick(&dict.samples).clone(),
        5 => {
            // One long array at the top at most: nested long arrays would multiply.
            let n = *rng.pick(&[0usize, 1, 2, 3, 4, if depth == 0 { 1000 } else { 5 }]);
            Value::Array((0..n).map(|_| random_value(rng, dict, depth + 1)).collect())
        }
        6 => {
            let mut t = Table::new();
            for _ in 0..rng.between(0, 3) {
                t.insert(
                    rng.pick(&dict.keys).clone(),
                    random_value(rng, dict, depth + 1),
                );
            }
            Value::Table(t)
        }
        _ => {
            let depth = rng.between(2, 60);
            deep(rng, depth)
        }
    }
}

/// Nested tables or arrays `depth` deep.
fn deep(rng: &mut Rng, depth: usize) -> Value {
    let mut v = extreme_number(rng);
    let tables = rng.chance(0.5);
    for _ in 0..depth {
        v = if tables {
            let mut t = Table::new();
            t.insert("kind".into(), v);
            Value::Table(t)
        } else {
            Value::Array(vec![v])
        };
    }
    v
}

/// What the seeds contain: key names, string values, every value, and every subtree by path.
struct Dictionary {
    keys: Vec<String>,
    strings: Vec<String>,
    samples: Vec<Value>,
    /// (path, subtree) of every table entry of every seed, for grafting.
    subtrees: Vec<(TreePath, Value)>,
    /// Dotted override paths seen in the seeds (`time.end_s`, `phase.0.name`).
    dotted: Vec<String>,
}

impl Dictionary {
    fn new(seeds: &[Seed]) -> Self {
        let mut keys = Vec::new();
        // Words the seeds lack: the other region shape and its axes, and files that are not
        // profile tables.
        let mut strings: Vec<String> = [
            "",
            " ",
            "cylinder",
            "x",
            "y",
            "z",
            "/dev/zero",
            "/dev/stdin",
            ".",
            "/",
            "no-such-file.csv",
        ]
        .map(String::from)
        .to_vec();
        let mut samples = Vec::new();
        let mut subtrees = Vec::new();
        let mut dotted = Vec::new();
        for s in seeds {
            let Some(root) = &s.tree else { continue };
            let mut all = Vec::new();
            paths(root, &mut Vec::new(), &mut all);
            for p in all {
                let Some(v) = get(root, &p) else { continue };
                if let Some(Seg::Key(k)) = p.last() {
                    keys.push(k.clone());
                }
                if let Value::String(text) = v {
                    strings.push(text.clone());
                }
                samples.push(v.clone());
                subtrees.push((p.clone(), v.clone()));
                dotted.push(
                    p.iter()
                        .map(|s| match s {
                            Seg::Key(k) => k.clone(),
                            Seg::Index(i) => i.to_string(),
                        })
                        .collect::<Vec<_>>()
                        .join("."),
                );
            }
        }
        for list in [&mut keys, &mut strings, &mut dotted] {
            list.sort();
            list.dedup();
        }
        keys.extend(["", "kind", "shape", "x", "Phase", "time ", "limits"].map(String::from));
        Dictionary {
            keys,
            strings,
            samples,
            subtrees,
            dotted,
        }
    }
}

/// A real case file.
struct Seed {
    path: PathBuf,
    text: String,
    tree: Option<Value>,
}

fn seeds() -> Vec<Seed> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(&common::repo().join("cases"), &mut files);
    files.sort();
    assert!(files.len() > 10, "too few case files in cases/: {files:?}");
    files
        .into_iter()
        .map(|path| {
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
            let tree = text.parse::<Table>().ok().map(Value::Table);
            Seed { path, text, tree }
        })
        .collect()
}

/// One fuzz input: a case text read as if from `path`, and `--set` overrides.
#[derive(Clone, Debug)]
struct Input {
    path: PathBuf,
    text: String,
    overrides: Vec<String>,
    /// What was done to the seed.
    recipe: Vec<&'static str>,
}

impl Input {
    /// The input as a corpus file: overrides as `#! set` lines, then the text.
    fn corpus_text(&self) -> String {
        let mut s = format!(
            "#! seed {}\n#! recipe {}\n",
            self.path.display(),
            self.recipe.join(", ")
        );
        for o in &self.overrides {
            s.push_str(&format!("#! set {}\n", o.replace('\n', "\\n")));
        }
        s.push_str(&self.text);
        s
    }
}

fn mutate_tree(rng: &mut Rng, root: &mut Value, dict: &Dictionary, recipe: &mut Vec<&'static str>) {
    let mut all = Vec::new();
    paths(root, &mut Vec::new(), &mut all);
    if all.is_empty() {
        return;
    }
    let target = rng.pick(&all).clone();
    match rng.below(12) {
        0 => {
            recipe.push("drop key");
            remove(root, &target);
        }
        1 => {
            recipe.push("rename key");
            if let Some(v) = remove(root, &target) {
                let parent = &target[..target.len() - 1];
                if let Some(Value::Table(t)) = get_mut(root, parent) {
                    let name = if rng.chance(0.7) {
                        rng.pick(&dict.keys).clone()
                    } else {
                        format!("{}{}", rng.pick(&dict.keys), *rng.pick(&AWKWARD))
                    };
                    t.insert(name, v);
                }
            }
        }
        2 => {
            recipe.push("duplicate");
            let Some(v) = get(root, &target).cloned() else {
                return;
            };
            let parent = &target[..target.len() - 1];
            match get_mut(root, parent) {
                Some(Value::Array(a)) => {
                    for _ in 0..*rng.pick(&[1usize, 1, 2, 8]) {
                        a.push(v.clone());
                    }
                }
                Some(Value::Table(t)) => {
                    let name = format!("{}_copy", rng.pick(&dict.keys));
                    t.insert(name, v);
                }
                _ => {}
            }
        }
        3 => {
            recipe.push("swap type");
            if let Some(slot) = get_mut(root, &target) {
                let old = slot.type_str();
                let mut v = random_value(rng, dict, 0);
                for _ in 0..4 {
                    if v.type_str() != old {
                        break;
                    }
                    v = random_value(rng, dict, 0);
                }
                *slot = v;
            }
        }
        4 | 5 => extreme_number_somewhere(rng, root, &all, &target, recipe),
        6 => {
            recipe.push("long string");
            if let Some(slot) = get_mut(root, &target) {
                *slot = Value::String(long_string(rng));
            }
        }
        7 => resize_array(rng, root, &target, recipe),
        8 => {
            recipe.push("deep nesting");
            if let Some(slot) = get_mut(root, &target) {
                let depth = *rng.pick(&[3usize, 30, 100, 1000]);
                *slot = deep(rng, depth);
            }
        }
        9 => {
            recipe.push("graft");
            // A subtree of another case at its own path (or anywhere): new combinations of
            // sections (an open boundary in 3D, coupling with two phases, ...).
            let (p, v) = rng.pick(&dict.subtrees).clone();
            let at = if rng.chance(0.7) { p } else { target.clone() };
            let (parent, last) = at.split_at(at.len() - 1);
            if let (Some(Value::Table(t)), Seg::Key(k)) = (get_mut(root, parent), &last[0]) {
                t.insert(k.clone(), v);
            } else if let Some(slot) = get_mut(root, &at) {
                *slot = v;
            }
        }
        10 => {
            recipe.push("swap values");
            let other = rng.pick(&all).clone();
            let (Some(a), Some(b)) = (get(root, &target).cloned(), get(root, &other).cloned())
            else {
                return;
            };
            if let Some(slot) = get_mut(root, &target) {
                *slot = b;
            }
            if let Some(slot) = get_mut(root, &other) {
                *slot = a;
            }
        }
        _ => insert_key(rng, root, dict, &all, recipe),
    }
}

/// A number of the tree (or `target`, when it holds none) set to an extreme value.
fn extreme_number_somewhere(
    rng: &mut Rng,
    root: &mut Value,
    all: &[TreePath],
    target: &TreePath,
    recipe: &mut Vec<&'static str>,
) {
    recipe.push("extreme number");
    // Prefer numbers: they drive every estimate.
    let numeric: Vec<&TreePath> = all
        .iter()
        .filter(|p| {
            matches!(
                get(root, p),
                Some(Value::Float(_)) | Some(Value::Integer(_))
            )
        })
        .collect();
    let p = if numeric.is_empty() {
        target.clone()
    } else {
        (*rng.pick(&numeric)).clone()
    };
    if let Some(slot) = get_mut(root, &p) {
        *slot = extreme_number(rng);
    }
}

/// The value at `target` replaced by an array of it (or of its first element): empty, short
/// or huge.
fn resize_array(
    rng: &mut Rng,
    root: &mut Value,
    target: &TreePath,
    recipe: &mut Vec<&'static str>,
) {
    recipe.push("empty or huge array");
    if let Some(slot) = get_mut(root, target) {
        let item = match &*slot {
            Value::Array(a) if !a.is_empty() => a[0].clone(),
            other => other.clone(),
        };
        // Huge arrays of small scalars only: tables, arrays and long strings would grow
        // the input by gigabytes.
        let small = match &item {
            Value::Table(_) | Value::Array(_) => false,
            Value::String(text) => text.len() <= 64,
            _ => true,
        };
        let huge = if small { 10_000 } else { 20 };
        let n = *rng.pick(&[0usize, 0, 1, 7, huge]);
        *slot = Value::Array(vec![item; n]);
    }
}

/// A dictionary key with a random value inserted into the root or one of its tables.
fn insert_key(
    rng: &mut Rng,
    root: &mut Value,
    dict: &Dictionary,
    all: &[TreePath],
    recipe: &mut Vec<&'static str>,
) {
    recipe.push("insert key");
    let tables: Vec<&TreePath> = all
        .iter()
        .filter(|p| matches!(get(root, p), Some(Value::Table(_))))
        .collect();
    let v = random_value(rng, dict, 0);
    let key = rng.pick(&dict.keys).clone();
    let parent = if tables.is_empty() || rng.chance(0.2) {
        Some(root)
    } else {
        let p = (*rng.pick(&tables)).clone();
        get_mut(root, &p)
    };
    if let Some(Value::Table(t)) = parent {
        t.insert(key, v);
    }
}

fn char_floor(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn mutate_text(rng: &mut Rng, text: &mut String, recipe: &mut Vec<&'static str>) {
    match rng.below(7) {
        0 => {
            recipe.push("byte flips");
            let mut bytes = std::mem::take(text).into_bytes();
            if !bytes.is_empty() {
                for _ in 0..rng.between(1, 8) {
                    let i = rng.below(bytes.len());
                    bytes[i] = if rng.chance(0.5) {
                        *rng.pick(b"[]{}=\"'.,\n#\\ 0-+eE_:\x00\xff")
                    } else {
                        rng.next() as u8
                    };
                }
            }
            *text = String::from_utf8_lossy(&bytes).into_owned();
        }
        1 => {
            recipe.push("truncate");
            let at = char_floor(text, rng.below(text.len() + 1));
            text.truncate(at);
        }
        2 | 3 => {
            let mut lines: Vec<String> = text.lines().map(String::from).collect();
            if lines.is_empty() {
                return;
            }
            let i = rng.below(lines.len());
            if rng.chance(0.5) {
                recipe.push("duplicate line");
                let l = lines[i].clone();
                let j = rng.below(lines.len() + 1);
                lines.insert(j, l);
            } else {
                recipe.push("delete line");
                lines.remove(i);
            }
            *text = lines.join("\n");
        }
        4 => {
            recipe.push("deep line");
            let n = *rng.pick(&[50usize, 200, 5000, 100_000]);
            let line = match rng.below(4) {
                0 => format!("deep = {}1{}", "[".repeat(n), "]".repeat(n)),
                1 => format!("deep = {}1{}", "{ a = ".repeat(n), " }".repeat(n)),
                2 => format!("[{}]", vec!["a"; n].join(".")),
                _ => format!("{} = 1", vec!["a"; n].join(".")),
            };
            let at = if rng.chance(0.5) { 0 } else { text.len() };
            text.insert_str(at, &format!("\n{line}\n"));
        }
        5 => {
            recipe.push("awkward characters");
            for _ in 0..rng.between(1, 4) {
                let at = char_floor(text, rng.below(text.len() + 1));
                let c: &&str = rng.pick(&AWKWARD);
                text.insert_str(at, c);
            }
        }
        _ => {
            recipe.push("long line");
            let at = char_floor(text, rng.below(text.len() + 1));
            let filler = "x".repeat(*rng.pick(&[1000usize, 1000, 100_000, 1_000_000]));
            text.insert_str(at, &filler);
        }
    }
}

fn random_override(rng: &mut Rng, dict: &Dictionary) -> String {
    let path = match rng.below(6) {
        0 => vec!["a"; *rng.pick(&[2usize, 100, 10_000])].join("."),
        1 => format!(
            "phase.{}.name",
            rng.pick(&["18446744073709551616", "4294967296", "-1", "1", "x", ""])
        ),
        2 => rng
            .pick(&["", " ", ".", "..", "=", "time..end_s"])
            .to_string(),
        _ => rng.pick(&dict.dotted).clone(),
    };
    let value = match rng.below(5) {
        0 => "".to_string(),
        1 => rng
            .pick(&[
                "nan", "inf", "-inf", "1e300", "-0.0", "0", "{", "[1,", "\"", "true",
            ])
            .to_string(),
        2 => format!("{}1{}", "[".repeat(200), "]".repeat(200)),
        3 => long_string(rng),
        _ => toml_value_text(&extreme_number(rng)),
    };
    if rng.chance(0.05) {
        path // no `=` at all
    } else {
        format!("{path}={value}")
    }
}

fn toml_value_text(v: &Value) -> String {
    let mut t = Table::new();
    t.insert("v".into(), v.clone());
    toml::to_string(&t)
        .ok()
        .and_then(|s| s.strip_prefix("v = ").map(|r| r.trim().to_string()))
        .unwrap_or_else(|| "0".into())
}

/// Largest input text [bytes]; the mutations stop growing a tree past about this size.
const MAX_TEXT_BYTES: usize = 4 << 20;

/// About the size of a tree as TOML text [bytes].
fn size(v: &Value) -> usize {
    match v {
        Value::Table(t) => t.iter().map(|(k, v)| k.len() + 4 + size(v)).sum(),
        Value::Array(a) => a.iter().map(|v| 2 + size(v)).sum(),
        Value::String(s) => s.len() + 2,
        _ => 8,
    }
}

/// Numbers scaled by powers of ten, negated or nudged: the schema still accepts them, so they
/// reach the resolver's estimates and checks.
fn scale_numbers(rng: &mut Rng, root: &mut Value, recipe: &mut Vec<&'static str>) {
    let mut all = Vec::new();
    paths(root, &mut Vec::new(), &mut all);
    let numeric: Vec<TreePath> = all
        .into_iter()
        .filter(|p| {
            matches!(
                get(root, p),
                Some(Value::Float(_)) | Some(Value::Integer(_))
            )
        })
        .collect();
    if numeric.is_empty() {
        return;
    }
    recipe.push("scale numbers");
    for _ in 0..rng.between(1, 3) {
        let p = rng.pick(&numeric).clone();
        let Some(slot) = get_mut(root, &p) else {
            continue;
        };
        *slot = match *slot {
            Value::Float(x) => Value::Float(match rng.below(5) {
                0 => -x,
                1 => x * (1.0 + 1e-12),
                2 => x + 1.0,
                _ => x * 10f64.powi(rng.between(0, 24) as i32 - 12),
            }),
            Value::Integer(n) => Value::Integer(match rng.below(4) {
                0 => -n,
                1 => n.saturating_add(1),
                2 => n.saturating_sub(1),
                _ => n.saturating_mul(10i64.pow(rng.between(1, 9) as u32)),
            }),
            ref other => other.clone(),
        };
    }
}

/// The `index`-th input of the stream `base`.
fn generate(base: u64, index: u64, seeds: &[Seed], dict: &Dictionary) -> Input {
    let mut rng = Rng::new(base ^ index.wrapping_mul(0xd1b5_4a32_d192_ed03));
    let seed = rng.pick(seeds);
    let mut recipe = Vec::new();
    let mut text = seed.text.clone();
    if let Some(tree) = &seed.tree {
        if rng.chance(0.3) {
            let mut tree = tree.clone();
            scale_numbers(&mut rng, &mut tree, &mut recipe);
            if let Ok(t) = toml::to_string(&tree) {
                text = t;
            }
        } else if rng.chance(0.85) {
            let mut tree = tree.clone();
            for _ in 0..*rng.pick(&[1usize, 1, 1, 2, 3, 6]) {
                mutate_tree(&mut rng, &mut tree, dict, &mut recipe);
                if size(&tree) > MAX_TEXT_BYTES {
                    break;
                }
            }
            if let Ok(t) = toml::to_string(&tree) {
                text = t;
            }
        }
    }
    if recipe.is_empty() || rng.chance(0.25) {
        mutate_text(&mut rng, &mut text, &mut recipe);
    }
    if text.len() > MAX_TEXT_BYTES {
        // Long strings in huge arrays: keep the inputs to a size worth parsing.
        recipe.push("truncate");
        let at = char_floor(&text, MAX_TEXT_BYTES);
        text.truncate(at);
    }
    let mut overrides = Vec::new();
    if rng.chance(0.2) {
        recipe.push("overrides");
        for _ in 0..rng.between(1, 3) {
            overrides.push(random_override(&mut rng, dict));
        }
    }
    Input {
        path: seed.path.clone(),
        text,
        overrides,
        recipe,
    }
}

// ---------------------------------------------------------------------------------------------
// The target and its invariants

/// How one input ended.
enum Outcome {
    Accepted,
    /// A rejection, by kind (variant and key with indices erased).
    Rejected(String),
}

/// Peak virtual size of this process [bytes], where `/proc` has it.
fn vm_peak() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmPeak:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The kind of a rejection: the variant, the key with indices erased (`phase[#].name`; the
/// table for an unknown key), and the first words of the reason without numbers or quotes.
fn kind(e: &CaseError) -> String {
    fn erase(s: &str) -> String {
        let mut out = String::new();
        let mut skip = false;
        for c in s.chars() {
            match c {
                '0'..='9' if out.ends_with('#') => {}
                '0'..='9' => out.push('#'),
                '`' | '"' => {
                    skip = !skip;
                    if skip {
                        out.push_str("`…`");
                    }
                }
                _ if skip => {}
                _ => out.push(c),
            }
        }
        out.chars().take(60).collect()
    }
    fn reason(message: &str) -> String {
        erase(
            &message
                .split_whitespace()
                .take(4)
                .collect::<Vec<_>>()
                .join(" "),
        )
    }
    match e {
        CaseError::Read { .. } => "read".into(),
        CaseError::Syntax { message, .. } => format!("syntax | {}", reason(message)),
        CaseError::Override { message, .. } => format!("override | {}", reason(message)),
        CaseError::Invalid { key, message, .. } if message.starts_with("unknown field") => {
            let table = key.rsplit_once('.').map_or("(top)", |(t, _)| t);
            format!("invalid {} | unknown field", erase(table))
        }
        CaseError::Invalid { key, message, .. } => {
            format!("invalid {} | {}", erase(key), reason(message))
        }
    }
}

/// Checks the message of a rejection: non-empty, names the file, and the key, the position or
/// the assignment. Returns what is wrong.
fn message_problem(e: &CaseError, input: &Input) -> Option<String> {
    let text = e.to_string();
    let file = input.path.display().to_string();
    if text.trim().is_empty() {
        return Some("empty message".into());
    }
    if !text.contains(&file) {
        return Some(format!("the message does not name the file {file}"));
    }
    match e {
        CaseError::Invalid { key, message, .. } => {
            if key.trim().is_empty() {
                return Some("the key is empty".into());
            }
            if message.trim().is_empty() {
                return Some("the reason is empty".into());
            }
        }
        CaseError::Syntax { line, column, .. } => {
            if *line == 0 || *column == 0 {
                return Some("line and column must count from 1".into());
            }
        }
        CaseError::Override {
            assignment,
            message,
            ..
        } => {
            if !input.overrides.contains(assignment) {
                return Some("the override is not one of the inputs".into());
            }
            if message.trim().is_empty() {
                return Some("the reason is empty".into());
            }
        }
        CaseError::Read { .. } => {}
    }
    None
}

/// Lattice sites of the case's box grown by its wall layers (the resolver's estimate).
fn lattice_sites(case: &ResolvedCase) -> f64 {
    case.particles_estimate
}

/// Facts an accepted case must satisfy.
fn accepted_problem(case: &ResolvedCase) -> Option<String> {
    let dt = case.time_step.min();
    if !(dt.is_finite() && dt > 0.0) {
        return Some(format!("accepted with time step {dt}"));
    }
    if case.steps_estimate == 0 {
        return Some("accepted with zero steps".into());
    }
    if !(case.h_m.is_finite() && case.h_m > 0.0) {
        return Some(format!("accepted with h = {}", case.h_m));
    }
    if case
        .phases
        .iter()
        .any(|p| p.sound_speed_m_s.is_nan() || p.sound_speed_m_s <= 0.0)
    {
        return Some("accepted with a non-positive sound speed".into());
    }
    let l = &case.limits;
    if !(case.particles_estimate <= l.max_particles
        && case.memory_estimate_bytes <= l.max_memory_bytes
        && case.steps_estimate as f64 <= l.max_steps)
    {
        return Some(format!(
            "accepted beyond its limits: {:e} particles, {:e} bytes, {} steps ({l:?})",
            case.particles_estimate, case.memory_estimate_bytes, case.steps_estimate
        ));
    }
    None
}

/// Runs one input; `Err` says which invariant broke.
fn run_one(input: &Input, slow: Option<Duration>) -> Result<Outcome, String> {
    let started = Instant::now();
    let peak_before = vm_peak();
    let result = catch_unwind(AssertUnwindSafe(|| {
        let file = case::parse(&input.text, &input.path, &input.overrides)?;
        let resolved = case::resolve(file, &input.path)?;
        if lattice_sites(&resolved) <= DESCRIBE_MAX_SITES {
            // What `pipesph check` prints; builds the particles.
            let _ = pipesph::report::describe(&resolved);
        }
        Ok::<_, CaseError>(resolved)
    }));
    let elapsed = started.elapsed();
    if let (Some(before), Some(after)) = (peak_before, vm_peak()) {
        if after.saturating_sub(before) > MAX_PEAK_GROWTH {
            return Err(format!(
                "the peak virtual size grew by {:.1} GiB",
                (after - before) as f64 / f64::from(1u32 << 30)
            ));
        }
    }
    if slow.is_some_and(|limit| elapsed > limit) {
        // The machine is shared: only an input that is slow twice is a failure.
        let again = Instant::now();
        let _ = catch_unwind(AssertUnwindSafe(|| {
            case::parse(&input.text, &input.path, &input.overrides)
                .and_then(|file| case::resolve(file, &input.path))
                .map(|r| {
                    (lattice_sites(&r) <= DESCRIBE_MAX_SITES).then(|| pipesph::report::describe(&r))
                })
        }));
        if slow.is_some_and(|limit| again.elapsed() > limit) {
            return Err(format!(
                "took {:.2} s, and {:.2} s again",
                elapsed.as_secs_f64(),
                again.elapsed().as_secs_f64()
            ));
        }
    }
    match result {
        Err(payload) => {
            let what = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "(no message)".into());
            Err(format!("panicked: {what}"))
        }
        Ok(Ok(case)) => match accepted_problem(&case) {
            Some(p) => Err(p),
            None => Ok(Outcome::Accepted),
        },
        Ok(Err(e)) => match message_problem(&e, input) {
            Some(p) => Err(format!("{p}: {e}")),
            None => Ok(Outcome::Rejected(kind(&e))),
        },
    }
}

/// Totals of a fuzz run.
#[derive(Default)]
struct Stats {
    inputs: usize,
    accepted: usize,
    kinds: BTreeMap<String, usize>,
    failures: Vec<(u64, Input, String)>,
    slowest: Duration,
}

fn fuzz(inputs: usize, budget: Option<Duration>, base: u64, slow: Option<Duration>) -> Stats {
    let seeds = seeds();
    let dict = Dictionary::new(&seeds);
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let current = tmp.join("fuzz-current.toml");
    let started = Instant::now();
    let mut stats = Stats::default();
    for index in 0..inputs as u64 {
        if budget.is_some_and(|b| started.elapsed() > b) {
            break;
        }
        let input = generate(base, index, &seeds, &dict);
        let _ = std::fs::write(&current, input.corpus_text());
        let t0 = Instant::now();
        let outcome = run_one(&input, slow);
        if t0.elapsed() > stats.slowest {
            stats.slowest = t0.elapsed();
            let _ = std::fs::write(tmp.join("fuzz-slowest.toml"), input.corpus_text());
        }

        stats.inputs += 1;
        match outcome {
            Ok(Outcome::Accepted) => stats.accepted += 1,
            Ok(Outcome::Rejected(k)) => *stats.kinds.entry(k).or_default() += 1,
            Err(problem) => {
                if stats.failures.len() < 200 {
                    stats.failures.push((index, input, problem));
                }
            }
        }
    }
    let _ = std::fs::remove_file(&current);
    let wall = started.elapsed();
    eprintln!(
        "fuzz: {} inputs (stream {base:#x}) in {:.1} s: {} accepted, {} rejected in {} distinct kinds, {} failures; slowest input {:.3} s (kept in {})",
        stats.inputs,
        wall.as_secs_f64(),
        stats.accepted,
        stats.kinds.values().sum::<usize>(),
        stats.kinds.len(),
        stats.failures.len(),
        stats.slowest.as_secs_f64(),
        tmp.join("fuzz-slowest.toml").display()
    );
    if std::env::var_os("PIPESPH_FUZZ_KINDS").is_some() {
        for (k, n) in &stats.kinds {
            eprintln!("fuzz:   {n:>8} {k}");
        }
    }
    if !stats.failures.is_empty() {
        let dir = tmp.join("fuzz-failures");
        let _ = std::fs::create_dir_all(&dir);
        for (index, input, problem) in &stats.failures {
            let path = dir.join(format!("{base:x}-{index}.toml"));
            let _ = std::fs::write(&path, input.corpus_text());
            eprintln!(
                "fuzz: input {index} ({}; {}): {}",
                path.display(),
                input.recipe.join(", "),
                problem.chars().take(400).collect::<String>()
            );
        }
    }
    stats
}

fn env_number(name: &str) -> Option<u64> {
    let v = std::env::var(name).ok()?;
    Some(
        v.trim()
            .parse()
            .unwrap_or_else(|_| panic!("{name}={v} is not a whole number")),
    )
}

#[test]
fn fuzz_case_files() {
    let stats = fuzz(DEFAULT_INPUTS, None, 0x5eed, None);
    assert!(
        stats.failures.is_empty(),
        "{} inputs broke an invariant (listed above)",
        stats.failures.len()
    );
    assert!(
        stats.accepted > 0,
        "no input was accepted: the mutations are too rough"
    );
    assert!(
        stats.kinds.len() > 30,
        "only {} kinds of rejection: the mutations are too narrow",
        stats.kinds.len()
    );
}

/// The documented long run (see the module docs).
#[test]
#[ignore = "long: PIPESPH_FUZZ_INPUTS=200000 cargo test --test integration fuzz_case:: -- --ignored --nocapture"]
fn fuzz_case_files_long() {
    let inputs = env_number("PIPESPH_FUZZ_INPUTS").map_or(LONG_INPUTS, |n| n as usize);
    let budget = env_number("PIPESPH_FUZZ_SECONDS").map(Duration::from_secs);
    let base = env_number("PIPESPH_FUZZ_SEED").unwrap_or(0x10_0000_5eed);
    let stats = fuzz(inputs, budget, base, Some(SLOW));
    assert!(
        stats.failures.is_empty(),
        "{} inputs broke an invariant (listed above)",
        stats.failures.len()
    );
}

// ---------------------------------------------------------------------------------------------
// The corpus

/// A corpus file: its header (`#! set`, `#! expect`) and text.
fn corpus_input(path: &Path) -> (Input, Option<String>) {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let mut overrides = Vec::new();
    let mut expect = None;
    for line in text.lines() {
        let Some(header) = line.strip_prefix("#! ") else {
            continue;
        };
        if let Some(o) = header.strip_prefix("set ") {
            overrides.push(o.replace("\\n", "\n"));
        } else if let Some(e) = header.strip_prefix("expect ") {
            expect = Some(e.trim().to_string());
        }
    }
    let input = Input {
        path: path.to_path_buf(),
        text,
        overrides,
        recipe: vec!["corpus"],
    };
    (input, expect)
}

#[test]
fn fuzz_corpus_is_handled() {
    let dir = common::repo().join("tests").join("fuzz_corpus");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no corpus files in {}", dir.display());
    let mut problems = Vec::new();
    for path in &files {
        let (input, expect) = corpus_input(path);
        let name = path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into());
        let Some(expect) = expect else {
            problems.push(format!("{name}: no `#! expect` line"));
            continue;
        };
        match run_one(&input, None) {
            Err(p) => problems.push(format!("{name}: {p}")),
            Ok(Outcome::Accepted) if expect != "accepted" => {
                problems.push(format!("{name}: accepted, expected {expect}"))
            }
            Ok(Outcome::Rejected(kind)) => {
                let message = case::parse(&input.text, &input.path, &input.overrides)
                    .and_then(|f| case::resolve(f, &input.path))
                    .err()
                    .map(|e| e.to_string())
                    .unwrap_or_default();
                match expect.strip_prefix("error ") {
                    Some(needle) if message.contains(needle) => {}
                    _ => problems.push(format!(
                        "{name}: rejected ({kind}), expected {expect}: {message}"
                    )),
                }
            }
            Ok(Outcome::Accepted) => {}
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// Runs one input file (corpus format) named by `PIPESPH_FUZZ_FILE`, for debugging a failure.
#[test]
#[ignore = "debugging: PIPESPH_FUZZ_FILE=input.toml cargo test --test integration fuzz_case::fuzz_one -- --ignored --nocapture"]
fn fuzz_one() {
    let Some(path) = std::env::var_os("PIPESPH_FUZZ_FILE") else {
        return;
    };
    let (input, expect) = corpus_input(Path::new(&path));
    let started = Instant::now();
    let outcome = run_one(&input, Some(SLOW));
    let message = case::parse(&input.text, &input.path, &input.overrides)
        .and_then(|f| case::resolve(f, &input.path))
        .err()
        .map_or_else(|| "accepted".into(), |e| e.to_string());
    eprintln!(
        "fuzz: {} in {:.3} s (expected {expect:?}): {}",
        match outcome {
            Ok(Outcome::Accepted) => "accepted".to_string(),
            Ok(Outcome::Rejected(k)) => format!("rejected ({k})"),
            Err(p) => format!("FAILED ({p})"),
        },
        started.elapsed().as_secs_f64(),
        message.chars().take(2000).collect::<String>()
    );
}
