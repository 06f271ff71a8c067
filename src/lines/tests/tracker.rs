//! The tracker on detections written out by hand (drift, stops, more lines than slots),
//! and on the LOFAR stage's detections of a ramping tonal.

use super::*;
use crate::lines::tracker::{LineEvent, LineTracker, TrackerSettings};
use crate::lines::{LineDetection, LofarSettings, LofarSpectrum};

const PERIOD_NS: i64 = 8_000_000_000;

fn settings(max_lines: usize) -> TrackerSettings {
    TrackerSettings {
        max_lines,
        candidates: 2 * max_lines + 8,
        period_s: 8.0,
        range_accel_mps2: 0.5,
        sound_speed_mps: 1480.0,
        gate_floor_hz: 0.5,
        history: 2048,
    }
}

/// Period k's centre.
fn centre(k: i64) -> i64 {
    T0 + 4_000_000_000 + k * PERIOD_NS
}

fn detection(k: i64, frequency_hz: f64, snr_db: f64) -> LineDetection {
    LineDetection {
        time_ns: centre(k),
        frequency_hz,
        snr_db,
        bin_snr_db: snr_db - 12.0,
    }
}

#[test]
fn a_drifting_line_is_one_line_whose_history_is_its_detections() {
    // 0.1 Hz/s at 500 Hz (the gate allows 500 * 0.5 / 1480 = 0.17 Hz/s), with +-0.05 Hz
    // of estimate error.
    let mut tracker = LineTracker::new(settings(4));
    let truth = |k: i64| 500.0 + 0.1 * (4.0 + 8.0 * k as f64);
    let wobble = |k: i64| 0.05 * ((k * 7 % 5) as f64 - 2.0) / 2.0;
    for k in 0..20 {
        let events = tracker.update(centre(k), &[detection(k, truth(k) + wobble(k), 15.0)]);
        let expected: &[LineEvent] = match k {
            0 | 1 => &[],
            2 => &[LineEvent::Born { line: 0 }],
            _ => &[LineEvent::Updated { line: 0 }],
        };
        assert_eq!(events, expected, "period {k}");
    }
    let lines: Vec<_> = tracker.lines().collect();
    assert_eq!(lines.len(), 1);
    let history = lines[0].history();
    assert_eq!(history.len(), 20, "the candidate's detections are kept too");
    for (k, p) in history.iter().enumerate() {
        let k = k as i64;
        assert_eq!(
            (p.time_ns, p.frequency_hz),
            (centre(k), truth(k) + wobble(k))
        );
    }
    // The slope of the last 4 points of the wobbled ramp.
    assert!(
        (lines[0].rate_hz_per_s() - 0.1).abs() < 0.01,
        "{}",
        lines[0].rate_hz_per_s()
    );
    assert_eq!(tracker.stats().lines_confirmed, 1);

    // 0.5 Hz/s, 4 Hz a period, is beyond the gate: never one line.
    let mut tracker = LineTracker::new(settings(4));
    for k in 0..12 {
        tracker.update(centre(k), &[detection(k, 500.0 + 4.0 * k as f64, 15.0)]);
    }
    assert_eq!(tracker.stats().lines_confirmed, 0);
}

#[test]
fn a_line_ends_after_three_periods_missed_and_its_id_is_not_reused() {
    let mut tracker = LineTracker::new(settings(4));
    let mut ends = Vec::new();
    for k in 0..20 {
        // Detected in periods 0..6 and 7 (6 missed: one miss does not end it), then from
        // 14 on again at the same frequency.
        let here = (k < 6 || k == 7 || k >= 14).then(|| detection(k, 321.0, 15.0));
        let events = tracker.update(centre(k), here.as_slice()).to_vec();
        for e in events {
            if let LineEvent::Ended { line, replaced } = e {
                assert!(!replaced);
                // The ended line can still be read in the update that ended it.
                assert_eq!(tracker.line(line).map(|l| l.id()), Some(line));
                ends.push((k, line));
            }
            if let LineEvent::Born { line } = e {
                assert_eq!((k, line), if line == 0 { (2, 0) } else { (16, 1) });
            }
        }
    }
    // Last detected in period 7; missed 8, 9, 10.
    assert_eq!(ends, vec![(10, 0)]);
    assert!(tracker.line(0).is_none(), "freed at the next update");
    assert_eq!(tracker.lines().map(|l| l.id()).collect::<Vec<_>>(), vec![1]);
    assert_eq!(tracker.stats().lines_ended, 1);
    assert_eq!(tracker.stats().lines_confirmed, 2);
}

