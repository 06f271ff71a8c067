//! A block of hydrophone samples as it arrives from acquisition or a recording.

/// A borrowed frame: `channels` x `samples_per_channel` samples, channel-major (sample s
/// of channel c is `samples[c * samples_per_channel + s]`), as on the wire (INTERFACE.md
/// section 6). Borrowed so that the live path can process an iceoryx2 sample in place.
#[derive(Debug, Clone, Copy)]
pub struct FrameView<'a> {
    /// UTC ns of the first sample.
    pub timestamp_ns: i64,
    pub sample_rate_hz: f64,
    pub channels: usize,
    pub samples_per_channel: usize,
    pub samples: &'a [f32],
}

impl<'a> FrameView<'a> {
    /// The samples of channel `c`.
    pub fn channel(&self, c: usize) -> &'a [f32] {
        &self.samples[c * self.samples_per_channel..(c + 1) * self.samples_per_channel]
    }
}
