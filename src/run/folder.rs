//! The output folder of a run belongs to one run at a time.
//!
//! Before a run writes anything it claims its folder ([`claim`]):
//!
//! * a lock file, `DIR/pipesph.lock`, created exclusively and naming the owner (process id and
//!   host), removed when the run ends; a second run into the folder is refused while the owner
//!   lives, and a lock left by a killed run (its process gone) is taken over;
//! * a folder that already holds a run ([`RUN_OUTPUTS`]) is refused unless the run is told to
//!   replace it ([`ExistingRun::Overwrite`]: the earlier run's outputs are removed first, nothing
//!   else) or continues it (a restart, [`ExistingRun::Continue`]), so old snapshots,
//!   checkpoints and summaries never mix with new ones;
//! * a folder whose `case.toml` is the case file being run is refused unless the run continues
//!   there (a new run would overwrite its own input; a restart may read the run's own copy);
//! * the hidden temporary files of writes that a killed run left behind (`.NAME.tmp-…`, see
//!   [`crate::io::write_atomic`]) are removed, and so is a continued run's old `summary.json`,
//!   so a restart that is killed in turn leaves no summary that says "completed".

use std::path::{Path, PathBuf};

/// The lock file in the output folder.
pub const LOCK_FILE: &str = "pipesph.lock";

/// What a run writes into its folder: a folder holding one of these files, or one of these
/// sub-folders with a file a run writes there, holds a run.
pub const RUN_OUTPUTS: [&str; 7] = [
    "case.toml",
    "summary.json",
    "particles.xmf",
    "series.h5",
    "particles",
    "checkpoints",
    "charts",
];

/// The sub-folders of [`RUN_OUTPUTS`] and the extensions of the files a run writes there (the
/// only files [`ExistingRun::Overwrite`] removes from them).
const RUN_SUBFOLDERS: [(&str, &[&str]); 3] = [
    ("particles", &["h5part"]),
    ("checkpoints", &["ckpt"]),
    ("charts", &["png", "svg"]),
];

/// What a run does with a folder that already holds a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExistingRun {
    /// Refuse it (the default: a run never mixes its outputs with another's).
    #[default]
    Refuse,
    /// Remove the earlier run's outputs and start afresh (`pipesph run --overwrite`, and each
    /// point of a sweep, which owns its folder).
    Overwrite,
    /// Go on with it (`--restart` from one of its checkpoints).
    Continue,
}

/// Why a folder cannot be claimed.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// The folder holds another run and the run was not told what to do with it.
    #[error(
        "{dir} already holds a run (it has {found}): give another --out, --overwrite to replace \
         that run, or --restart {dir} to continue it"
    )]
    HoldsRun {
        /// The folder.
        dir: PathBuf,
        /// The output found.
        found: String,
    },
    /// Another run owns the folder.
    #[error(
        "{dir} is in use by another run (pipesph process {pid} on {host}, {lock}); if that run \
         is gone, remove the lock file"
    )]
    Locked {
        /// The folder.
        dir: PathBuf,
        /// The lock file.
        lock: PathBuf,
        /// The owner's process id (as written in the lock).
        pid: String,
        /// The owner's host.
        host: String,
    },
    /// The folder's `case.toml` is the case file of the run.
    #[error(
        "{dir} holds the case file {case} as case.toml, which the run would overwrite: give \
         another --out"
    )]
    CaseInside {
        /// The folder.
        dir: PathBuf,
        /// The case file.
        case: PathBuf,
    },
    /// The folder or a file in it cannot be created, read or removed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// A claimed folder: its lock file is removed when this is dropped.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Best effort: a lock left behind is taken over by the next run (its owner is gone).
        let _ = std::fs::remove_file(&self.path);
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> FolderError + '_ {
    move |source| FolderError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// This machine's name, as the lock records it.
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown host".into())
}

/// Whether the process `pid` of this host still runs (where that cannot be told, it is taken
/// to run: a lock is never stolen on a guess).
fn alive(pid: &str) -> bool {
    if !Path::new("/proc/self").exists() {
        return true;
    }
    pid.parse::<u32>()
        .map_or(true, |p| Path::new(&format!("/proc/{p}")).exists())
}

/// The value of `key = value` in a lock file's text.
fn lock_value(text: &str, key: &str) -> String {
    text.lines()
        .filter_map(|l| l.split_once('='))
        .find(|(k, _)| k.trim() == key)
        .map_or_else(
            || "?".into(),
            |(_, v)| v.trim().trim_matches('"').to_string(),
        )
}

