//! The live daemon around the pipeline (`crate::pipeline`: frames and fixes in, bearings
//! and estimates out through a sink, no transport): the iceoryx2 source feeding it on its
//! own thread (`ingest`, with the AIS input of traffic mode in `ais_input`), tokio for signals, publishing and status (`daemon`, `publish`),
//! the wire conversions (`convert`), the pair journal (`journal`) and the latency window
//! (`latency`).

pub mod ais_input;
pub mod convert;
pub mod daemon;
pub mod ingest;
pub mod journal;
pub mod latency;
pub mod publish;
pub mod service_lock;

#[cfg(test)]
mod tests;
