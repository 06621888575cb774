//! Output: HDF5 particle snapshots (every HDF5 call lives in [`snapshot`]), the XDMF index
//! ParaView opens, `summary.json`, and charts.
//!
//! Every file is written to a temporary name in its final folder and renamed, so a crash never
//! leaves a torn file where a reader would pick it up.

pub mod chart;
pub mod snapshot;
pub mod xdmf;

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically (temporary file in the same folder, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}
