//! Sources: adapters that turn an input medium into frames and fixes in arrival order
//! for the pipeline: a WAV and its NMEA log (`wav_nmea`), the bench's generated scene
//! (`generated`), the iceoryx2 subscribers (`iceoryx2`, whose receive loop the daemon's
//! `live::ingest` and the recorder share); the wire messages as inputs (`wire_input`). A
//! recording directory is a source too (`record::source`, beside the format it reads).

pub mod generated;
pub mod iceoryx2;
pub mod wav_nmea;
pub mod wire_input;

use std::time::Instant;

use crate::pipeline::{Arrival, Pipeline, Sink};

/// Inputs in arrival order.
pub trait Source {
    type Error;
    /// The next input, None at the end. A frame borrows the source's buffer until the
    /// next call.
    fn next_arrival(&mut self) -> Result<Option<Arrival<'_>>, Self::Error>;
    /// (done, total) in the source's own unit, for a progress bar.
    fn progress(&self) -> (u64, u64);
}

/// What [`drive`] measured.
#[derive(Debug, Clone, Copy, Default)]
pub struct Driven {
    /// Wall time inside the pipeline (chain and estimator), ns.
    pub pipeline_ns: u64,
    /// Of which [`Pipeline::finish`]: under [`crate::pipeline::Refine::AtEnd`], the one
    /// refit of the whole run.
    pub finish_ns: u64,
}

/// Every input of `source` through `pipeline` to `sink`, then [`Pipeline::finish`];
/// `progress(done, total)` after every frame.
pub fn drive<S: Source + ?Sized>(
    source: &mut S,
    pipeline: &mut Pipeline,
    sink: &mut dyn Sink,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Driven, S::Error> {
    let mut driven = Driven::default();
    loop {
        let Some(arrival) = source.next_arrival()? else {
            break;
        };
        let frame = matches!(arrival, Arrival::Frame(_) | Arrival::MalformedFrame { .. });
        let t = Instant::now();
        pipeline.on_arrival(&arrival, sink);
        driven.pipeline_ns += ns_since(t);
        if frame {
            let (done, total) = source.progress();
            progress(done, total);
        }
    }
    let t = Instant::now();
    pipeline.finish(sink);
    driven.finish_ns = ns_since(t);
    driven.pipeline_ns += driven.finish_ns;
    Ok(driven)
}

pub fn ns_since(start: Instant) -> u64 {
    u64::try_from(start.elapsed().as_nanos()).unwrap_or(u64::MAX)
}
