//! `sonorient watch`: the live readout of a running daemon (the client does the printing:
//! it redraws in place).

use super::CliError;
use crate::clients::watch::WatchOptions;
use crate::config::Config;

pub fn run(config: &Config, options: &WatchOptions) -> Result<(), CliError> {
    match crate::clients::watch::watch(config, options) {
        // A reader that went away (`watch --json | head -1`) ends the readout quietly.
        Err(crate::clients::watch::WatchError::Output(e))
            if e.kind() == std::io::ErrorKind::BrokenPipe =>
        {
            Ok(())
        }
        other => Ok(other?),
    }
}
