//! Interleaved WAV samples to channel-major f32, for a consecutive run of the channels.
//!
//! Two passes over tiles of [`TILE_FRAMES`] frames: first each frame's run of channels,
//! contiguous in the file, is converted into one row of the tile (contiguous bytes to
//! contiguous f32, a loop the compiler vectorises), then the tile, which sits in L1, is
//! written out a channel at a time. Read straight across the frames, every sample of a
//! channel would be a load a whole frame (up to kilobytes) from the last, and the
//! channels' outputs would all fall in the same cache set (n * 4 bytes apart).

use std::ops::Range;

/// Frames per tile: each channel's output of a tile is one 64-byte cache line of f32.
pub const TILE_FRAMES: usize = 16;
/// Channels per tile (a wider run is done in groups): 4 KiB of tile, well inside L1.
const TILE_CHANNELS: usize = 64;

/// Samples of 16-bit PCM, scaled by 2^-15 (exact in f32).
#[inline(always)]
pub fn pcm16(b: [u8; 2]) -> f32 {
    f32::from(i16::from_le_bytes(b)) * (1.0 / 32768.0)
}

/// Samples of 24-bit PCM, sign-extended from the top byte and scaled by 2^-23 (exact).
#[inline(always)]
pub fn pcm24(b: [u8; 3]) -> f32 {
    let v = i32::from_le_bytes([0, b[0], b[1], b[2]]) >> 8;
    v as f32 * (1.0 / 8_388_608.0)
}

/// Samples of 32-bit PCM, rounded to f32 then scaled by 2^-31: values within 64 of
/// i32::MAX round to 1.0.
#[inline(always)]
pub fn pcm32(b: [u8; 4]) -> f32 {
    i32::from_le_bytes(b) as f32 * (1.0 / 2_147_483_648.0)
}

/// Samples of 32-bit float, as they are.
#[inline(always)]
pub fn float32(b: [u8; 4]) -> f32 {
    f32::from_le_bytes(b)
}

/// Writes channels `held` of `n` interleaved frames of `channels` `B`-byte samples to
/// `out`, channel-major: sample s of channel held.start + j at j * n + s. Writes nothing
/// when `bytes` or `out` is too short or `held` is not within the frame (the caller
/// checked both).
pub fn deinterleave<const B: usize>(
    bytes: &[u8],
    n: usize,
    channels: usize,
    held: Range<usize>,
    out: &mut [f32],
    convert: impl Fn([u8; B]) -> f32,
) {
    let stride = B * channels;
    let count = held.len();
    if held.end > channels || bytes.len() < n * stride || out.len() < n * count {
        return;
    }
    let mut tile = [0f32; TILE_FRAMES * TILE_CHANNELS];
    for g0 in (0..count).step_by(TILE_CHANNELS) {
        let width = TILE_CHANNELS.min(count - g0);
        let column = (held.start + g0) * B;
        let mut s0 = 0;
        while s0 < n {
            let frames = TILE_FRAMES.min(n - s0);
            for k in 0..frames {
                let row = &bytes[(s0 + k) * stride + column..][..width * B];
                let dst = &mut tile[k * TILE_CHANNELS..][..width];
                convert_row(row, dst, &convert);
            }
            for j in 0..width {
                let dst = &mut out[(g0 + j) * n + s0..][..frames];
                for (k, d) in dst.iter_mut().enumerate() {
                    *d = tile[k * TILE_CHANNELS + j];
                }
            }
            s0 += frames;
        }
    }
}

/// Lanes converted together: fixed-size groups compile to vector loads, where a loop
/// over the row's length became a call to memmove per row (a third of the decoding).
const LANES: usize = 8;

/// `row` of `B`-byte samples into `dst` (as many as both hold).
#[inline(always)]
fn convert_row<const B: usize>(row: &[u8], dst: &mut [f32], convert: &impl Fn([u8; B]) -> f32) {
    let mut groups = dst.chunks_exact_mut(LANES);
    let mut sources = row.chunks_exact(LANES * B);
    for (d, b) in (&mut groups).zip(&mut sources) {
        for (l, v) in d.iter_mut().enumerate() {
            let mut s = [0u8; B];
            s.copy_from_slice(&b[l * B..(l + 1) * B]);
            *v = convert(s);
        }
    }
    let rest = groups.into_remainder();
    for (v, b) in rest.iter_mut().zip(sources.remainder().chunks_exact(B)) {
        let mut s = [0u8; B];
        s.copy_from_slice(b);
        *v = convert(s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against the definition, sample by sample: every run of channels of frame counts
    /// around the tile sizes, wider than a tile group too.
    #[test]
    fn every_run_of_channels_is_the_samples_taken_one_by_one() {
        for (channels, n) in [(3, 1), (3, 17), (64, 1024), (70, 33), (130, 16)] {
            let bytes: Vec<u8> = (0..channels * n * 2)
                .map(|i| (i * 7919 % 251) as u8)
                .collect();
            for held in [0..channels, 1..channels, 0..1, channels / 2..channels - 1] {
                let count = held.len();
                let mut out = vec![f32::NAN; n * count];
                deinterleave::<2>(&bytes, n, channels, held.clone(), &mut out, pcm16);
                for j in 0..count {
                    for s in 0..n {
                        let at = (s * channels + held.start + j) * 2;
                        let want = pcm16([bytes[at], bytes[at + 1]]);
                        assert_eq!(
                            out[j * n + s].to_bits(),
                            want.to_bits(),
                            "{channels} ch, {n} frames, {held:?}: channel {j} sample {s}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_conversions_scale_by_the_sample_width() {
        assert_eq!(pcm16(i16::MIN.to_le_bytes()), -1.0);
        assert_eq!(pcm16(16384i16.to_le_bytes()), 0.5);
        assert_eq!(pcm24([0x00, 0x00, 0x80]), -1.0);
        assert_eq!(pcm24([0xff, 0xff, 0xff]), -1.0 / 8_388_608.0);
        assert_eq!(pcm24([0x00, 0x00, 0x40]), 0.5);
        assert_eq!(pcm32(i32::MIN.to_le_bytes()), -1.0);
        assert_eq!(pcm32(i32::MAX.to_le_bytes()), 1.0);
        assert_eq!(float32(0.25f32.to_le_bytes()), 0.25);
    }

    /// Short inputs and a run outside the frame write nothing (and do not panic).
    #[test]
    fn short_buffers_and_a_run_past_the_frame_write_nothing() {
        let bytes = vec![1u8; 4 * 3 * 8];
        let mut out = vec![7.0f32; 3 * 8];
        deinterleave::<4>(&bytes[..10], 8, 3, 0..3, &mut out, float32);
        deinterleave::<4>(&bytes, 8, 3, 2..4, &mut out, float32);
        deinterleave::<4>(&bytes, 8, 3, 0..3, &mut out[..5], float32);
        assert!(out.iter().all(|&v| v == 7.0));
    }
}
