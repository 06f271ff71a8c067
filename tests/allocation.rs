//! Issue 4's memory targets, measured with a counting global allocator: no heap
//! allocation per update once running, and heap use bounded by the configuration, not by
//! the length of the run. Counts are per thread (a test's own work), so the harness and
//! other tests in this binary cannot disturb them.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use sonorient::base::fix::LocalFix;
use sonorient::base::frame::FrameView;
use sonorient::bearing::{Bearing, BearingProcessor};
use sonorient::config::{Config, Method, Side};
use sonorient::lines::{LineBearing, LineBearings};
use sonorient::orientation::{Estimate, Estimator};

use common::{Noise, ToneField};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
    static LIVE_BYTES: Cell<i64> = const { Cell::new(0) };
    static PEAK_BYTES: Cell<i64> = const { Cell::new(0) };
}

fn count(bytes: i64, is_new: bool) {
    // try_with: the allocator also runs while thread locals are torn down.
    let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + u64::from(is_new)));
    let _ = LIVE_BYTES.try_with(|live| {
        let now = live.get() + bytes;
        live.set(now);
        let _ = PEAK_BYTES.try_with(|peak| peak.set(peak.get().max(now)));
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count(layout.size() as i64, true);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        count(-(layout.size() as i64), false);
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count(new_size as i64 - layout.size() as i64, true);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

fn peak_bytes() -> i64 {
    PEAK_BYTES.with(Cell::get)
}

const FS: f64 = 8192.0;
const CHANNELS: usize = 64;
const FRAME: usize = 1024;
const U_NS: i64 = 2_000_000_000;

/// The reference workload's frames: a plane wave (xi = 0.3) of the three tonals plus
/// deterministic pseudo-noise, 64 channels; `frames` frames of 1024 samples.
fn frames(frames: usize) -> Vec<Vec<f32>> {
    let field = ToneField {
        sample_rate_hz: FS,
        channels: CHANNELS,
        spacing_m: 1.0,
        sound_speed_mps: 1480.0,
        tones_hz: vec![444.0, 666.0, 702.0],
        amplitude: 0.2,
        noise: 0.5,
    };
    let mut noise = Noise::new(0x2545_f491_4f6c_dd1d);
    (0..frames)
        .map(|k| field.plane_wave(k * FRAME, FRAME, |_| 0.3, &mut noise))
        .collect()
}

/// Feeds `block` frame by frame from time `t` on (advanced), bearings into `out`.
fn play(processor: &mut BearingProcessor, block: &[Vec<f32>], t: &mut i64, out: &mut Vec<Bearing>) {
    for frame in block {
        out.clear();
        let view = FrameView {
            timestamp_ns: *t,
            sample_rate_hz: FS,
            channels: CHANNELS,
            first_channel: 0,
            samples_per_channel: FRAME,
            samples: frame,
        };
        processor.process(&view, out).unwrap();
        *t += 125_000_000;
    }
}

/// The reference config: 64 channels, the paper's processing (its one home; the tests
/// below that depend on the side set it).
fn reference() -> Config {
    let config = sonorient::benchmark::reference_config();
    assert_eq!(config.array.channels, CHANNELS);
    config
}

/// The reference config with `method`; the sine fit holds 300 bearings per frequency and
/// 600 fixes (its memory bound; a refit of 3 x 300 bearings keeps the test quick).
fn with_method(method: Method) -> Config {
    let mut config = reference();
    config.orientation.method = method;
    // The shipped default side (the reference knows it); callers that care set it.
    config.orientation.side = Side::Auto;
    config.orientation.bearings_kept = 300;
    config.orientation.fixes_kept = 600;
    config
}

/// One bearing and one fix per update for the three frequencies: the paper's pairing, a
/// ship passing 700 m off an array pointing 40 deg.
fn feed_update(estimator: &mut dyn Estimator, i: i64, frequencies: &[f64]) -> usize {
    let (u, v) = 40f64.to_radians().sin_cos();
    let along = -900.0 + 3.0 * (i % 600) as f64;
    let (x, y) = (along * u + 700.0 * v, along * v - 700.0 * u);
    let xi = (x * u + y * v) / x.hypot(y);
    let t = 1_700_000_000_000_000_000 + i * U_NS;
    let mut formed = 0;
    for &f in frequencies {
        formed += estimator.add_bearing(&Bearing::clean(t, f, xi));
    }
    formed
        + estimator.add_fix(LocalFix {
            timestamp_ns: t,
            x_m: x,
            y_m: y,
        })
}

#[test]
fn the_bearing_chain_allocates_nothing_per_update() {
    let config = reference();
    let mut processor = BearingProcessor::new(&config.array, &config.bearing, FS).unwrap();
    // 16 frames of 1024 samples are one 2 s update.
    let block = frames(48);
    let mut out = Vec::with_capacity(16);
    let mut t = 1_700_000_000_000_000_000i64;
    let mut run = |processor: &mut BearingProcessor, out: &mut Vec<Bearing>| {
        play(processor, &block, &mut t, out)
    };
    // Warm up: the first updates (no remembered covariance yet), lazy CPU detection.
    run(&mut processor, &mut out);
    let before = allocations();
    for _ in 0..5 {
        run(&mut processor, &mut out);
    }
    let during = allocations() - before;
    assert_eq!(processor.stats().updates, 18);
    assert_eq!(processor.stats().bearings, 54);
    assert_eq!(during, 0, "{during} heap allocations in 15 updates");
}

#[test]
fn the_line_chain_allocates_nothing_per_frame() {
    // Lines found, not configured: the reference scene's three tonals are confirmed at
    // 24 s, given slots and bearings, all within the counted frames.
    let mut config = reference();
    config.bearing.frequencies_hz = sonorient::config::Frequencies::Auto;
    let mut chain = LineBearings::new(&config.array, &config.bearing, FS).unwrap();
    // 48 frames are 6 s; the tonals' phases continue across the repeat (f 6 s is whole).
    let block = frames(48);
    let mut out = Vec::with_capacity(64);
    let mut t = 1_700_000_000_000_000_000i64;
    let mut run = |chain: &mut LineBearings, out: &mut Vec<LineBearing>| {
        for frame in &block {
            out.clear();
            let view = FrameView {
                timestamp_ns: t,
                sample_rate_hz: FS,
                channels: CHANNELS,
                first_channel: 0,
                samples_per_channel: FRAME,
                samples: frame,
            };
            chain.process(&view, out).unwrap();
            t += 125_000_000;
        }
    };
    // Warm up: the first updates, lazy CPU detection.
    run(&mut chain, &mut out);
    let before = allocations();
    for _ in 0..7 {
        run(&mut chain, &mut out);
    }
    let during = allocations() - before;
    assert_eq!(chain.tracker().stats().lines_confirmed, 3);
    assert_eq!(chain.stats().bearings, 3 * 12, "windows 24-26 s to 46-48 s");
    assert_eq!(during, 0, "{during} heap allocations in 42 s of frames");
}

#[test]
fn the_estimator_allocates_nothing_per_update_once_running() {
    for (method, side) in [
        (Method::Paper, Side::Right),
        (Method::Paper, Side::Auto),
        (Method::Sine, Side::Auto),
    ] {
        let mut config = with_method(method);
        config.orientation.side = side;
        let frequencies = config.bearing.frequencies_hz.clone();
        let mut estimator = sonorient::orientation::from_config(&config).unwrap();
        let estimator = estimator.as_mut();
        let mut latest: Option<Estimate> = None;
        // Warm up past the lag span and the bearing retention (buffers at full size),
        // refitting every tenth update and then every update of the last 20.
        for i in 0..400 {
            if feed_update(estimator, i, &frequencies) > 0 && (i % 10 == 0 || i >= 380) {
                estimator.estimate_into(&mut latest);
            }
        }
        let before = allocations();
        let mut formed = 0;
        // 300 updates, each refitted, across the ship's jump back to the start of its
        // line at update 600 (a new pass): the sine fit's refits were most of this test's
        // time at 1000.
        for i in 400..700 {
            let f = feed_update(estimator, i, &frequencies);
            if f > 0 {
                estimator.estimate_into(&mut latest);
            }
            formed += f;
        }
        let during = allocations() - before;
        // Paper: 300 updates x 7 lags x 3 frequencies of pairs; sine: the fix of each
        // update brings its 3 bearings into the fit.
        let expected = match method {
            Method::Paper => 6_300,
            Method::Sine => 900,
        };
        assert_eq!(formed, expected, "{method:?} {side:?}");
        assert!(latest.is_some());
        assert_eq!(
            during, 0,
            "{method:?} {side:?}: {during} heap allocations in 300 updates"
        );
    }
}

#[test]
fn heap_use_is_bounded_by_the_configuration_not_the_run() {
    for method in [Method::Paper, Method::Sine] {
        heap_use_is_bounded(method);
    }
}

fn heap_use_is_bounded(method: Method) {
    // Pairs kept: 2000 per frequency, reached after ~290 updates of 7 pairs; the sine
    // fit's 300 bearings and 600 fixes after 600 updates.
    let mut config = with_method(method);
    config.orientation.pairs_kept = 2000;
    let frequencies = config.bearing.frequencies_hz.clone();
    let mut processor = BearingProcessor::new(&config.array, &config.bearing, FS).unwrap();
    let mut estimator = sonorient::orientation::from_config(&config).unwrap();
    estimator.start_journal();
    let mut latest: Option<Estimate> = None;
    let block = frames(16);
    let mut out = Vec::with_capacity(16);
    let mut t = 1_700_000_000_000_000_000i64;
    let mut peak_after = Vec::with_capacity(2);
    let mut trace = Vec::with_capacity(400);
    for i in 0..3000i64 {
        // The frames of one update; every 50th update also goes through the DSP so the
        // chain's buffers are part of the picture (all of it would take a minute).
        if i % 50 == 0 {
            play(&mut processor, &block, &mut t, &mut out);
        }
        // Estimates every 10th update (the daemon's every update would make this test a
        // minute of refits; what it holds is the same).
        if feed_update(estimator.as_mut(), i, &frequencies) > 0 && i % 10 == 0 {
            estimator.estimate_into(&mut latest);
        }
        // The daemon journals and forgets the new records after every call: the update's
        // bearings and fix, and the paper's pairs (7 lags) or the sine fit's refit.
        let mut journaled = 0;
        estimator.drain_journal(&mut |_| journaled += 1);
        let most = match method {
            Method::Paper => 8 * frequencies.len() + 1,
            Method::Sine => frequencies.len() + 2,
        };
        assert!(journaled <= most, "{method:?}: {journaled}");
        // Both vectors were sized above: recording does not allocate.
        if i == 500 || i == 2999 {
            peak_after.push(peak_bytes());
        }
        if i % 10 == 0 {
            trace.push((i, peak_bytes()));
        }
    }
    match method {
        Method::Paper => {
            assert_eq!(estimator.input_count(), 3 * (7 * 3000 - 21));
            assert_eq!(estimator.paper_view().unwrap().pairs(0).len(), 2000);
        }
        Method::Sine => assert_eq!(estimator.input_count(), 3 * 3000),
    }
    // Peak heap after 1000 s of data and after 6000 s: the same bytes, and no growth at
    // any point in between once the buffers are at size (200 s in; every buffer is
    // allocated at start, so the caps being reached later changes nothing).
    assert_eq!(
        peak_after[0], peak_after[1],
        "{method:?}: peak heap grew from {} to {} bytes",
        peak_after[0], peak_after[1]
    );
    let grown: Vec<_> = trace
        .iter()
        .filter(|&&(i, p)| i >= 100 && p != peak_after[1])
        .collect();
    assert!(
        grown.is_empty(),
        "{method:?}: peak heap moved at updates {grown:?}"
    );
}
