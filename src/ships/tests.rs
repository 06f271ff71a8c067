use rand::rngs::Xoshiro256PlusPlus;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use super::heard::heard_hz;
use super::*;
use crate::base::fix::LocalFix;

fn config() -> Config {
    Config::default()
}

/// A fix `east`, `north` metres from the array, as a receiver would give it.
fn fix_at(config: &Config, mmsi: u32, t_s: f64, east: f64, north: f64) -> Fix {
    let frame = EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0);
    let (lat, lon, _) = frame.to_geodetic(east, north, 0.0);
    Fix {
        timestamp_ns: (t_s * 1e9) as i64,
        latitude_deg: lat,
        longitude_deg: lon,
        quality: 1,
        hdop: f32::NAN,
        source_id: mmsi,
    }
}

/// Every report lands in one count: taken, glitch, far, full; statics of a ship that
/// cannot be held are counted too.
#[test]
fn the_fleet_counts_every_report() {
    let mut c = config();
    c.ais.max_ships = 2;
    c.ais.max_range_m = 5000.0;
    let mut fleet = Fleet::from_config(&c);
    for k in 0..10 {
        let t = 10.0 * k as f64;
        assert!(fleet
            .add_report(
                ShipClass::A,
                &fix_at(&c, 111, t, -1000.0 + 5.0 * t, 800.0),
                None
            )
            .is_ok());
    }
    // A 3 km jump in 10 s: the gate's speed test.
    let jump = fix_at(&c, 111, 100.0, 2000.0, 800.0);
    assert_eq!(
        fleet.add_report(ShipClass::A, &jump, None),
        Err(Refusal::Gate(FixRejection::Speed))
    );
    // 9 km away: not held.
    assert_eq!(
        fleet.add_report(ShipClass::B, &fix_at(&c, 222, 0.0, 9000.0, 0.0), None),
        Err(Refusal::Far)
    );
    assert!(fleet
        .add_report(ShipClass::B, &fix_at(&c, 333, 0.0, 100.0, 0.0), None)
        .is_ok());
    assert_eq!(
        fleet.add_report(ShipClass::B, &fix_at(&c, 444, 0.0, 100.0, 0.0), None),
        Err(Refusal::Full)
    );
    fleet.add_static(111, Some("ALPHA"), Some([150.0, 30.0, 10.0, 22.0]));
    fleet.add_static(555, Some("NOT HELD"), None);
    let s = *fleet.stats();
    assert_eq!(
        (s.accepted, s.refused_gate, s.refused_far, s.refused_full),
        (11, 1, 1, 1)
    );
    // A static of a ship not (yet) held is kept for it by MMSI.
    assert_eq!((s.statics, s.statics_refused), (2, 0));
    let alpha = fleet.ship(111).unwrap();
    assert_eq!(alpha.class, ShipClass::A);
    assert_eq!(alpha.name.as_deref(), Some("ALPHA"));
    assert_eq!(alpha.track.len(), 10);
    assert_eq!(alpha.reports.median_interval_s(), Some(10));
    assert_eq!(alpha.gate_stats().speed, 1);
    assert_eq!(alpha.source_offset_m(fleet.config()).0, [-30.0, 6.0]);
    // The mmsi order.
    let order: Vec<u32> = fleet.ships().iter().map(|s| s.mmsi).collect();
    assert_eq!(order, [111, 333]);
}

/// A class B ship every 30 s with one 90 s silence: one gap, the longest interval 90 s.
#[test]
fn report_rates_and_gaps() {
    let c = config();
    let mut fleet = Fleet::from_config(&c);
    let times = [0.0, 30.0, 60.0, 150.0, 180.0, 210.0];
    for t in times {
        fleet
            .add_report(ShipClass::B, &fix_at(&c, 7, t, 500.0 + t, 500.0), None)
            .unwrap();
    }
    let r = &fleet.ship(7).unwrap().reports;
    assert_eq!((r.reports, r.gaps), (6, 1));
    assert!((r.longest_interval_s - 90.0).abs() < 1e-6);
    assert_eq!(r.median_interval_s(), Some(30));
    // No position in the gap.
    assert!(fleet
        .ship(7)
        .unwrap()
        .track
        .state_at(100_000_000_000)
        .is_none());
}

