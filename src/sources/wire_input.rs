//! The wire messages (as iceoryx2 delivers them and a recording keeps them) as pipeline
//! inputs: the layout check here, every other check in the pipeline.

use crate::base::fix::Fix;
use crate::base::frame::FrameView;
use crate::pipeline::{Arrival, FrameInput};
use crate::wire::{SonorientFrameHeader, SonorientGpsFix, LAYOUT_VERSION};

/// A frame message: its header, its payload, iceoryx2's id of its publisher.
pub fn frame_arrival<'a>(
    header: &SonorientFrameHeader,
    payload: &'a [f32],
    publisher: u128,
) -> Arrival<'a> {
    if header.layout_version != LAYOUT_VERSION {
        return Arrival::MalformedFrame {
            publisher,
            sequence: header.sequence,
            timestamp_ns: header.timestamp_ns,
        };
    }
    Arrival::Frame(FrameInput {
        view: FrameView {
            timestamp_ns: header.timestamp_ns,
            sample_rate_hz: header.sample_rate_hz,
            channels: header.channels as usize,
            first_channel: 0,
            samples_per_channel: header.samples_per_channel as usize,
            samples: payload,
        },
        publisher,
        sequence: header.sequence,
    })
}

/// A fix message.
pub fn fix_arrival(fix: &SonorientGpsFix) -> Arrival<'static> {
    let domain = Fix::from(fix);
    if fix.layout_version != LAYOUT_VERSION {
        return Arrival::MalformedFix(domain);
    }
    Arrival::Fix(domain)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::{check_frame, FrameRejection};

    /// The wire checks of a frame, the layout here and the rest in the pipeline, in the
    /// daemon's order.
    fn check(
        header: &SonorientFrameHeader,
        payload: &[f32],
        channels: usize,
    ) -> Result<(), FrameRejection> {
        match frame_arrival(header, payload, 1) {
            Arrival::Frame(f) => check_frame(&f.view, channels),
            _ => Err(FrameRejection::Malformed),
        }
    }

    #[test]
    fn frame_headers_are_checked_by_reason() {
        let payload = vec![0f32; 2048];
        let good = SonorientFrameHeader {
            channels: 8,
            samples_per_channel: 256,
            sample_rate_hz: 2048.0,
            ..Default::default()
        };
        assert_eq!(check(&good, &payload, 8), Ok(()));
        let bad_layout = SonorientFrameHeader {
            layout_version: 2,
            ..good
        };
        assert_eq!(
            check(&bad_layout, &payload, 8),
            Err(FrameRejection::Malformed)
        );
        assert_eq!(
            check(&good, &payload[..2047], 8),
            Err(FrameRejection::Malformed)
        );
        assert_eq!(check(&good, &[], 8), Err(FrameRejection::Empty));
        let no_samples = SonorientFrameHeader {
            samples_per_channel: 0,
            ..good
        };
        assert_eq!(check(&no_samples, &payload, 8), Err(FrameRejection::Empty));
        assert_eq!(check(&good, &payload, 16), Err(FrameRejection::Channels));
        let nan_rate = SonorientFrameHeader {
            sample_rate_hz: f64::NAN,
            ..good
        };
        assert_eq!(
            check(&nan_rate, &payload, 8),
            Err(FrameRejection::SampleRate)
        );
        // Overflowing channels x samples is a mismatch, not a panic.
        let huge = SonorientFrameHeader {
            channels: u32::MAX,
            samples_per_channel: u32::MAX,
            ..good
        };
        assert!(check(&huge, &payload, 8).is_err());
    }

    #[test]
    fn a_fix_of_an_unknown_layout_is_malformed() {
        let fix = SonorientGpsFix {
            layout_version: LAYOUT_VERSION,
            quality: 1,
            timestamp_ns: 0,
            latitude_deg: 54.6,
            longitude_deg: 18.8,
            hdop: f32::NAN,
            source_id: 0,
        };
        assert!(matches!(fix_arrival(&fix), Arrival::Fix(_)));
        let bad = SonorientGpsFix {
            layout_version: 2,
            ..fix
        };
        assert!(matches!(fix_arrival(&bad), Arrival::MalformedFix(_)));
    }
}