/// Creates the lock file of `dir`, taking over one whose owner on this host is gone.
fn lock(dir: &Path) -> Result<FolderLock, FolderError> {
    use std::io::Write;
    let path = dir.join(LOCK_FILE);
    let host = host_name();
    for _ in 0..2 {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(mut f) => {
                let text = format!("pid = {}\nhost = \"{host}\"\n", std::process::id());
                f.write_all(text.as_bytes()).map_err(io(&path))?;
                return Ok(FolderLock { path });
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let text = std::fs::read_to_string(&path).unwrap_or_default();
                let (pid, owner) = (lock_value(&text, "pid"), lock_value(&text, "host"));
                if owner != host || alive(&pid) {
                    return Err(FolderError::Locked {
                        dir: dir.to_path_buf(),
                        lock: path,
                        pid,
                        host: owner,
                    });
                }
                log::warn!(
                    "{}: taking over the lock of process {pid}, which is gone",
                    path.display()
                );
                std::fs::remove_file(&path).map_err(io(&path))?;
            }
            Err(e) => return Err(io(&path)(e)),
        }
    }
    Err(FolderError::Locked {
        dir: dir.to_path_buf(),
        lock: path,
        pid: "?".into(),
        host,
    })
}

/// What shows that `dir` holds a run: the first of [`RUN_OUTPUTS`] present as a file, or as
/// a sub-folder holding a file a run writes there.
pub fn run_output_in(dir: &Path) -> Option<&'static str> {
    let holds_run_files = |sub: &str| {
        let Some((_, extensions)) = RUN_SUBFOLDERS.iter().find(|(s, _)| *s == sub) else {
            return false;
        };
        std::fs::read_dir(dir.join(sub)).is_ok_and(|entries| {
            entries.filter_map(Result::ok).any(|e| {
                e.file_type().is_ok_and(|t| t.is_file())
                    && has_extension(&e.file_name().to_string_lossy(), extensions)
            })
        })
    };
    RUN_OUTPUTS
        .into_iter()
        .find(|n| dir.join(n).is_file() || holds_run_files(n))
}

/// Whether `name` ends in one of `extensions` (without the dot).
fn has_extension(name: &str, extensions: &[&str]) -> bool {
    name.rsplit_once('.')
        .is_some_and(|(_, x)| extensions.contains(&x))
}

/// Whether `dir` is the run folder of the checkpoint file `checkpoint`.
pub fn is_run_of(dir: &Path, checkpoint: &Path) -> bool {
    crate::io::checkpoint::run_folder_of(checkpoint).is_some_and(|run| same_file(run, dir))
}

/// Whether `a` and `b` name the same existing file or folder.
pub fn same_file(a: &Path, b: &Path) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(a), Ok(b)) if a == b)
}

/// Whether `name` is a temporary file of [`crate::io::write_atomic`].
fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.contains(".tmp-")
}

/// Removes from `dir` the regular files whose names `remove` accepts (not recursive).
fn remove_files(dir: &Path, remove: impl Fn(&str) -> bool) -> Result<(), FolderError> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io(dir)(e)),
    };
    for entry in entries {
        let entry = entry.map_err(io(dir))?;
        let path = entry.path();
        let is_file = entry.file_type().map_err(io(&path))?.is_file();
        if is_file && remove(&entry.file_name().to_string_lossy()) {
            std::fs::remove_file(&path).map_err(io(&path))?;
        }
    }
    Ok(())
}

/// Removes what an earlier run wrote into `dir` (and only that).
fn remove_run(dir: &Path) -> Result<(), FolderError> {
    for (sub, extensions) in RUN_SUBFOLDERS {
        let folder = dir.join(sub);
        remove_files(&folder, |name| has_extension(name, extensions))?;
        // Empty now unless it holds files of the user's: then it stays.
        let _ = std::fs::remove_dir(&folder);
    }
    remove_files(dir, |name| RUN_OUTPUTS.contains(&name))
}

