//! The disk filling up in the middle of a run (issue 7): the run ends with exit status 1 and an
//! error naming the file and the cause; every snapshot already written stays intact (the same
//! bytes as an unhindered run's), no temporary file is left behind, the XDMF index names only
//! files that exist, the time series holds a prefix of the unhindered run's rows, and the run restarts from its last checkpoint to the same end state.
//!
//! The full disk is a real one: a small tmpfs mounted in a private mount namespace
//! (`unshare --map-root-user --mount`), so nothing outside the test sees it. Where the machine
//! allows no such namespace the test says `SKIPPED` on stderr and passes without asserting.

use crate::common::{pipesph, repo, unique_dir};
use pipesph::io::checkpoint;
use pipesph::io::series::SeriesReader;
use std::path::{Path, PathBuf};
use std::process::Command;

const CASE: &str = "cases/channel_inflow_outflow.toml";
const SETS: [&str; 2] = ["time.end_s=0.6", "time.output_interval_s=0.05"];
/// A column of `series.h5` (one row per step).
const SERIES_COLUMN: &str = "open_boundary/dt_s";
/// tmpfs allocates whole pages.
const PAGE_BYTES: u64 = 4096;

fn run_args(out: &Path) -> Vec<String> {
    let mut args: Vec<String> = vec![
        "run".into(),
        repo().join(CASE).display().to_string(),
        "--quiet".into(),
        "--threads".into(),
        "1".into(),
        "--out".into(),
        out.display().to_string(),
    ];
    for set in SETS {
        args.extend(["--set".into(), set.into()]);
    }
    args
}

/// Every file under `dir`, relative to it.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                found.push(path.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    found.sort();
    found
}

/// Bytes the files under `dir` take on a tmpfs.
fn tmpfs_bytes(dir: &Path) -> u64 {
    files(dir)
        .iter()
        .map(|f| {
            std::fs::metadata(dir.join(f))
                .unwrap()
                .len()
                .div_ceil(PAGE_BYTES)
                * PAGE_BYTES
        })
        .sum()
}

fn as_strs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

#[test]
fn a_full_disk_ends_the_run_with_the_written_snapshots_intact_and_a_restart_completes_it() {
    let root = unique_dir("disk_full", "root");
    std::fs::create_dir_all(&root).unwrap();
    let bin = env!("CARGO_BIN_EXE_pipesph");

    // The unhindered run, and the room its output takes.
    let reference = root.join("reference");
    pipesph(&as_strs(&run_args(&reference))).expect_code(0);
    let total = tmpfs_bytes(&reference);
    // Half of it: the disk fills up about half-way through the run.
    let size = (total / 2).div_ceil(PAGE_BYTES) * PAGE_BYTES;

    // The same run on a tmpfs of that size; its directory copied out before the mount goes.
    let mount = root.join("mnt");
    let copy = root.join("copy");
    std::fs::create_dir_all(&mount).unwrap();
    let inner = mount.join("run");
    let command = format!(
        "mount -t tmpfs -o size={size} pipesph-full {m} || exit 90; {bin} {args} 2>{m}/../stderr; \
         code=$?; cp -a {i} {c}; exit $code",
        m = shell_quote(&mount.display().to_string()),
        bin = shell_quote(bin),
        args = run_args(&inner)
            .iter()
            .map(|a| shell_quote(a))
            .collect::<Vec<_>>()
            .join(" "),
        i = shell_quote(&inner.display().to_string()),
        c = shell_quote(&copy.display().to_string()),
    );
    let full = Command::new("unshare")
        .args(["--map-root-user", "--mount", "sh", "-c", &command])
        .output();
    // A machine that allows no private mount namespace cannot fill a disk safely: say so.
    let full = match full {
        Ok(out) if out.status.code() != Some(90) && !out.stderr.starts_with(b"unshare:") => out,
        other => {
            eprintln!(
                "SKIPPED: no tmpfs in a private mount namespace here ({})",
                match other {
                    Ok(out) => String::from_utf8_lossy(&out.stderr).into_owned(),
                    Err(e) => e.to_string(),
                }
            );
            let _ = std::fs::remove_dir_all(&root);
            return;
        }
    };
    let stderr = std::fs::read_to_string(root.join("stderr")).unwrap();
    assert_eq!(
        full.status.code(),
        Some(1),
        "exit 1 (output failed): {stderr}"
    );
    assert!(
        stderr.contains("No space left on device") && stderr.contains(&*inner.to_string_lossy()),
        "the error names the file and the cause: {stderr}"
    );

    // Nothing half-written is left, and what was written is what the unhindered run wrote.
    let written = files(&copy);
    assert!(
        written
            .iter()
            .all(|f| !f.to_string_lossy().contains(".tmp")),
        "a temporary file was left: {written:?}"
    );
    let snapshots: Vec<&PathBuf> = written
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "h5part"))
        .collect();
    assert!(
        snapshots.len() >= 2,
        "the disk filled before two snapshots: {written:?} (tmpfs {size} B of {total} B)"
    );
    assert!(
        snapshots.len()
            < files(&reference)
                .iter()
                .filter(|f| f.extension().is_some_and(|e| e == "h5part"))
                .count(),
        "the disk never filled: {written:?}"
    );
    for f in &snapshots {
        assert!(
            std::fs::read(copy.join(f)).unwrap() == std::fs::read(reference.join(f)).unwrap(),
            "{} differs from the unhindered run's",
            f.display()
        );
    }
    let xmf = std::fs::read_to_string(copy.join("particles.xmf")).unwrap();
    for name in xmf.split("particles/").skip(1) {
        let file = name.split(':').next().unwrap();
        assert!(
            copy.join("particles").join(file).is_file(),
            "particles.xmf names particles/{file}, which is not there"
        );
    }
    // The time series grows in place: what it holds is a prefix of the unhindered run's rows.
    let column = |dir: &Path| {
        SeriesReader::open(&dir.join("series.h5"))
            .unwrap()
            .column(SERIES_COLUMN)
            .unwrap()
            .unwrap()
    };
    let (rows, all_rows) = (column(&copy), column(&reference));
    assert!(
        !rows.is_empty() && rows.len() < all_rows.len() && rows[..] == all_rows[..rows.len()],
        "series.h5: {} rows, the unhindered run {}",
        rows.len(),
        all_rows.len()
    );
    if let Ok(text) = std::fs::read_to_string(copy.join("summary.json")) {
        let s: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(s["status"], "failed", "{s:#}");
        assert!(
            s["error"]
                .as_str()
                .is_some_and(|e| e.contains("No space left on device")),
            "{s:#}"
        );
    }

    // With room again, the run goes on from its newest whole checkpoint to the same end.
    let mut restart = run_args(&copy);
    restart.extend(["--restart".into(), copy.display().to_string()]);
    pipesph(&as_strs(&restart)).expect_code(0);
    let (a, b) = (
        checkpoint::read(&reference).unwrap(),
        checkpoint::read(&copy).unwrap(),
    );
    assert_eq!(a.clock, b.clock);
    assert_eq!(a.open, b.open);
    assert!(a.columns == b.columns, "the restarted run ends elsewhere");
    let _ = std::fs::remove_dir_all(&root);
}
