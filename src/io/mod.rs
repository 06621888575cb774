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
