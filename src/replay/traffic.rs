//! `sonorient replay --wav F --start T --ais LOG [--gps NMEA]`: the orientation from ships
//! of opportunity on a recording. The frames go through the line chain (`lines`: LOFAR
//! finds the lines, MUSIC gives each its bearings), the AIS log's positions and statics
//! (and the GPS ship's fixes, if any) into the fleet, each entering before the first frame
//! that ends after it, as they would arrive live; the traffic estimator ties lines to
//! ships and fits them (`traffic`). No tonal is configured.

use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;

use crate::base::frame::FrameView;
use crate::base::time::{format_rfc3339_ns, sample_time_ns};
use crate::config::Config;
use crate::formats::ais::{read_ais_file, AisPosition, AisStats};
use crate::formats::nmea::read::{read_nmea_file, NmeaStats};
use crate::lines::{LineBearingStats, LineBearings};
use crate::pipeline::{FrameInput, Refine};
use crate::ships::{FleetStats, OffsetOrigin, ShipClass};
use crate::sources::ns_since;
use crate::sources::wav_nmea::{open_wav, ReplayError};
use crate::traffic::{Association, DiscardTraffic, TrafficDriver, TrafficEstimate, TrafficStats};

/// Samples per channel read at a time.
const READ_BLOCK: usize = 1024;

/// What a traffic replay reads.
#[derive(Debug, Clone)]
pub struct TrafficInput {
    pub wav: PathBuf,
    /// UTC ns of the WAV's first sample.
    pub start_ns: i64,
    pub ais: PathBuf,
    /// A ship with its own GPS (a calibration ship) beside the traffic, if any.
    pub gps: Option<PathBuf>,
}

/// One line as the replay saw it.
#[derive(Debug, Clone, Serialize)]
pub struct LineSummary {
    pub line: u32,
    pub frequency_hz: f64,
    pub association: Association,
}

/// One ship as the replay saw it.
#[derive(Debug, Clone, Serialize)]
pub struct ShipSummary {
    pub mmsi: u32,
    pub name: Option<String>,
    pub class: ShipClass,
    pub reports: u64,
    pub median_interval_s: Option<u32>,
    pub gaps: u64,
    pub source_offset_m: [f64; 2],
    pub source_offset_from: OffsetOrigin,
}

/// Where a traffic replay's time went, ns (`sonorient bench --traffic` reports it).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct TrafficTiming {
    /// Reading the WAV's blocks (the subarray's channels decoded).
    pub read_ns: u64,
    /// The line chain: LOFAR, the tracker, MUSIC per line.
    pub chain_ns: u64,
    /// Reports, frame times and line bearings into the traffic estimator, with the
    /// associations and the ships' fits they bring.
    pub estimator_ns: u64,
    /// The estimate at the end.
    pub estimate_ns: u64,
    /// The whole replay, opening and reading the AIS log included.
    pub wall_ns: u64,
}

/// The outcome of a traffic replay.
#[derive(Debug, Clone, Serialize)]
pub struct TrafficReport {
    pub estimate: Option<TrafficEstimate>,
    pub frames: u64,
    pub duration_s: f64,
    pub start_utc: String,
    pub lines: Vec<LineSummary>,
    pub ships: Vec<ShipSummary>,
    pub ais: AisStats,
    pub nmea: Option<NmeaStats>,
    pub fleet: FleetStats,
    pub traffic: TrafficStats,
    pub chain: LineBearingStats,
    /// AIS positions of MMSI 0 (no ship's), left out.
    pub reports_mmsi_zero: u64,
    /// Positions and fixes of times after the recording's end, not fed.
    pub reports_after_end: u64,
    pub timing: TrafficTiming,
}