/// A ship passes 300 m North of the array at 6 m/s, reporting every 10 s with 10 m of
/// noise and its SOG and COG; its 480 Hz line is heard with 0.02 Hz of noise every 8 s, on an acquisition
/// clock 2.1 s ahead. The Doppler fit finds the line's ship, its rest frequency and the
/// clock offset; a second ship on another course, which also comes and goes, does not
/// fit.
#[test]
fn the_doppler_ties_a_line_to_its_ship() {
    let c = 1480.0;
    let lag = 2.1;
    let f0 = 480.0;
    let sigma_hz = 0.02;
    let ours = |t: f64| [-900.0 + 6.0 * t, 300.0];
    let other = |t: f64| [600.0 - 4.0 * t, -200.0 + 3.0 * t];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let gps = Normal::new(0.0, AIS_POSITION_SIGMA_M).unwrap();
    // Reports as AIS gives them: the position with 10 m of noise, SOG to 0.1 kn and COG
    // to 0.1 deg from the ship's own GPS (here the route's velocity, rounded).
    let track_of = |route: &dyn Fn(f64) -> [f64; 2], rng: &mut Xoshiro256PlusPlus| {
        let mut track = ShipTrack::new(1000, 60.0);
        for k in 0..=32 {
            let t = 10.0 * k as f64;
            let p = route(t);
            let (a, b) = (route(t - 0.5), route(t + 0.5));
            let v = [b[0] - a[0], b[1] - a[1]];
            let sog = (v[0].hypot(v[1]) * 3600.0 / 1852.0 * 10.0).round() / 10.0;
            let cog = (v[0].atan2(v[1]).to_degrees().rem_euclid(360.0) * 10.0).round() / 10.0;
            let fix = LocalFix {
                timestamp_ns: (t * 1e9) as i64,
                x_m: p[0] + gps.sample(rng),
                y_m: p[1] + gps.sample(rng),
            };
            track.push_with_velocity(fix, Some(velocity_from_sog_cog(sog, cog)));
        }
        track
    };
    let our_track = track_of(&ours, &mut rng);
    let other_track = track_of(&other, &mut rng);
    let noise = Normal::new(0.0, sigma_hz).unwrap();
    let history: Vec<(i64, f64)> = (4..37)
        .map(|k| {
            let t_acq = 8.0 * k as f64;
            let f = heard_hz(&ours, 0.0, t_acq - lag, f0, c) + noise.sample(&mut rng);
            ((t_acq * 1e9) as i64, f)
        })
        .collect();
    // The heard line spans 3.3 Hz: 480 (2 x 6 x 0.95 / 1480) Hz.
    let span = history
        .iter()
        .map(|p| p.1)
        .fold(f64::NEG_INFINITY, f64::max)
        - history.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    assert!(span > 3.0, "{span}");

    let window = (-30.0, 30.0, 2.0);
    let fit = best_doppler_fit(&our_track, [0.0, 0.0], [0.0, 0.0], c, window, &history).unwrap();
    assert_eq!(fit.points, history.len());
    // Over seeds 1 to 8: f0 within 0.013 Hz (SOG's 0.1 kn rounding biases it), the lag
    // within 1.5 s (the Doppler curve's slope abeam is only 0.03 Hz/s), rms 0.021-0.030.
    assert!((fit.rest_frequency_hz - f0).abs() < 0.03, "{fit:?}");
    assert!((fit.lag_s - lag).abs() < 3.0, "{fit:?}");
    assert!(fit.rms_hz < 2.0 * sigma_hz, "{fit:?}");
    assert!(fit.constant_rms_hz > 1.0, "{fit:?}");
    assert_eq!(fit.agrees(sigma_hz, c), Some(true));

    let wrong =
        best_doppler_fit(&other_track, [0.0, 0.0], [0.0, 0.0], c, window, &history).unwrap();
    // 0.18 Hz at the least over those seeds.
    assert!(wrong.rms_hz > 5.0 * sigma_hz, "{wrong:?}");
    assert_eq!(wrong.agrees(sigma_hz, c), Some(false));

    // A line on a ship that holds its range (a circle about the array) cannot be told.
    let circle = |t: f64| {
        let a = t / 300.0;
        [800.0 * a.cos(), 800.0 * a.sin()]
    };
    let circling = track_of(&circle, &mut rng);
    let flat: Vec<(i64, f64)> = history.iter().map(|&(t, _)| (t, f0)).collect();
    let fit = fit_doppler(&circling, [0.0, 0.0], [0.0, 0.0], c, lag, &flat).unwrap();
    assert_eq!(fit.agrees(sigma_hz, c), None, "{fit:?}");
}

