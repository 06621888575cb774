//! Helpers shared by the integration tests: fresh output folders, running the binary, and the
//! checks of its exit status and error report (`cli`, `sweep`, `plot`); a case from text with `--set` overrides and the solver it starts (the
//! library-level tests).

pub mod python;

use pipesph::case::{self, ResolvedCase};
use pipesph::run;
use pipesph::setup;
use pipesph::solver::Solver;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh, not yet existing folder under the system temp dir, named after the suite and tag.
pub fn unique_dir(suite: &str, tag: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!(
        "pipesph-{suite}-{tag}-{}-{nanos}-{n}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Waits until the run writing `dir` holds its lock (`pipesph.lock`, taken before it writes
/// anything), for at most `limit`.
pub fn wait_for_lock(dir: &std::path::Path, limit: std::time::Duration) {
    let deadline = std::time::Instant::now() + limit;
    while !dir.join("pipesph.lock").exists() && std::time::Instant::now() < deadline {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}

/// What one invocation did.
pub struct Run {
    pub what: String,
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

impl Run {
    pub fn describe(&self) -> String {
        format!(
            "`{}` exited with {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
            self.what, self.code, self.stdout, self.stderr
        )
    }

    pub fn expect_code(&self, code: i32) -> &Self {
        assert_eq!(
            self.code,
            Some(code),
            "expected exit status {code}\n{}",
            self.describe()
        );
        self
    }

    /// Asserts a clean error report: one paragraph on stderr starting with `error:`, no panic,
    /// no backtrace, containing each of `needles` (case-sensitive).
    pub fn expect_error(&self, needles: &[&str]) -> &Self {
        let err = self.stderr.trim();
        assert!(
            err.starts_with("error:"),
            "stderr must start with `error:`\n{}",
            self.describe()
        );
        assert!(
            !err.lines().any(|l| l.trim().is_empty()),
            "the error must be one paragraph (no blank lines)\n{}",
            self.describe()
        );
        for bad in ["panicked", "stack backtrace", "RUST_BACKTRACE"] {
            assert!(
                !self.stderr.contains(bad),
                "stderr contains `{bad}`\n{}",
                self.describe()
            );
        }
        for needle in needles {
            assert!(
                err.contains(needle),
                "the error message must contain `{needle}`\n{}",
                self.describe()
            );
        }
        self
    }
}

/// Runs `pipesph ARGS` with extra environment variables.
pub fn invoke(args: &[&str], env: &[(&str, &str)]) -> Run {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_pipesph"));
    cmd.args(args);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out: Output = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", env!("CARGO_BIN_EXE_pipesph")));
    Run {
        what: format!("pipesph {}", args.join(" ")),
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Runs `pipesph ARGS`.
pub fn pipesph(args: &[&str]) -> Run {
    invoke(args, &[])
}

/// Parses and resolves a case with `KEY=VALUE` overrides; panics with the error's message.
/// `source` is case text (read as `test.toml`) or, for a case that names a base case, the
/// path of its file relative to the repository (one line ending in `.toml`).
pub fn resolve(source: &str, overrides: &[&str]) -> ResolvedCase {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let (path, file) = if source.ends_with(".toml") && !source.contains('\n') {
        let path = repo().join(source);
        (path.clone(), case::load(&path, &overrides))
    } else {
        let path = PathBuf::from("test.toml");
        (path.clone(), case::parse(source, &path, &overrides))
    };
    let file = file.unwrap_or_else(|e| panic!("{e}"));
    case::resolve(file, &path).unwrap_or_else(|e| panic!("{e}"))
}

/// The solver of a resolved case, with the run's solver options.
pub fn solver<const D: usize>(case: &ResolvedCase) -> Solver<D> {
    let s = setup::build::<D>(case);
    let opts = run::solver_options(case, &s);
    Solver::new(s, opts)
}

/// The text content of every `<text>` element of an SVG, trimmed (labels, legend entries,
/// titles), in document order.
pub fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|element| {
            let body = &element[element.find('>')? + 1..];
            Some(body[..body.find("</text>")?].trim().to_string())
        })
        .collect()
}
