//! The two methods through the one interface.

use super::*;
use crate::config::Side;

const S: i64 = 1_000_000_000;
const T0: i64 = 1_700_000_000 * S;

/// A noiseless pass with the paper's model: alpha 40 deg, the ship on a straight line
/// 700 m right of n, a fix a second, bearings every 2 s on the fix of their time; nothing
/// for 20 s after the 150th second (a daemon down, and its inputs with it).
fn pass(config: &Config) -> (Vec<LocalFix>, Vec<Bearing>) {
    let (u, v) = 40f64.to_radians().sin_cos();
    let mut fixes = Vec::new();
    let mut bearings = Vec::new();
    for i in (0..150i64).chain(170..260) {
        let t = T0 + i * S;
        let along = -1200.0 + 10.0 * i as f64;
        let (x, y) = (along * u + 700.0 * v, along * v - 700.0 * u);
        fixes.push(LocalFix {
            timestamp_ns: t,
            x_m: x,
            y_m: y,
        });
        if i % 2 == 0 {
            let xi = (x * u + y * v) / x.hypot(y);
            for &f in &config.bearing.frequencies_hz {
                bearings.push(Bearing::clean(t, f, xi));
            }
        }
    }
    (fixes, bearings)
}

#[test]
fn from_config_builds_the_method_named() {
    let mut config = Config::default();
    for method in [Method::Paper, Method::Sine] {
        config.orientation.method = method;
        let e = from_config(&config).unwrap();
        assert_eq!(e.method(), method);
        assert_eq!(e.frequencies_hz(), &config.bearing.frequencies_hz[..]);
    }
}

#[test]
fn the_sine_method_forms_no_pairs_and_builds_the_paper_view_on_demand() {
    let mut config = Config::default();
    config.orientation.bearings_from_subarray_centre = false;
    config.orientation.side = Side::Right;
    config.bearing.remembering_factor = 0.0;
    let (fixes, bearings) = pass(&config);
    let feed = |e: &mut dyn Estimator| {
        let mut b = bearings.iter().peekable();
        for f in &fixes {
            e.add_fix(*f);
            while let Some(x) = b.next_if(|x| x.timestamp_ns <= f.timestamp_ns) {
                e.add_bearing(x);
            }
        }
    };
    config.orientation.method = Method::Sine;
    let mut sine = from_config(&config).unwrap();
    feed(sine.as_mut());
    assert!(sine.stats().pairing().is_none());
    assert_eq!(sine.input_count(), bearings.len() as u64);
    config.orientation.method = Method::Paper;
    let mut paper = from_config(&config).unwrap();
    feed(paper.as_mut());
    // The view built from what the sine fit holds is the paper run beside it.
    let view = sine.paper_view().unwrap();
    assert_eq!(view.pair_count(), paper.input_count());
    assert!(paper.input_count() > 0);
    for i in 0..config.bearing.frequencies_hz.len() {
        assert_eq!(view.pairs(i), paper.paper_view().unwrap().pairs(i));
    }
    let from_view = view.estimate().unwrap();
    assert_eq!(Some(&from_view), paper.estimate().as_ref());
    // The paper's model made the bearings: its fit is exact but for the fix before the
    // gap, paired with the bearing 1 s before it (10 m along a track 700 m off: 0.8 deg
    // in one pair of 121, 0.007 deg in the mean).
    assert!(
        (from_view.orientation_deg - 40.0).abs() < 0.01,
        "{from_view:?}"
    );
    // The sine fit models the sound's travel time, which these bearings lack: its lag
    // takes the range over c (700 to 1300 m at 1500 m/s: 0.47 to 0.87 s).
    let e = sine.estimate().unwrap();
    assert!((0.45..0.87).contains(&e.lag_s), "{e:?}");
    // The sine fit's lag curve (built on demand) has its least score next to the fitted
    // lag.
    let fitted = SineEstimator::from_config(&{
        let mut c = config.clone();
        c.orientation.method = Method::Sine;
        c
    })
    .map(|mut s| {
        let mut b = bearings.iter().peekable();
        for f in &fixes {
            s.add_fix(*f);
            while let Some(x) = b.next_if(|x| x.timestamp_ns <= f.timestamp_ns) {
                s.add_bearing(x);
            }
        }
        s.refit();
        s
    })
    .unwrap();
    let curve = fitted.lag_curve(0);
    // The whole window, -30 to +30 s, at a quarter of the 2 s coarse step.
    assert_eq!(curve.len(), 30 * 4 + 1);
    let least = curve.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    let lag0 = fitted.fit(0).unwrap().lag_s;
    // The coarse score's least within a coarse step of the refined lag.
    assert!((least.0 - lag0).abs() <= 2.0, "{least:?} vs {lag0}");
    assert!(matches!(e.detail, EstimateDetail::Sine { .. }));
}

