//! The line chain: bearings per line against the generator's bearings and against the
//! fixed-frequency chain on the same frames; lines drifting across snapshot bins; more
//! tonals than slots.

use super::*;
use crate::bearing::{Bearing, BearingProcessor};
use crate::lines::{LineBearing, LineBearings};

/// `seconds` of `scene` in frames of 1000 samples through the line chain and, when
/// `fixed` is given, through a fixed-frequency chain too.
fn run(
    scene: &mut Scene,
    seconds: f64,
    mut fixed: Option<&mut BearingProcessor>,
) -> (LineBearings, Vec<LineBearing>, Vec<Bearing>) {
    let config = scene.config.clone();
    let mut chain = LineBearings::new(&config.array, &config.bearing, FS).unwrap();
    let (mut lines, mut bearings) = (Vec::new(), Vec::new());
    let total = (seconds * FS) as usize;
    let mut done = 0;
    while done < total {
        let n = 1000.min(total - done);
        let frame = scene.frame(n);
        chain.process(&frame, &mut lines).unwrap();
        if let Some(p) = fixed.as_deref_mut() {
            p.process(&frame, &mut bearings).unwrap();
        }
        done += n;
    }
    (chain, lines, bearings)
}

#[test]
fn a_steady_tonal_gets_the_bearings_of_the_fixed_frequency_chain() {
    // 10 dB per sensor in 1 Hz at 448 Hz (a snapshot bin): -0.8 dB in its 8 Hz bin.
    let config = auto_config();
    let tonal = Tonal::steady(448.0, 10.0, 0.31, 1.0);
    let mut listed = config.clone();
    listed.bearing.frequencies_hz = vec![448.0].into();
    let mut fixed = BearingProcessor::new(&listed.array, &listed.bearing, FS).unwrap();
    let mut scene = Scene::new(&config, &[tonal], 1.0, 21);
    let (chain, lines, bearings) = run(&mut scene, 60.0, Some(&mut fixed));
    // Confirmed at the end of the third period (24 s), bearings from the window after.
    assert_eq!(chain.tracker().stats().lines_confirmed, 1);
    assert_eq!(lines.len(), 18, "windows 24-26 s to 58-60 s");
    assert_eq!(seconds(lines[0].bearing.timestamp_ns), 25.0);
    let (mut worst_truth, mut worst_fixed) = (0.0f64, 0.0f64);
    for (k, l) in lines.iter().enumerate() {
        assert_eq!(l.line, 0);
        let b = &l.bearing;
        assert!((b.frequency_hz - 448.0).abs() < 0.06, "{}", b.frequency_hz);
        assert_eq!(b.snapshots, 16);
        worst_truth = worst_truth.max((b.xi - 0.31).abs());
        let same = bearings
            .iter()
            .find(|f| f.timestamp_ns == b.timestamp_ns)
            .expect("the fixed chain's bearing of the same window");
        // Once the fixed chain's earlier memory has faded (0.4^5 = 1%).
        if k >= 5 {
            worst_fixed = worst_fixed.max((b.xi - same.xi).abs());
        }
    }
    eprintln!("steady: worst from truth {worst_truth:.2e}, from the fixed chain {worst_fixed:.2e}");
    // Measured: 9.4e-3 (the fixed chain's own error at -0.8 dB per sensor in its bin),
    // and 1.1e-5 from the fixed chain (the tracked frequency is ~0.01 Hz off 448).
    assert!(worst_truth < 0.03, "{worst_truth}");
    assert!(worst_fixed < 4e-5, "{worst_fixed}");
}

#[test]
fn two_lines_get_their_own_bearings() {
    let config = auto_config();
    let tonals = [
        Tonal::steady(300.2, 12.0, -0.4, 1.0),
        Tonal::steady(620.7, 12.0, 0.55, 1.0),
    ];
    let mut scene = Scene::new(&config, &tonals, 1.0, 22);
    let (chain, lines, _) = run(&mut scene, 48.0, None);
    let found: Vec<(u32, f64)> = chain.lines().map(|l| (l.id(), l.frequency_hz())).collect();
    assert_eq!(found.len(), 2, "{found:?}");
    let mut worst = 0.0f64;
    for l in &lines {
        let f = found
            .iter()
            .find(|x| x.0 == l.line)
            .expect("a confirmed line")
            .1;
        let tonal = tonals
            .iter()
            .find(|t| (t.f0_hz - f).abs() < 0.5)
            .expect("its tonal");
        worst = worst.max((l.bearing.xi - tonal.xi).abs());
    }
    assert_eq!(lines.len(), 2 * 12);
    eprintln!("two lines: worst {worst:.2e}");
    // Measured: 5.7e-3.
    assert!(worst < 0.015, "{worst}");
}

