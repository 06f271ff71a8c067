//! A block of hydrophone samples as it arrives from acquisition or a recording.

/// A borrowed frame of `channels` x `samples_per_channel` samples, channel-major (sample s
/// of the k-th channel held is `samples[k * samples_per_channel + s]`), as on the wire
/// (INTERFACE.md section 6). Borrowed so that the live path can process an iceoryx2
/// sample in place.
///
/// A frame may hold a consecutive run of its channels only, from `first_channel`: a
/// replay decodes the subarray's channels and no others. A frame from the wire or a
/// recording holds them all (`first_channel` 0).
#[derive(Debug, Clone, Copy)]
pub struct FrameView<'a> {
    /// UTC ns of the first sample.
    pub timestamp_ns: i64,
    pub sample_rate_hz: f64,
    /// Channels of the frame as acquired (the array's, `array.channels`).
    pub channels: usize,
    /// The first channel `samples` holds.
    pub first_channel: usize,
    pub samples_per_channel: usize,
    pub samples: &'a [f32],
}

impl<'a> FrameView<'a> {
    /// The channels `samples` holds, if it holds whole channels within the frame's.
    pub fn held_channels(&self) -> Option<std::ops::Range<usize>> {
        let spc = self.samples_per_channel;
        if spc == 0 || !self.samples.len().is_multiple_of(spc) {
            return None;
        }
        let end = self.first_channel.checked_add(self.samples.len() / spc)?;
        (end <= self.channels).then_some(self.first_channel..end)
    }

    /// The samples of channel `c`, if the frame holds it.
    pub fn channel(&self, c: usize) -> Option<&'a [f32]> {
        let k = c.checked_sub(self.first_channel)?;
        let spc = self.samples_per_channel;
        let start = k.checked_mul(spc)?;
        self.samples.get(start..start.checked_add(spc)?)
    }
}
