//! The live service around the pure engine (`engine`: frames and fixes in, bearings and
//! estimates out, no transport): iceoryx2 ingest on its own thread, tokio for signals,
//! publishing and status (`daemon`, `ingest`, `publish`), GPS glitch rejection
//! (`fix_filter`), the pair journal (`journal`), the acquisition/GPS player of `simulate
//! --live` (`player`) and the live readout (`watch`).

pub mod convert;
pub mod daemon;
pub mod ingest;
pub mod journal;
pub mod latency;
pub mod publish;

#[cfg(test)]
mod tests;