#[test]
fn a_line_drifting_across_snapshot_bins_moves_its_slot_and_keeps_its_bearing() {
    // 450 Hz rising at 0.1 Hz/s: past bin 56's edge (452 Hz) plus the hysteresis (1 Hz) at
    // 30 s, bin 57's (460 + 1 Hz) at 110 s.
    let config = auto_config();
    let mut tonal = Tonal::steady(450.0, 10.0, -0.2, 1.0);
    tonal.rate_hz_per_s = 0.1;
    let mut scene = Scene::new(&config, &[tonal], 1.0, 23);
    let (chain, lines, _) = run(&mut scene, 120.0, None);
    assert_eq!(chain.tracker().stats().lines_confirmed, 1);
    assert_eq!(chain.stats().slots_moved, 1, "{:?}", chain.stats());
    // None lost to the move: periods end with a window (8 s is 4 updates), and the slot
    // restarts with the next; 48 windows from 24 s.
    assert_eq!(lines.len(), 48);
    let (mut worst_f, mut worst_xi) = (0.0f64, 0.0f64);
    for l in &lines {
        let t = seconds(l.bearing.timestamp_ns);
        worst_f = worst_f.max((l.bearing.frequency_hz - tonal.frequency_at(t)).abs());
        worst_xi = worst_xi.max((l.bearing.xi - tonal.xi).abs());
    }
    eprintln!("drift: worst frequency {worst_f:.3} Hz, xi {worst_xi:.2e}");
    assert!(worst_f < 0.25, "{worst_f}");
    // Measured: 0.081 Hz, 6.4e-3.
    assert!(worst_xi < 0.02, "{worst_xi}");
}

#[test]
fn more_tonals_than_slots_give_bearings_for_the_strongest() {
    let mut config = auto_config();
    config.bearing.max_lines = 2;
    let tonals = [
        Tonal::steady(210.0, 6.0, 0.1, 1.0),
        Tonal::steady(330.0, 14.0, 0.2, 1.0),
        Tonal::steady(470.0, 10.0, 0.3, 1.0),
        Tonal::steady(590.0, 18.0, 0.4, 1.0),
    ];
    let mut scene = Scene::new(&config, &tonals, 1.0, 24);
    let (chain, lines, _) = run(&mut scene, 40.0, None);
    let mut kept: Vec<f64> = chain.lines().map(|l| l.frequency_hz().round()).collect();
    kept.sort_by(f64::total_cmp);
    assert_eq!(kept, vec![330.0, 590.0]);
    assert_eq!(chain.tracker().stats().lines_refused_max, 2);
    assert!(lines.iter().all(|l| l.line <= 1));
    assert_eq!(
        lines.len(),
        2 * 8,
        "windows 24-26 s to 38-40 s for two lines"
    );
}

#[test]
fn a_timestamp_jump_restarts_the_memories_and_keeps_the_line() {
    let config = auto_config();
    let mut scene = Scene::new(&config, &[Tonal::steady(512.0, 10.0, 0.45, 1.0)], 1.0, 25);
    let mut chain = LineBearings::new(&config.array, &config.bearing, FS).unwrap();
    let mut out = Vec::new();
    for k in 0..70 {
        let frame = scene.frame(4096);
        // From 40 s on the frames are stamped 100 s later.
        let late = FrameView {
            timestamp_ns: frame.timestamp_ns + if k >= 40 { 100_000_000_000 } else { 0 },
            ..frame
        };
        chain.process(&late, &mut out).unwrap();
    }
    assert_eq!(chain.stats().discontinuities, 1);
    assert_eq!(chain.lofar().stats().discontinuities, 1);
    // Windows from 24 s to 40 s, then every window of the 30 s after the jump.
    let after: Vec<_> = out
        .iter()
        .filter(|l| seconds(l.bearing.timestamp_ns) > 100.0)
        .collect();
    assert_eq!((out.len(), after.len()), (8 + 15, 15));
    assert_eq!(seconds(after[0].bearing.timestamp_ns), 141.0);
    assert!(out
        .iter()
        .all(|l| l.line == 0 && (l.bearing.xi - 0.45).abs() < 0.03));
    assert_eq!(chain.tracker().stats().lines_confirmed, 1);

    let nan = vec![f32::NAN; 23 * 8];
    let bad = FrameView {
        timestamp_ns: T0,
        sample_rate_hz: FS,
        channels: 26,
        first_channel: 2,
        samples_per_channel: 8,
        samples: &nan,
    };
    assert!(chain.process(&bad, &mut out).is_err());
    assert_eq!(chain.stats().frames_dropped, 1);
    assert_eq!(chain.stats().frames, 70);
}
