//! `sonorient validate`: a config file parsed and checked, key by key.

use std::path::Path;

use super::CliError;
use crate::config::Config;

pub fn run(path: &Path) -> Result<(), CliError> {
    let c = Config::load(path)?;
    let b = &c.bearing;
    let frequencies = match b.frequencies_hz.list() {
        Some(list) => format!("{} frequencies", list.len()),
        None => format!(
            "up to {} lines found in {} to {} Hz",
            b.max_lines, b.band_hz[0], b.band_hz[1]
        ),
    };
    super::print_stdout(&format!(
        "{}: valid ({} sensors of {} channels, {frequencies}, {} x {} orientation grid)\n",
        path.display(),
        c.array.sensors,
        c.array.channels,
        c.orientation.lags_updates().len(),
        c.orientation.etas().len()
    ))
}
