//! Output: HDF5 particle snapshots ([`snapshot`]) and the HDF5 time series `series.h5`
//! ([`series`]) (every HDF5 call lives in those two modules), the XDMF index ParaView opens,
//! `summary.json`, and charts.
//!
//! Every file is written to a temporary name in its final folder and renamed, so a crash never
//! leaves a torn file where a reader would pick it up. The one exception is `series.h5`, which is
//! created that way and then grown in place by crash-atomic appends (see [`series`]).

pub mod chart;
pub mod checkpoint;
pub mod series;
pub mod snapshot;
pub mod xdmf;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Distinguishes the temporary files of concurrent writers within one process.
static TMP_SEQ: AtomicU64 = AtomicU64::new(0);

/// A hidden temporary name next to `path`: `.NAME.tmp-<pid>-<seq>` (no reader of the output
/// folder picks it up: snapshots, checkpoints and the XDMF index are found by their own names).
pub(crate) fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let seq = TMP_SEQ.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.tmp-{}-{seq}", std::process::id()))
}

/// Writes `bytes` to `path` so that a reader sees the old file or the whole new one, never a
/// part: a hidden temporary file in the same folder (`.NAME.tmp-<pid>-<seq>`), fsync, rename,
/// fsync of the folder. On error the temporary file is removed (a full disk keeps no
/// half-written file and gets its space back) and `path` is untouched; the caller names `path`
/// in its error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// [`write_atomic`] with the content streamed by `write` into the temporary file, so a large
/// file (a snapshot) is never held whole in memory. An error of `write` (its own type, which
/// must take I/O errors) removes the temporary file as an I/O error does.
pub fn write_atomic_with<E, F>(path: &Path, write: F) -> Result<(), E>
where
    E: From<std::io::Error>,
    F: FnOnce(&mut std::fs::File) -> Result<(), E>,
{
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        write(&mut f)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(E::from)
    })();
    if let Err(e) = result {
        // Best effort: the original error is the one worth reporting.
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    sync_parent(path).map_err(E::from)
}

/// Makes a rename into `path`'s folder durable (fsync of the folder); a no-op off Unix.
pub(crate) fn sync_parent(path: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        std::fs::File::open(dir)?.sync_all()?;
    }
    #[cfg(not(unix))]
    let _ = path;
    Ok(())
}