/// A ship passes 300 m North of the array at 12 m/s (its closest point at 200 s),
/// reporting every 10 s from `first_s` to 250 s; its 540 Hz line is heard every 8 s from
/// 16 s to 256 s with 0.02 Hz of noise, on a clock 2.1 s ahead: the best lag's fit, and
/// the points heard.
fn passing_line_fit(first_s: f64) -> (DopplerFit, usize) {
    let (c, lag, f0) = (1480.0, 2.1, 540.0);
    let route = |t: f64| [-2400.0 + 12.0 * t, 300.0];
    let mut track = ShipTrack::new(1000, 60.0);
    for k in (first_s / 10.0) as i64..=25 {
        let t = 10.0 * k as f64;
        let p = route(t);
        let fix = LocalFix {
            timestamp_ns: (t * 1e9) as i64,
            x_m: p[0],
            y_m: p[1],
        };
        track.push_with_velocity(fix, Some([12.0, 0.0]));
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let noise = Normal::new(0.0, 0.02).unwrap();
    let history: Vec<(i64, f64)> = (2..=32)
        .map(|k| {
            let t_acq = 8.0 * k as f64;
            let f = heard_hz(&route, 0.0, t_acq - lag, f0, c) + noise.sample(&mut rng);
            ((t_acq * 1e9) as i64, f)
        })
        .collect();
    let window = (-30.0, 30.0, 2.0);
    let fit = best_doppler_fit(&track, [0.0, 0.0], [0.0, 0.0], c, window, &history).unwrap();
    (fit, history.len())
}

/// The lag is found whatever part of the line the track covers. Heard past the newest
/// report, as a live line is, the newest point is read by dead reckoning at every lag,
/// and fitted (without it, and with the lag chosen over the whole history, the largest
/// lags read it and won: 6.0 s, 0.20 Hz rms, the line refused its own ship). Heard from
/// 84 s before the ship's first report, the lag is chosen on the points every lag reads
/// (over them all, a lag that read more of the first won: -25.4 s, 1.3 Hz rms).
#[test]
fn the_lag_is_found_whatever_part_of_the_line_the_track_covers() {
    let (sigma_hz, c) = (0.02, 1480.0);
    let (fit, heard) = passing_line_fit(0.0);
    assert!((fit.lag_s - 2.1).abs() < 0.5, "{fit:?}");
    assert_eq!(fit.points, heard, "{fit:?}");
    assert_eq!(fit.agrees(sigma_hz, c), Some(true), "{fit:?}");
    let (fit, heard) = passing_line_fit(100.0);
    // Measured: 2.0 s, 0.016 Hz rms. The reckoned track starts at 40 s (60 s before the
    // first report), so the points heard at 16 to 40 s (emitted 2.1 s and the 1.3-1.5 s
    // of travel earlier) are outside it: 27 of the 31.
    assert_eq!((fit.points, heard), (27, 31), "{fit:?}");
    assert!((fit.lag_s - 2.1).abs() < 0.5, "{fit:?}");
    assert_eq!(fit.agrees(sigma_hz, c), Some(true), "{fit:?}");
}
