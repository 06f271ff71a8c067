//! `sonorient web`: serves the live page until SIGINT or SIGTERM; prints its address on
//! stdout (one line, so a script or test can read the port of `--listen 127.0.0.1:0`).

use std::net::SocketAddr;

use super::CliError;
use crate::config::Config;

/// `listen` overrides `web.listen`.
pub fn run(config: &Config, listen: Option<&str>) -> Result<(), CliError> {
    let address = match listen {
        Some(text) => text.parse::<SocketAddr>().map_err(|e| {
            CliError::Flags(format!(
                "--listen {text:?}: not an address and port such as 127.0.0.1:8090 ({e})"
            ))
        })?,
        // Validated when the config was loaded.
        None => config
            .web
            .listen
            .parse::<SocketAddr>()
            .map_err(|e| CliError::Flags(format!("web.listen {:?}: {e}", config.web.listen)))?,
    };
    let mut printed = Ok(());
    crate::web::serve_until_signal(config, address, |bound| {
        printed = super::print_stdout(&format!("http://{bound}/\n"));
        crate::note!(
            "serving the live page of service root {} on http://{bound}/ (Ctrl-C to stop)",
            config.live.service_root
        );
    })?;
    printed
}
