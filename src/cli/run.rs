//! `sonorient run`: the live daemon, until SIGINT or SIGTERM.

use super::CliError;
use crate::config::Config;
use crate::live::daemon::DaemonOptions;

/// Runs the daemon; `reset` starts a fresh calibration run (the old journal is kept
/// under a timestamped name).
pub fn run(config: &Config, reset: bool) -> Result<(), CliError> {
    let report = crate::live::daemon::run(config, &DaemonOptions { reset })?;
    crate::note!(
        "sonorient run: stopped by {}: {} pairs ({} reloaded) in {}",
        report.stopped_by,
        report.pairs,
        report.pairs_reloaded,
        report.journal.display()
    );
    Ok(())
}
