//! `sonorient replay`: a WAV with its NMEA log, or a recording directory, through the
//! chain; then one path for both: the `--report` pictures, and `--json` or the summary.

use std::fmt::Write;
use std::path::PathBuf;

use super::input::Recorded;
use super::progress::Progress;
use super::summary::estimate_lines;
use super::CliError;
use crate::config::Config;
use crate::replay::recording::{RecordingReplayOptions, RecordingReplayReport};
use crate::replay::ReplayReport;
use crate::report::ReportData;

/// Where a replay's results go besides stdout.
#[derive(Debug, Clone, Default)]
pub struct ReplayOutputs {
    /// One JSON object on stdout instead of the summary.
    pub json: bool,
    /// The pictures of the run (`--report DIR`).
    pub report: Option<PathBuf>,
    /// Every bearing, one JSON object a line (`--bearings FILE`, recordings only).
    pub bearings: Option<PathBuf>,
}

/// The report of either replay form (boxed: the two differ much in size).
enum Replayed {
    Wav(Box<ReplayReport>),
    Recording(Box<RecordingReplayReport>),
}

pub fn run(config: &Config, input: Recorded, outputs: &ReplayOutputs) -> Result<(), CliError> {
    let progress = Progress::new("replay");
    let (replayed, data) = replay(config, input, outputs, &mut |d, t| progress.tick(d, t))?;
    progress.finish();
    if let (Some(dir), Some(data)) = (&outputs.report, &data) {
        write_report(dir, data)?;
    }
    if outputs.json {
        match &replayed {
            Replayed::Wav(r) => super::print_json(&WithWarnings::of(r.as_ref(), &r.estimate)),
            Replayed::Recording(r) => super::print_json(&WithWarnings::of(r.as_ref(), &r.estimate)),
        }
    } else {
        let frequencies_hz = &config.bearing.frequencies_hz;
        super::print_stdout(&match &replayed {
            Replayed::Wav(r) => wav_summary(r, frequencies_hz),
            Replayed::Recording(r) => recording_summary(r, frequencies_hz),
        })
    }
}

/// A report's JSON with the estimate's warnings at the end: `"warnings": []` for a sound
/// estimate, else `[{"code": ..., "message": ...}]` (INTERFACE.md's codes).
#[derive(serde::Serialize)]
struct WithWarnings<'a, T: serde::Serialize> {
    #[serde(flatten)]
    report: &'a T,
    warnings: Vec<crate::orientation::warnings::Warning>,
}

impl<'a, T: serde::Serialize> WithWarnings<'a, T> {
    fn of(report: &'a T, estimate: &crate::orientation::Estimate) -> Self {
        WithWarnings {
            report,
            warnings: crate::orientation::warnings::warnings(estimate),
        }
    }
}

