//! `sonorient watch`: the live readout of a running daemon (the client does the printing:
//! it redraws in place).

use super::CliError;
use crate::clients::watch::WatchOptions;
use crate::config::Config;

pub fn run(config: &Config, options: &WatchOptions) -> Result<(), CliError> {
    Ok(crate::clients::watch::watch(config, options)?)
}
