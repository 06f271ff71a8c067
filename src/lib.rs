//! sonorient: the orientation of a fixed linear hydrophone array from MUSIC bearings of a
//! GPS-tracked ship (Henclik, "Fixed passive array orientation estimation by bearing
//! analysis of moving acoustic source"). Angles, signs and formats: deploy/INTERFACE.md.
//!
//! Module map:
//! - [`config`]: the typed, validated config file.
//! - [`frame`]: a borrowed block of channel-major samples.
//! - [`wav`]: WAV recordings read as frames.
//! - [`track`]: GPS fixes from NMEA 0183 and back; [`geo`]: WGS84 ECEF/ENU.
//! - [`dsp`]: pure DSP stages (snapshot spectra, covariance, MUSIC).
//! - [`bearing`]: frames to bearings, one per update window and frequency.
//! - [`orientation`]: pairing of fixes with bearings and the paper's estimator.
//! - [`pipeline`]: the one driver (fix gate, bearing chain, estimator, a sink for outputs);
//!   [`sources`]: WAV + NMEA, recordings, the bench's generated scene, iceoryx2.
//! - [`live`]: the daemon around the pipeline (iceoryx2, tokio).
//! - [`wire`]: the iceoryx2 message types (INTERFACE.md section 6), as in deploy/include/sonorient.h.
//! - [`simulate`]: synthetic calibration runs (WAV, NMEA, truth).
//! - [`replay`]: the pipeline on a WAV + NMEA or a recording; [`demo`]: simulate then replay.
//! - [`report`]: `replay --report`: SVG pictures of a run (track, bearings, Delta surface, residuals) and report.json.
//! - [`record`]: recordings of the live inputs (replayed bit-exactly by `replay::recording`).
//! - [`demo_live`]: the demo as the live pipeline (daemon, player, iceoryx2).
//! - [`benchmark`]: `sonorient bench`, throughput and stage times of the chain.
//! - [`cli`]: the commands of the binary, each with its printing.
//! - [`time`]: UTC nanosecond timestamps (INTERFACE.md section 3).

pub mod base;
pub mod bearing;
pub mod benchmark;
pub mod cli;
pub mod clients;
pub mod config;
pub mod demo;
pub mod demo_live;
pub mod dsp;
pub mod formats;
pub mod live;
pub mod orientation;
pub mod pipeline;
pub mod record;
pub mod replay;
pub mod report;
pub mod simulate;
pub mod sources;
pub mod wire;
