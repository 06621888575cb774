//! SIGINT and SIGTERM end a run cleanly instead of killing the process: the handlers store the
//! signal number in the stop flag the run loop polls before every step
//! ([`pipesph::run::RunOptions::stop`]), and the run ends with a final snapshot, a checkpoint
//! and `summary.json` (status `interrupted`); the exit status is 128 + the signal.
//!
//! Only `pipesph run` registers them. A sweep keeps the default action: a signal ends it, and
//! the runs in it, at once.

use std::sync::atomic::AtomicUsize;
use std::sync::Arc;

/// Registers SIGINT and SIGTERM on `flag`: it holds 0 until one arrives, then its number.
pub fn stop_on_signals(flag: &Arc<AtomicUsize>) -> std::io::Result<()> {
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_usize(signal, Arc::clone(flag), signal as usize)?;
    }
    Ok(())
}
