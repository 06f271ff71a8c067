use super::*;

#[test]
fn a_history_thins_to_half_keeping_the_newest_and_stays_bounded() {
    let mut h = History::new(8);
    for i in 0..8 {
        h.push(i);
    }
    assert_eq!(h.items(), &[0, 1, 2, 3, 4, 5, 6, 7]);
    h.push(8);
    // Every other item counted back from the newest (7), then the new one.
    assert_eq!(h.items(), &[1, 3, 5, 7, 8]);
    for i in 9..10_000 {
        h.push(i);
        assert!(h.items().len() <= 8);
    }
    assert_eq!(*h.items().last().unwrap(), 9999);
    assert!(h.items().windows(2).all(|w| w[0] < w[1]));
}

#[test]
fn a_reader_gets_only_new_items_and_everything_after_a_thinning() {
    let mut h = History::new(4);
    let mut at = (0, 0);
    h.push(1);
    h.push(2);
    let d = h.since(&mut at, true);
    assert!(d.reset);
    assert_eq!(d.items, vec![1, 2]);
    h.push(3);
    let d = h.since(&mut at, false);
    assert!(!d.reset);
    assert_eq!(d.items, vec![3]);
    assert!(h.since(&mut at, false).items.is_empty());
    h.push(4);
    h.push(5); // thins: [2, 4, 5]
    let d = h.since(&mut at, false);
    assert!(d.reset);
    assert_eq!(d.items, vec![2, 4, 5]);
}

fn view_with(method: crate::config::Method) -> LiveView {
    let mut config = Config::default();
    config.web.history_points = 16;
    config.orientation.method = method;
    LiveView::new(&config)
}

fn view() -> LiveView {
    view_with(crate::config::Method::Paper)
}

fn orientation(alpha_deg: f64, lag_s: f64, t_ns: i64) -> SonorientOrientation {
    SonorientOrientation {
        layout_version: 1,
        frequencies: 0,
        timestamp_ns: T0 + t_ns,
        orientation_deg: alpha_deg,
        u: alpha_deg.to_radians().sin(),
        v: alpha_deg.to_radians().cos(),
        lag_s,
        eta: 1.0,
        delta_deg: 0.1,
        pairs: 10,
        sequence: 1,
        ci95_lo_deg: alpha_deg - 0.5,
        ci95_hi_deg: alpha_deg + 0.5,
        warnings: 0,
        progress: 0,
        per_frequency: [Default::default(); crate::wire::MAX_FREQUENCIES],
    }
}

/// 2026-06-01T10:00:00Z: times in the tests are after it.
const T0: i64 = 1_780_308_000_000_000_000;

fn fix_at(view: &LiveView, t_ns: i64, east_m: f64, north_m: f64) -> SonorientGpsFix {
    let (lat, lon, _) = EnuFrame::new(
        view.meta.array_latitude_deg,
        view.meta.array_longitude_deg,
        0.0,
    )
    .to_geodetic(east_m, north_m, 0.0);
    SonorientGpsFix {
        layout_version: 1,
        quality: 1,
        timestamp_ns: T0 + t_ns,
        latitude_deg: lat,
        longitude_deg: lon,
        hdop: f32::NAN,
        source_id: 0,
    }
}

fn bearing(t_ns: i64, f: u32, xi: f64) -> SonorientBearing {
    let config = Config::default();
    SonorientBearing {
        layout_version: 1,
        frequency_index: f,
        timestamp_ns: T0 + t_ns,
        frequency_hz: config
            .bearing
            .frequencies_hz
            .get(f as usize)
            .copied()
            .unwrap_or(1.0),
        xi,
        peak_over_floor_db: 20.0,
        eigen_ratio_db: 20.0,
        snapshots: 16,
        flags: 0,
    }
}

