//! `sonorient simulate`: a calibration run written to files, or played live over iceoryx2
//! as the acquisition process and the GPS forwarder.

use std::path::Path;

use super::progress::Progress;
use super::CliError;
use crate::clients::player::PlayOptions;
use crate::config::Config;
use crate::simulate::{SampleFormat, Scenario};

/// Writes frames.wav (in `format`), track.nmea and truth.json into `out`, the emission
/// times solved exactly every `knot_samples` samples (1: every sample).
pub fn to_files(
    config: &Config,
    scenario: &Scenario,
    format: SampleFormat,
    knot_samples: usize,
    out: &Path,
) -> Result<(), CliError> {
    let progress = Progress::new("simulate");
    let summary = crate::simulate::simulate_with_knots(
        config,
        scenario,
        out,
        format,
        knot_samples,
        &mut |d, t| progress.tick(d, t),
    )?;
    progress.finish();
    if summary.clipped_samples > 0 {
        crate::note!(
            "sonorient simulate: {} samples outside [-1, 1) clipped to the PCM range; \
             lower the tonals' snr_db_at_1km or noise_rms, or write float32",
            summary.clipped_samples
        );
    }
    let t = &summary.truth;
    super::print_stdout(&format!(
        "wrote {}, {} and {}: {:.0} s at {} Hz, {} channels, {} fixes; \
         truth: orientation {:+.2} deg, eta {:.4}, clock offset {:.2} s; \
         replay with --start {}\n",
        summary.frames_path.display(),
        summary.track_path.display(),
        summary.truth_path.display(),
        t.duration_s,
        t.sample_rate_hz,
        t.channels,
        t.fixes,
        t.orientation_deg,
        t.eta,
        t.clock_offset_s,
        t.start_utc
    ))?;
    if let Some(ais) = &summary.ais_path {
        super::print_stdout(&format!(
            "wrote {}: {} AIS position reports of {} ships; replay with --ais {}\n",
            ais.display(),
            t.ais_reports,
            t.scenario.ais_ships.len(),
            ais.display()
        ))?;
    }
    Ok(())
}

/// Plays the run over iceoryx2; with `truth_dir`, writes its truth.json there.
pub fn live(
    config: &Config,
    scenario: &Scenario,
    options: &PlayOptions,
    truth_dir: Option<&Path>,
) -> Result<(), CliError> {
    if options.ais_to.is_none() && !scenario.ais_ships.is_empty() {
        super::print_stderr(&format!(
            "note: ais.udp_listen is \"\" in the config: the AIS of the scenario's {} ships is \
             not sent\n",
            scenario.ais_ships.len()
        ));
    }
    let progress = Progress::new("live");
    let report =
        crate::clients::player::play_with_progress(config, scenario, options, &mut |d, t| {
            progress.tick(d, t)
        })?;
    progress.finish();
    let truth_path = match truth_dir {
        Some(dir) => Some(crate::clients::player::write_truth(dir, &report.truth)?),
        None => None,
    };
    super::print_stdout(&format!(
        "played {} frames ({} samples per channel) on {} and {} fixes on {}{}{}\n",
        report.frames,
        report.samples_per_channel,
        config.live.service("frames"),
        report.fixes,
        config.live.service("gps"),
        match options.ais_to {
            Some(a) if report.ais_messages > 0 => {
                format!("; {} AIS messages to {a}", report.ais_messages)
            }
            _ => String::new(),
        },
        truth_path
            .map(|p| format!("; wrote {}", p.display()))
            .unwrap_or_default()
    ))
}