/// Replays `input`; `progress(done, total)` in samples per channel.
pub fn replay_traffic(
    config: &Config,
    input: &TrafficInput,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<TrafficReport, ReplayError> {
    let started = Instant::now();
    let mut timing = TrafficTiming::default();
    let mut wav = open_wav(config, &input.wav)?;
    let rate = wav.sample_rate_hz();
    // The chain is built by the driver at the first frame: a rate it refuses is the
    // file's, and said here with the file's name.
    LineBearings::new(&config.array, &config.bearing, rate).map_err(|source| {
        ReplayError::Lines {
            wav: input.wav.clone(),
            sample_rate_hz: rate,
            source,
        }
    })?;
    let mut driver = TrafficDriver::new(config)?;
    driver.set_refine(Refine::AtEnd);
    let ais = read_ais_file(&input.ais)?;
    for s in &ais.statics {
        driver.on_ais_static(s);
    }
    let mut positions: Vec<&AisPosition> = ais.positions.iter().collect();
    positions.sort_by_key(|p| p.timestamp_ns);
    let (mut gps_fixes, nmea) = match &input.gps {
        Some(path) => {
            let log = read_nmea_file(path)?;
            (log.fixes, Some(log.stats))
        }
        None => (Vec::new(), None),
    };
    // In time order, as positions: one fix stamped ahead must not hold back the rest.
    gps_fixes.sort_by_key(|f| f.timestamp_ns);
    let (mut next_position, mut next_fix) = (0, 0);
    let held = config.array.first_channel..config.array.first_channel + config.array.sensors;
    let total = wav.samples_per_channel();
    let (mut done, mut frames) = (0u64, 0u64);
    let mut buffer = Vec::new();
    let mut sink = DiscardTraffic;
    loop {
        let at = Instant::now();
        let n = wav.read_channels(READ_BLOCK, held.clone(), &mut buffer)?;
        timing.read_ns += ns_since(at);
        if n == 0 {
            break;
        }
        let timestamp_ns = sample_time_ns(input.start_ns, done, rate);
        let end_ns = sample_time_ns(input.start_ns, done + n as u64, rate);
        let at = Instant::now();
        // Reports and fixes of times before the frame's end enter first.
        while let Some(p) = positions
            .get(next_position)
            .filter(|p| p.timestamp_ns < end_ns)
        {
            driver.on_ais_position(p);
            next_position += 1;
        }
        while let Some(f) = gps_fixes.get(next_fix).filter(|f| f.timestamp_ns < end_ns) {
            driver.on_fix(f);
            next_fix += 1;
        }
        timing.estimator_ns += ns_since(at);
        let frame = FrameInput {
            view: FrameView {
                timestamp_ns,
                sample_rate_hz: rate,
                channels: wav.channels(),
                first_channel: held.start,
                samples_per_channel: n,
                samples: &buffer,
            },
            publisher: 0,
            sequence: frames,
        };
        // A frame the chain refuses is counted (`chain.frames_dropped`).
        driver.on_frame(&frame, &mut sink);
        done += n as u64;
        frames += 1;
        progress(done, total);
    }
    // Reports of times after the recording's last frame: never fed.
    let after_end = (positions.len() - next_position + gps_fixes.len() - next_fix) as u64;
    let at = Instant::now();
    driver.finish(&mut sink);
    timing.estimate_ns = ns_since(at);
    // The chain's and the estimator's shares of the frames, as the driver timed them.
    let (chain_ns, estimator_ns) = driver.frame_times_ns();
    timing.chain_ns = chain_ns;
    timing.estimator_ns += estimator_ns;
    let estimate = driver.estimate().cloned();
    let estimator = driver.estimator();
    let fleet = estimator.fleet();
    let ships = fleet
        .ships()
        .iter()
        .map(|s| {
            // A ship with its own GPS is fitted with `orientation.source_offset_m`.
            let (offset, from) = match s.class {
                ShipClass::Gps => (config.orientation.source_offset_m, OffsetOrigin::Configured),
                _ => s.source_offset_m(fleet.config()),
            };
            ShipSummary {
                mmsi: s.mmsi,
                name: s.name.clone(),
                class: s.class,
                reports: s.reports.reports,
                median_interval_s: s.reports.median_interval_s(),
                gaps: s.reports.gaps,
                source_offset_m: offset,
                source_offset_from: from,
            }
        })
        .collect();
    Ok(TrafficReport {
        estimate,
        frames,
        duration_s: total as f64 / rate,
        start_utc: format_rfc3339_ns(input.start_ns),
        lines: estimator
            .associations()
            .map(|(line, frequency_hz, association)| LineSummary {
                line,
                frequency_hz,
                association,
            })
            .collect(),
        ships,
        ais: ais.stats,
        nmea,
        fleet: *fleet.stats(),
        traffic: *estimator.stats(),
        chain: driver
            .chain()
            .map(|c| c.stats().clone())
            .unwrap_or_default(),
        reports_mmsi_zero: driver.ais_counts().positions_mmsi_zero,
        reports_after_end: after_end,
        timing: TrafficTiming {
            wall_ns: ns_since(started),
            ..timing
        },
    })
}