/// The curves against a hand computation: a ship 1 km North of the array and moving East
/// at 100 m/s, the array's axis pointing East (alpha 90 deg), eta 1, lag 2 s. Paper
/// method: a bearing at t measures the ship at t - 2 s, so xi = x / r there.
#[test]
fn predicted_bearings_and_residuals_follow_the_track_with_the_lag() {
    let mut v = view();
    let s = 1_000_000_000i64;
    for k in 0..=10 {
        let f = fix_at(&v, k * s, 100.0 * k as f64, 1000.0);
        v.on_fix(&f);
    }
    v.on_orientation(&orientation(90.0, 2.0, 10 * s));
    // Measured at t = 5 s: the ship at t - 2 s = 3 s is at (300, 1000).
    let truth = 300.0 / 300f64.hypot(1000.0);
    v.on_bearing(&bearing(5 * s, 0, truth + 0.01));
    let mut cursor = Cursor::default();
    let u = v.update(&mut cursor, Instant::now());
    let models = u.models.expect("the first update holds the curves");
    let m = &models[0];
    assert_eq!(m.from, "combined");
    // Predicted at fix time + lag: the fix at 3 s gives the point at 5 s.
    let p = m
        .predicted
        .iter()
        .find(|p| p[0] == (T0 + 5 * s) as f64 / 1e6)
        .unwrap();
    let origin = v.meta.bearing_origin_m;
    let expected = (300.0 - origin) / (300.0 - origin).hypot(1000.0);
    assert!((p[1] - expected).abs() < 2e-4, "{} vs {expected}", p[1]);
    assert_eq!(m.residuals.len(), 1);
    // The other frequencies are predicted from the combined estimate and have no bearing.
    assert!(models[1].residuals.is_empty() && models[1].from == "combined");
    assert!((m.residuals[0][1] - (truth + 0.01 - expected)).abs() < 2e-4);
    assert_eq!(u.track.items.len(), 11);
    assert_eq!(u.bearings.len(), 3);
    assert_eq!(u.bearings[0].items.len(), 1);
    assert!((u.track.items[3].x_m - 300.0).abs() < 0.01);
    assert!((u.track.items[3].y_m - 1000.0).abs() < 0.01);
    // Nothing new: no curves, no items.
    let again = v.update(&mut cursor, Instant::now());
    assert!(again.models.is_none() && again.bearings.iter().all(|d| d.items.is_empty()));
}

#[test]
fn bad_fixes_and_bearings_are_counted_not_drawn() {
    let mut v = view();
    let mut f = fix_at(&v, 0, 10.0, 10.0);
    f.quality = 0;
    v.on_fix(&f);
    f.quality = 1;
    f.latitude_deg = f64::NAN;
    v.on_fix(&f);
    let mut early = fix_at(&v, 0, 10.0, 10.0);
    early.timestamp_ns = i64::MIN;
    v.on_fix(&early);
    v.on_bearing(&bearing(0, 99, 0.1));
    v.on_bearing(&bearing(0, 0, f64::NAN));
    let mut other = bearing(0, 0, 0.1);
    other.frequency_hz = 123.0; // not this config's first frequency
    v.on_bearing(&other);
    let mut late = bearing(0, 0, 0.1);
    late.timestamp_ns = i64::MAX;
    v.on_bearing(&late);
    assert_eq!(v.counts().fixes, 3);
    assert_eq!(v.counts().fixes_skipped, 3);
    assert_eq!(v.counts().bearings, 4);
    assert_eq!(v.counts().bearings_skipped, 4);
    assert!(v.track().is_empty() && v.bearings_since(i64::MIN).is_empty());
}

#[test]
fn bearings_since_a_time_are_those_after_it() {
    let mut v = view();
    for k in 0..5 {
        v.on_bearing(&bearing(k * 10, 0, 0.0));
    }
    let t: Vec<i64> = v
        .bearings_since(T0 + 20)
        .iter()
        .map(|b| b.timestamp_ns - T0)
        .collect();
    assert_eq!(t, vec![30, 40]);
}

#[test]
fn input_that_stops_is_flagged_by_its_age() {
    let mut v = view();
    let t0 = Instant::now();
    let s = SonorientStatus {
        frame_rate_hz: 4.0,
        frames: 10,
        ..Default::default()
    };
    v.on_status(&s, t0);
    let fresh = v
        .status_view(t0 + std::time::Duration::from_millis(500))
        .unwrap();
    assert!(!fresh.frames_stopped && !fresh.daemon_silent);
    // Statuses keep coming, frames do not grow: stopped past live.frame_deadline_s (2 s).
    v.on_status(&s, t0 + std::time::Duration::from_secs(1));
    v.on_status(&s, t0 + std::time::Duration::from_secs(2));
    let late = v
        .status_view(t0 + std::time::Duration::from_millis(2500))
        .unwrap();
    assert!(late.frames_stopped && !late.daemon_silent);
    // No status for over 3 s: the daemon is silent.
    let silent = v
        .status_view(t0 + std::time::Duration::from_secs(6))
        .unwrap();
    assert!(silent.daemon_silent);
}