#[test]
fn beyond_max_lines_the_strongest_are_kept_and_refusals_counted() {
    let mut tracker = LineTracker::new(settings(3));
    let lines = [
        (200.0, 20.0),
        (250.0, 12.0),
        (300.0, 18.0),
        (350.0, 14.0),
        (400.0, 16.0),
    ];
    let mut detections = Vec::new();
    for k in 0..16 {
        detections.clear();
        detections.extend(lines.iter().map(|&(f, snr)| detection(k, f, snr)));
        // From period 8 a stronger line at 450 Hz.
        if k >= 8 {
            detections.push(detection(k, 450.0, 30.0));
        }
        let events = tracker.update(centre(k), &detections).to_vec();
        if k == 10 {
            // Confirmed: it replaces the weakest line, 400 Hz (born third: id 2).
            assert_eq!(
                events[..2],
                [
                    LineEvent::Ended {
                        line: 2,
                        replaced: true
                    },
                    LineEvent::Born { line: 3 }
                ]
            );
        }
        if k == 3 {
            let mut kept: Vec<f64> = tracker.lines().map(|l| l.frequency_hz()).collect();
            kept.sort_by(f64::total_cmp);
            assert_eq!(kept, vec![200.0, 300.0, 400.0]);
        }
    }
    let mut kept: Vec<f64> = tracker.lines().map(|l| l.frequency_hz()).collect();
    kept.sort_by(f64::total_cmp);
    assert_eq!(kept, vec![200.0, 300.0, 450.0]);
    let s = tracker.stats();
    // 250 and 350 Hz refused once each; 400 Hz, ended, comes back as a candidate and is
    // refused too (16 dB is not 3 dB above the weakest line's 18 dB).
    assert_eq!(
        (
            s.lines_confirmed,
            s.lines_ended,
            s.lines_replaced,
            s.lines_refused_max
        ),
        (4, 1, 1, 3)
    );
}

#[test]
fn a_ramping_tonal_through_the_lofar_stage_is_one_line_along_the_ramp() {
    // 10 dB per sensor in 1 Hz, 420 Hz rising at 0.08 Hz/s (the gate at 420 Hz allows
    // 0.14): 0.64 Hz a period, smearing its peak over the period.
    let config = auto_config();
    let mut tonal = Tonal::steady(420.0, 10.0, 0.25, 1.0);
    tonal.rate_hz_per_s = 0.08;
    let mut scene = Scene::new(&config, &[tonal], 1.0, 17);
    let lofar_settings = LofarSettings::from_config(&config.bearing, 32);
    let mut lofar = LofarSpectrum::new(&config.array, &lofar_settings, FS).unwrap();
    let mut tracker =
        LineTracker::new(TrackerSettings::from_config(&config.array, &config.bearing));
    for _ in 0..120 {
        lofar
            .process_with(&scene.frame(4096), &mut |t, found| {
                tracker.update(t, found);
            })
            .unwrap();
    }
    let lines: Vec<_> = tracker.lines().collect();
    assert_eq!(lines.len(), 1, "{:?}", tracker.stats());
    let history = lines[0].history();
    assert_eq!(history.len(), 15);
    let mut worst = 0.0f64;
    for p in history {
        // A linear ramp averaged over the period peaks at its centre's frequency.
        worst = worst.max((p.frequency_hz - tonal.frequency_at(seconds(p.time_ns))).abs());
    }
    let rate = lines[0].rate_hz_per_s();
    eprintln!("ramp: worst {worst:.4} Hz, rate {rate:.4} Hz/s");
    // Measured: 0.068 Hz, 0.0810 Hz/s.
    assert!(worst < 0.15, "{worst} Hz");
    assert!((rate - 0.08).abs() < 0.004, "{rate}");
}