/// Runs the replay; with `--report`, also collects what the pictures draw.
fn replay(
    config: &Config,
    input: Recorded,
    outputs: &ReplayOutputs,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<(Replayed, Option<ReportData>), CliError> {
    let pictures = outputs.report.is_some();
    Ok(match input {
        Recorded::Wav(input) => {
            if let Some(file) = &outputs.bearings {
                return Err(CliError::Flags(format!(
                    "--bearings {} needs --recording (a WAV replay does not write bearings)",
                    file.display()
                )));
            }
            if pictures {
                let (r, data) = crate::replay::replay_for_report(config, &input, progress)?;
                (Replayed::Wav(Box::new(r)), Some(data))
            } else {
                let r = crate::replay::replay(config, &input, progress)?;
                (Replayed::Wav(Box::new(r)), None)
            }
        }
        Recorded::Recording(dir) => {
            let options = RecordingReplayOptions {
                bearings: outputs.bearings.clone(),
            };
            if pictures {
                let (r, data) = crate::replay::recording::replay_recording_for_report(
                    config, &dir, &options, progress,
                )?;
                (Replayed::Recording(Box::new(r)), Some(data))
            } else {
                let r =
                    crate::replay::recording::replay_recording(config, &dir, &options, progress)?;
                (Replayed::Recording(Box::new(r)), None)
            }
        }
    })
}

/// Writes a `--report` directory and says where on stderr (stdout may be `--json`).
fn write_report(dir: &std::path::Path, data: &ReportData) -> Result<(), CliError> {
    crate::report::write_report(dir, data)?;
    crate::note!(
        "sonorient replay: report written to {} (track.svg, bearings.svg, surface.svg, \
         residuals.svg, report.json)",
        dir.display()
    );
    Ok(())
}

/// The summary of a WAV replay, for a person.
pub fn wav_summary(report: &ReplayReport, frequencies_hz: &[f64]) -> String {
    let r = &report.recording;
    let n = &report.nmea;
    let p = &report.pairing;
    let g = &report.fix_gate;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "recording  {} ({}, {} ch, {} Hz, {:.1} s from {})",
        r.wav.display(),
        r.format,
        r.channels,
        r.sample_rate_hz,
        r.duration_s,
        r.start_utc
    );
    let _ = writeln!(
        s,
        "data       {} frames, {} bearings, {} fixes ({} NMEA lines)",
        report.frames, report.bearings, report.fixes, n.lines
    );
    let _ = writeln!(
        s,
        "skipped    {} NMEA lines (bad checksum {}, unparsable {}), {} frames; fixes refused \
         by the gate: {} (quality {}, backwards or repeated {}, too fast {}, out of range {}), \
         {} more out of order or duplicate in the estimator",
        n.bad_checksum + n.unparsable + n.no_date + n.invalid_quality,
        n.bad_checksum,
        n.unparsable,
        report.bearing_stats.frames_dropped,
        g.quality + g.backwards + g.speed + g.range + g.malformed,
        g.quality,
        g.backwards,
        g.speed,
        g.range,
        p.fixes_out_of_order + p.fixes_duplicate + p.fixes_invalid,
    );
    let found = &report.bearing_stats.sources_found;
    let _ = writeln!(
        s,
        "music      bearings by the sources MUSIC found (bearing.sources): {}",
        found
            .iter()
            .enumerate()
            .map(|(k, n)| format!("{k}: {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    s + &estimate_lines(&report.estimate, Some(p), frequencies_hz)
}

/// The summary of a recording's replay, for a person.
pub fn recording_summary(r: &RecordingReplayReport, frequencies_hz: &[f64]) -> String {
    let rec = &r.recording;
    let i = &r.ingest;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "recording  {} ({} chunks, {:?} ch, {:?} Hz, {:.1} s from {}{})",
        rec.dir.display(),
        rec.chunks,
        rec.channels,
        rec.sample_rates_hz,
        rec.duration_s,
        rec.start_utc,
        if rec.complete { "" } else { ", not finalised" }
    );
    let _ = writeln!(
        s,
        "data       {} frames ({} lost, {} skipped by the recorder), {} bearings, {} fixes \
         from {}",
        r.frames, rec.frames_lost, rec.frames_skipped, r.bearings, r.fixes, rec.fixes_from
    );
    let rejected_frames = i.frames_rejected_channels
        + i.frames_rejected_sample_rate
        + i.frames_rejected_non_finite
        + i.frames_rejected_empty
        + i.frames_rejected_malformed;
    let rejected_fixes = i.fixes_rejected_quality
        + i.fixes_rejected_range
        + i.fixes_rejected_backwards
        + i.fixes_rejected_speed
        + i.fixes_rejected_malformed;
    let _ = writeln!(
        s,
        "engine     {} frames and {} fixes accepted, {rejected_frames} frames and \
         {rejected_fixes} fixes rejected, {} sequence gaps, {} stream restarts",
        i.frames, i.fixes, i.sequence_gaps, i.stream_restarts
    );
    s + &estimate_lines(&r.estimate, Some(&r.pairing), frequencies_hz)
}
