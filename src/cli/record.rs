//! `sonorient record`: the live inputs into a recording directory, until SIGINT or
//! SIGTERM.

use std::path::Path;

use super::CliError;
use crate::config::Config;

pub fn run(config: &Config, out: &Path) -> Result<(), CliError> {
    let report = crate::record::record(config, out)?;
    let c = &report.manifest.counts;
    crate::note!(
        "sonorient record: stopped by {}: {} frames ({} lost, {} skipped) in {} chunks, \
         {} fixes in {}",
        report.stopped_by,
        c.frames_received,
        c.frames_lost,
        c.frames_skipped,
        report.manifest.chunks.len(),
        c.fixes_received,
        report.dir.display()
    );
    Ok(())
}
