//! sonorient: the orientation of a fixed linear hydrophone array from MUSIC bearings of a
//! GPS-tracked ship (Henclik, "Fixed passive array orientation estimation by bearing
//! analysis of moving acoustic source"). Angles, signs and formats: deploy/INTERFACE.md.
//!
//! The modules in the order the data flows, each importing only those above it:
//! - [`base`] (time, angles, geodesy, frames, fixes, small statistics, event names),
//!   [`config`] (typed, validated once), [`formats`] (WAV, NMEA, AIS), [`wire`] (the
//!   iceoryx2 layouts, importing nothing of the crate).
//! - [`dsp`]: pure stages (snapshot spectra, covariance, eigen, MUSIC); [`bearing`]: the
//!   chain, frames to bearings, with the snapshot gate.
//! - [`lines`]: lines found, not configured (`bearing.frequencies_hz = "auto"`): the
//!   LOFAR spectrum, the line tracker, and the bearing chain per line.
//! - [`orientation`]: one `Estimator` trait; the `paper` and `sine` methods as siblings.
//! - [`pipeline`]: the one driver (fix gate, chain, estimator, outputs to a `Sink`);
//!   [`ships`]: ships of opportunity (per-MMSI tracks through the same fix gate, lever
//!   arms from AIS dimensions, report rates, the Doppler test tying a line to a ship);
//!   [`traffic`]: the orientation from ships of opportunity (lines tied to ships by
//!   their Doppler, a sine fit per ship, one orientation and clock offset for all).
//! - [`simulate`]: calibration runs from physics (every sensor, the ship in 3-D).
//! - [`sources`]: WAV + NMEA, the bench's generated scene, iceoryx2; [`record`]: the
//!   recorder and its recordings (a source too).
//! - [`live`]: the daemon (iceoryx2 ingest on its thread, tokio, publishing, journal);
//!   [`clients`]: programs beside it (the player of `simulate --live`, `watch`);
//!   [`web`]: the live page, a server beside the daemon reading its outputs.
//! - [`report`] (SVG figures), [`replay`], [`benchmark`], [`evaluate`] (accuracy on
//!   randomised time-domain scenes), [`demo`], [`demo_live`]: the jobs; [`cli`]: the
//!   commands of the binary, each with its printing.

pub mod base;
pub mod bearing;
pub mod benchmark;
pub mod cli;
pub mod clients;
pub mod config;
pub mod demo;
pub mod demo_live;
pub mod dsp;
pub mod evaluate;
pub mod formats;
pub mod lines;
pub mod live;
pub mod orientation;
pub mod pipeline;
pub mod record;
pub mod replay;
pub mod report;
pub mod ships;
pub mod simulate;
pub mod sources;
pub mod traffic;
pub mod web;
pub mod wire;