/// Claims `dir` for a run of the case file `case_source` (see the module docs); creates the
/// folder if needed. The lock lasts as long as the returned value.
pub fn claim(
    dir: &Path,
    case_source: &Path,
    existing: ExistingRun,
) -> Result<FolderLock, FolderError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    if existing != ExistingRun::Continue && same_file(&dir.join("case.toml"), case_source) {
        return Err(FolderError::CaseInside {
            dir: dir.to_path_buf(),
            case: case_source.to_path_buf(),
        });
    }
    let lock = lock(dir)?;
    match (existing, run_output_in(dir)) {
        (ExistingRun::Refuse, Some(found)) => {
            return Err(FolderError::HoldsRun {
                dir: dir.to_path_buf(),
                found: found.into(),
            })
        }
        (ExistingRun::Overwrite, Some(_)) => remove_run(dir)?,
        (ExistingRun::Continue, _) => {
            remove_files(dir, |name| name == "summary.json")?;
        }
        _ => {}
    }
    remove_files(dir, is_temporary)?;
    for (sub, _) in RUN_SUBFOLDERS {
        remove_files(&dir.join(sub), is_temporary)?;
    }
    Ok(lock)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fresh(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "pipesph-folder-{tag}-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn a_folder_is_owned_by_one_claim_at_a_time_and_freed_when_it_ends() {
        let dir = fresh("lock");
        let case = dir.join("elsewhere.toml");
        let first = claim(&dir, &case, ExistingRun::Refuse).unwrap();
        let text = std::fs::read_to_string(dir.join(LOCK_FILE)).unwrap();
        assert!(
            text.contains(&format!("pid = {}", std::process::id())),
            "{text}"
        );
        let second = claim(&dir, &case, ExistingRun::Overwrite).unwrap_err();
        assert!(matches!(second, FolderError::Locked { .. }), "{second}");
        drop(first);
        assert!(!dir.join(LOCK_FILE).exists());
        drop(claim(&dir, &case, ExistingRun::Refuse).unwrap());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_lock_whose_process_is_gone_is_taken_over() {
        let dir = fresh("stale");
        std::fs::create_dir_all(&dir).unwrap();
        // No process has this id (the kernel's limit is at most 2^22).
        let text = format!("pid = 4294967295\nhost = \"{}\"\n", host_name());
        std::fs::write(dir.join(LOCK_FILE), text).unwrap();
        drop(claim(&dir, &dir.join("c.toml"), ExistingRun::Refuse).unwrap());
        // On another host the owner cannot be checked: the lock holds.
        std::fs::write(dir.join(LOCK_FILE), "pid = 4294967295\nhost = \"far\"\n").unwrap();
        let e = claim(&dir, &dir.join("c.toml"), ExistingRun::Refuse).unwrap_err();
        assert!(e.to_string().contains("far"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn overwrite_removes_the_earlier_run_and_nothing_else() {
        let dir = fresh("overwrite");
        for sub in ["particles", "checkpoints", "charts"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        for f in [
            "summary.json",
            "case.toml",
            "particles.xmf",
            "particles/particles_000001.h5part",
            "checkpoints/checkpoint_12.ckpt",
            "checkpoints/.checkpoint_14.ckpt.tmp-1-2",
            "charts/a.png",
            "charts/notes.txt",
            "mine.txt",
            ".summary.json.tmp-7-0",
        ] {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        let case = dir.join("other.toml");
        let e = claim(&dir, &case, ExistingRun::Refuse).unwrap_err();
        assert!(matches!(e, FolderError::HoldsRun { .. }), "{e}");
        assert!(e.to_string().contains("--overwrite"), "{e}");
        drop(claim(&dir, &case, ExistingRun::Overwrite).unwrap());
        let left: Vec<_> = walk(&dir);
        assert_eq!(left, ["charts/notes.txt", "mine.txt"], "{left:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    fn walk(dir: &Path) -> Vec<String> {
        let mut out = Vec::new();
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                out.extend(walk(&p).into_iter().map(|s| format!("{name}/{s}")));
            } else {
                out.push(name);
            }
        }
        out.sort();
        out
    }

    #[test]
    fn a_continued_run_loses_its_old_summary_and_the_temporary_files() {
        let dir = fresh("continue");
        std::fs::create_dir_all(dir.join("checkpoints")).unwrap();
        for f in [
            "summary.json",
            "case.toml",
            ".case.toml.tmp-3-1",
            "checkpoints/checkpoint_5.ckpt",
            "checkpoints/.checkpoint_9.ckpt.tmp-3-4",
        ] {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        drop(claim(&dir, &dir.join("c.toml"), ExistingRun::Continue).unwrap());
        assert_eq!(walk(&dir), ["case.toml", "checkpoints/checkpoint_5.ckpt"]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_folder_of_the_case_file_itself_is_refused_unless_the_run_continues() {
        let dir = fresh("case");
        std::fs::create_dir_all(&dir).unwrap();
        let case = dir.join("case.toml");
        std::fs::write(&case, "name = \"x\"").unwrap();
        for mode in [ExistingRun::Refuse, ExistingRun::Overwrite] {
            let e = claim(&dir, &case, mode).unwrap_err();
            assert!(matches!(e, FolderError::CaseInside { .. }), "{e}");
        }
        assert_eq!(std::fs::read_to_string(&case).unwrap(), "name = \"x\"");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
