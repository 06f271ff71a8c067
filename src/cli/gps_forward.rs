//! `sonorient gps-forward`: the input named by the flags, forwarded until SIGINT or
//! SIGTERM; then the counts (a summary on stderr, or `--json` on stdout).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use super::CliError;
use crate::clients::gps_forward::{forward, ForwardOptions, GpsInput};
use crate::config::Config;

/// The one input the flags name (clap makes sure there is exactly one).
pub fn input(
    gpsd: Option<String>,
    nmea_udp: Option<String>,
    nmea_tcp: Option<String>,
    serial: Option<PathBuf>,
    baud: Option<u32>,
) -> Result<GpsInput, CliError> {
    if let Some(g) = gpsd {
        return Ok(GpsInput::Gpsd(g));
    }
    if let Some(u) = nmea_udp {
        let address = u.parse().map_err(|e| {
            CliError::Flags(format!("--nmea-udp {u:?}: not an address and port ({e})"))
        })?;
        return Ok(GpsInput::NmeaUdp(address));
    }
    if let Some(t) = nmea_tcp {
        return Ok(GpsInput::NmeaTcp(t));
    }
    match (serial, baud) {
        (Some(path), Some(baud)) if baud > 0 => Ok(GpsInput::Serial { path, baud }),
        (Some(_), Some(_)) => Err(CliError::Flags("--baud: 0 is not a serial speed".into())),
        _ => Err(CliError::Flags(
            "one of --gpsd, --nmea-udp, --nmea-tcp or --serial with --baud N (N > 0)".into(),
        )),
    }
}

pub fn run(config: &Config, options: &ForwardOptions, json: bool) -> Result<(), CliError> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    // The signals on a thread of their own; the forwarder looks at the flag every 200 ms.
    std::thread::spawn(move || match super::wait_for_interrupt() {
        Ok(()) => flag.store(true, Ordering::Relaxed),
        // No handlers: SIGINT and SIGTERM then end the process the default way.
        Err(e) => tracing::warn!(
            event = crate::base::events::SIGNALS_UNAVAILABLE,
            error = %e,
            "the forwarder stops only by being killed; its counts will not be printed"
        ),
    });
    crate::note!(
        "forwarding fixes from {:?} to {}",
        options.input,
        config.live.service("gps")
    );
    let report = forward(config, options, &stop)?;
    if json {
        return super::print_json(&report);
    }
    crate::note!(
        "published {} fixes ({} not newer than the last, not sent again) over {} connections; \
         NMEA: {}; gpsd: {} lines, {} fixes, {} without a fix, {} unparsable, {} other reports",
        report.published,
        report.not_newer,
        report.connections,
        report.nmea,
        report.gpsd.lines,
        report.gpsd.fixes,
        report.gpsd.no_fix,
        report.gpsd.unparsable,
        report.gpsd.other
    );
    Ok(())
}