/// Feeds fixes `range` (and the bearings up to each fix) as the daemon does: the estimate
/// refreshed whenever inputs entered it, the journal drained after every step.
fn drive(
    e: &mut dyn Estimator,
    fixes: &[LocalFix],
    bearings: &[Bearing],
    range: std::ops::Range<usize>,
    journal: &mut Vec<JournalRecord>,
) -> Option<Estimate> {
    let mut latest = None;
    for k in range {
        let f = fixes[k];
        let after = k.checked_sub(1).map_or(i64::MIN, |p| fixes[p].timestamp_ns);
        let mut formed = e.add_fix(f);
        for b in bearings
            .iter()
            .filter(|b| b.timestamp_ns > after && b.timestamp_ns <= f.timestamp_ns)
        {
            formed += e.add_bearing(b);
        }
        if formed > 0 {
            e.estimate_into(&mut latest);
        }
        e.drain_journal(&mut |r| journal.push(*r));
    }
    latest
}

#[test]
fn journal_records_re_applied_resume_the_run_bit_for_bit() {
    for method in [Method::Paper, Method::Sine] {
        let mut config = Config::default();
        config.orientation.method = method;
        config.orientation.side = Side::Right;
        let (fixes, bearings) = pass(&config);
        let n = fixes.len();
        let mut whole = from_config(&config).unwrap();
        let mut unused = Vec::new();
        let end = drive(whole.as_mut(), &fixes, &bearings, 0..n, &mut unused).unwrap();

        let mut first = from_config(&config).unwrap();
        first.start_journal();
        let mut journal = Vec::new();
        drive(first.as_mut(), &fixes, &bearings, 0..150, &mut journal);
        assert!(!journal.is_empty());
        drop(first);
        let mut second = from_config(&config).unwrap();
        for r in &journal {
            second.restore(r).unwrap();
        }
        assert_eq!(second.input_count(), {
            let mut e = from_config(&config).unwrap();
            drive(e.as_mut(), &fixes, &bearings, 0..150, &mut unused);
            e.input_count()
        });
        let resumed = drive(second.as_mut(), &fixes, &bearings, 150..n, &mut unused).unwrap();
        assert_eq!(resumed, end, "{method:?}");
        // The first part counts: the second part alone ends elsewhere.
        let alone = drive(
            from_config(&config).unwrap().as_mut(),
            &fixes,
            &bearings,
            150..n,
            &mut unused,
        );
        assert_ne!(alone.as_ref(), Some(&end), "{method:?}");
        // A record of the other method is refused.
        let other = match method {
            Method::Paper => JournalRecord::Sine(SineRecord::Refit),
            Method::Sine => JournalRecord::Paper(PaperRecord::Pair(JournaledPair {
                frequency_index: 0,
                lag_index: 0,
                pair: Pair {
                    fix_time_ns: T0,
                    bearing_time_ns: T0,
                    lag_updates: 0,
                    x_m: 1.0,
                    y_m: 1.0,
                    xi: 0.0,
                    side: 1,
                },
            })),
        };
        assert!(matches!(
            second.restore(&other),
            Err(RestoreError::OtherMethod { .. })
        ));
    }
}

/// Issue 11, item 2: a grid the sine method does not search (1000 lags x 95239 etas)
/// passes validation under sine, but the paper view of the report refuses it by name
/// instead of aborting on a 10 GB allocation.
#[test]
fn the_paper_view_of_a_huge_grid_is_refused_by_name() {
    let text = crate::config::DEFAULT_CONFIG_TOML
        .replace("lag_max_updates = 6", "lag_max_updates = 999")
        .replace("eta_step = 0.001", "eta_step = 2.1e-6");
    let config = Config::from_toml_str(&text, "t.toml").unwrap();
    let sine = from_config(&config).unwrap();
    let err = sine.paper_view().unwrap_err().to_string();
    assert!(
        err.contains("orientation.eta_step") && err.contains("95239000 cells"),
        "{err}"
    );
}

#[test]
fn both_methods_refuse_frequencies_found_as_lines_by_name() {
    for method in [Method::Paper, Method::Sine] {
        let mut config = Config::default();
        config.orientation.method = method;
        config.bearing.frequencies_hz = crate::config::Frequencies::Auto;
        let Err(err) = from_config(&config) else {
            panic!("{method:?} took \"auto\"");
        };
        assert!(
            err.to_string().contains("bearing.frequencies_hz"),
            "{method:?}: {err}"
        );
    }
}