/// Sine method: the lag is the clock offset alone; the ship is placed where the sound left
/// it, a travel time r / c before, and the memory's mean age (0.4 / 0.6 updates of 2 s)
/// before that. Same ship as above; the bearing at t = 5 s.
#[test]
fn under_the_sine_method_the_prediction_adds_travel_time_and_memory_age() {
    let mut v = view_with(crate::config::Method::Sine);
    let s = 1_000_000_000i64;
    for k in 0..=10 {
        let f = fix_at(&v, k * s, 100.0 * k as f64, 1000.0);
        v.on_fix(&f);
    }
    v.on_orientation(&orientation(90.0, 2.0, 10 * s));
    v.on_bearing(&bearing(5 * s, 0, 0.0));
    let origin = v.meta.bearing_origin_m;
    let c = v.meta.sound_speed_mps;
    let t = 5.0 - 2.0 - 0.4 / 0.6 * 2.0;
    let r0 = (100.0 * t - origin).hypot(1000.0);
    let x = 100.0 * (t - r0 / c);
    let expected = (x - origin) / (x - origin).hypot(1000.0);
    let u = v.update(&mut Cursor::default(), Instant::now());
    let m = &u.models.unwrap()[0];
    assert!(
        (m.residuals[0][1] + expected).abs() < 1e-6,
        "{:?} vs {}",
        m.residuals,
        -expected
    );
    // Without the two terms the residual would be 0.057 away (the ship 133 m on).
    let plain = (300.0 - origin) / (300.0 - origin).hypot(1000.0);
    assert!((plain - expected).abs() > 0.05);
}

/// Thinning is per frequency: with two frequencies arriving interleaved, one history of
/// both would keep every other item and so one frequency alone.
#[test]
fn thinning_keeps_every_frequency() {
    let mut config = Config::default();
    config.web.history_points = 16;
    config.bearing.frequencies_hz = vec![444.0, 666.0].into();
    let mut v = LiveView::new(&config);
    for k in 0..100 {
        for f in 0..2u32 {
            let mut b = bearing(k * 1_000_000_000, f, 0.1);
            b.frequency_hz = config.bearing.frequencies_hz[f as usize];
            v.on_bearing(&b);
        }
    }
    let held = v.bearings_since(i64::MIN);
    for f in 0..2 {
        let n = held.iter().filter(|b| b.f == f).count();
        assert!((9..=16).contains(&n), "frequency {f}: {n} of 100 held");
    }
}

/// Messages a broken or hostile publisher could send go through an update and its JSON
/// without a panic: extreme times, NaN everywhere, more frequencies than the wire holds.
#[test]
fn hostile_messages_make_an_update_not_a_panic() {
    let mut v = view_with(crate::config::Method::Sine);
    for (t, x) in [(0, 0.0), (1_000_000_000, 100.0)] {
        let f = fix_at(&v, t, x, 1000.0);
        v.on_fix(&f);
    }
    let mut o = orientation(f64::NAN, f64::NAN, i64::MAX - T0);
    o.frequencies = 1000;
    o.eta = f64::INFINITY;
    o.ci95_lo_deg = f64::NEG_INFINITY;
    o.per_frequency[0].pairs = u64::MAX;
    o.per_frequency[0].orientation_deg = 1e308;
    o.per_frequency[0].lag_s = 1e300;
    o.per_frequency[0].frequency_hz = 444.0;
    v.on_orientation(&o);
    v.on_bearing(&bearing(500_000_000, 0, 0.2));
    let mut status = SonorientStatus {
        last_frame_ns: i64::MIN,
        frame_rate_hz: f64::NAN,
        ..Default::default()
    };
    v.on_status(&status, Instant::now());
    status.frames = u64::MAX;
    v.on_status(&status, Instant::now());
    let d = SonorientEstimateDetail {
        layout_version: 1,
        frequencies: u32::MAX,
        sequence: o.sequence,
        method: 77,
        reserved: 0,
        per_frequency: [SonorientFrequencyDetail {
            state: 9,
            side: i32::MIN,
            ..Default::default()
        }; crate::wire::MAX_FREQUENCIES],
        next_leg_course_deg: f64::NAN,
        next_leg_duration_s: 180.0,
        next_leg_half_width_deg: f64::INFINITY,
    };
    v.on_detail(&d);
    let u = v.update(&mut Cursor::default(), Instant::now());
    let json = serde_json::to_string(&u).unwrap();
    assert!(json.contains("\"method\":\"unknown\""), "{json}");
    // A next leg with a NaN is none.
    assert!(json.contains("\"next_leg\":null"), "{json}");
    assert_eq!(
        u.estimate.unwrap().line.per_frequency.len(),
        crate::wire::MAX_FREQUENCIES
    );
    assert!(v.estimate_line().is_some() && v.status_view(Instant::now()).is_some());
}
