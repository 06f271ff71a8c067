//! `sonorient validate`: a config file parsed and checked, key by key.

use std::path::Path;

use super::CliError;
use crate::config::Config;

pub fn run(path: &Path) -> Result<(), CliError> {
    let c = Config::load(path)?;
    super::print_stdout(&format!(
        "{}: valid ({} sensors of {} channels, {} frequencies, {} x {} orientation grid)\n",
        path.display(),
        c.array.sensors,
        c.array.channels,
        c.bearing.frequencies_hz.len(),
        c.orientation.lags_updates().len(),
        c.orientation.etas().len()
    ))
}
