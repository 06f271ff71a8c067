//! Time-domain runs with another ship (issue 12 item 3): the calibration ship of the
//! default scene (`simulate::ScenarioRun`: every sensor at its own 3-D distance and
//! retarded time) and an interferer louder on one of the three frequencies, simulated as
//! a second `ScenarioRun` of its own route, tonal and seed whose samples are added to the
//! first's before the pipeline sees them (its fixes are not given: it carries no GPS).
//! Its own noise is a millionth of the first's, so the sum has the first's noise.

use crate::base::fix::Fix;
use crate::base::frame::FrameView;
use crate::bearing::Bearing;
use crate::config::{Config, MAX_AUTO_SOURCES};
use crate::pipeline::{FrameInput, Pipeline, PipelineOptions, Refine, Sink};

/// The bearings of the first pipeline.
#[derive(Default)]
struct Bearings(Vec<Bearing>);

impl Sink for Bearings {
    fn bearing(&mut self, _i: u32, b: &Bearing) {
        self.0.push(*b);
    }
}
use crate::simulate::{Scenario, ScenarioRun, Ship, Tonal};

const FRAME_SAMPLES: usize = 4096;
/// The interferer's noise: its tonal's SNR is given over it, so 80 dB is added.
const QUIET_NOISE: f64 = 1e-6;

/// The calibration run's config: the default with only the subarray's 23 channels
/// generated.
fn config() -> Config {
    let mut c = Config::default();
    c.array.channels = c.array.sensors;
    c
}

/// A ship without GPS at `route_m` (one waypoint: holding station) at `speed_mps`, heard
/// on `frequency_hz` `louder_db` above what the calibration ship's tonals are at 1 km.
fn interferer(
    route_m: Vec<[f64; 2]>,
    speed_mps: f64,
    frequency_hz: f64,
    louder_db: f64,
) -> Scenario {
    let base = Scenario::default();
    let over_quiet = 20.0 * (base.noise_rms / QUIET_NOISE).log10();
    Scenario {
        seed: 1234,
        elevation_deg: 4.0,
        noise_rms: QUIET_NOISE,
        gps_noise_m: 0.0,
        ship: Ship {
            speed_mps,
            route_m,
            source_offset_m: [0.0, 0.0],
        },
        tonals: vec![Tonal {
            frequency_hz,
            snr_db_at_1km: base.tonals[0].snr_db_at_1km + louder_db + over_quiet,
        }],
        ..base
    }
}

/// Feeds the default scene plus `others` to one pipeline per option set, in arrival
/// order (a fix before the frame that ends after it).
fn run(
    config: &Config,
    others: &[Scenario],
    options: &[PipelineOptions],
) -> (Vec<Pipeline>, Vec<Bearing>) {
    run_scene(config, &Scenario::default(), others, options)
}

/// As [`run`] with `scene` as the calibration ship's.
fn run_scene(
    config: &Config,
    scene: &Scenario,
    others: &[Scenario],
    options: &[PipelineOptions],
) -> (Vec<Pipeline>, Vec<Bearing>) {
    // The evaluation's knots: the exact solve at every sample was most of these tests'
    // time.
    let knotted = |s: &Scenario| {
        let mut run = ScenarioRun::new(config, s).unwrap();
        run.set_knot_samples(crate::simulate::EVALUATION_KNOT_SAMPLES);
        run
    };
    let mut main = knotted(scene);
    let mut extra: Vec<ScenarioRun> = others.iter().map(knotted).collect();
    let mut pipelines: Vec<Pipeline> = options
        .iter()
        .map(|o| Pipeline::new(config, *o).unwrap())
        .collect();
    let (fs, channels, start_ns) = (main.sample_rate_hz, main.channels, main.start_ns);
    let at = |sample: u64| start_ns + (sample as f64 * 1e9 / fs).round() as i64;
    let fixes: Vec<Fix> = main.fixes.iter().map(|f| f.fix).collect();
    let mut sink = crate::pipeline::Discard;
    let mut first = Bearings::default();
    let (mut done, mut next_fix, mut sequence) = (0u64, 0usize, 0u64);
    let mut interleaved = vec![0f32; FRAME_SAMPLES * channels];
    let mut other = vec![0f32; FRAME_SAMPLES * channels];
    let mut payload = vec![0f32; FRAME_SAMPLES * channels];
    while done < main.samples {
        let n = (main.samples - done).min(FRAME_SAMPLES as u64) as usize;
        let end = at(done + n as u64);
        while let Some(f) = fixes.get(next_fix).filter(|f| f.timestamp_ns <= end) {
            for (k, p) in pipelines.iter_mut().enumerate() {
                if k == 0 {
                    p.on_fix(f, &mut first);
                } else {
                    p.on_fix(f, &mut sink);
                }
            }
            next_fix += 1;
        }
        let samples = &mut interleaved[..n * channels];
        main.fill(done, samples);
        for e in &mut extra {
            e.fill(done, &mut other[..n * channels]);
            for (s, o) in samples.iter_mut().zip(&other) {
                *s += o;
            }
        }
        for (s, sample) in samples.chunks_exact(channels).enumerate() {
            for (c, &x) in sample.iter().enumerate() {
                payload[c * n + s] = x;
            }
        }
        let frame = FrameInput {
            view: FrameView {
                timestamp_ns: at(done),
                sample_rate_hz: fs,
                channels,
                first_channel: 0,
                samples_per_channel: n,
                samples: &payload[..n * channels],
            },
            publisher: 1,
            sequence,
        };
        for (k, p) in pipelines.iter_mut().enumerate() {
            if k == 0 {
                p.on_frame(&frame, &mut first);
            } else {
                p.on_frame(&frame, &mut sink);
            }
        }
        sequence += 1;
        done += n as u64;
    }
    for p in &mut pipelines {
        p.finish(&mut sink);
    }
    (pipelines, first.0)
}

/// The fraction of bearings by source count MUSIC found.
fn source_counts(p: &Pipeline) -> [f64; MAX_AUTO_SOURCES + 1] {
    let found = p.bearing_stats().unwrap().sources_found;
    let total: u64 = found.iter().sum();
    found.map(|n| n as f64 / total.max(1) as f64)
}

const REPLAY: PipelineOptions = PipelineOptions {
    refine: Refine::AtEnd,
    journal: false,
};
const DAEMON: PipelineOptions = PipelineOptions {
    refine: Refine::AfterNewPairs,
    journal: false,
};

/// The error of frequency `hz`'s estimate and whether it is in the combination, and the
/// combined error, degrees.
fn errors(p: &mut Pipeline, hz: f64) -> (f64, bool, f64) {
    p.publish_estimate(&mut crate::pipeline::Discard);
    let truth = Scenario::default().orientation_deg;
    let e = p.estimate().expect("an estimate").clone();
    let f = e
        .per_frequency
        .iter()
        .find(|f| f.frequency_hz == hz)
        .expect("a fit of the frequency");
    (
        crate::base::angle::wrap_deg(f.orientation_deg - truth),
        f.in_combination,
        crate::base::angle::wrap_deg(e.orientation_deg - truth),
    )
}

#[test]
fn on_a_clean_run_auto_finds_one_source() {
    // Measured: 600 of the 600 bearings with one source (MDL alone: 30% one, 64% two, 6%
    // three: the ship's lobe split by its motion through the memory, merged by
    // `dsp::music::RESOLVED_BEAMS`; without the merge this fails). Other clean scenes
    // (`source_count_on_clean_scenes`): seed 8, -10 dB and 3x farther 100%, +20 dB 99.8%.
    let (ps, _) = run(&config(), &[], &[REPLAY]);
    let counts = source_counts(&ps[0]);
    eprintln!("clean: bearings by sources found {counts:?}");
    assert!(counts[1] >= 0.97, "{counts:?}");
}

/// Another ship 15 dB louder at 1 km than the calibration ship's tonals, on 666 Hz
/// only, 2.3 to 2.9 km away (the calibration ship 0.6 to 1.1 km): 6 dB louder at the
/// array. With `sources = 1` it takes 666 Hz's peak (158 deg off, left out of the
/// combination); with "auto" the calibration ship's peak is chosen.
fn louder_ship_on_one_frequency(interferer: Scenario, name: &str) {
    let (mut ps, bearings) = run(&config(), &[interferer], &[REPLAY, DAEMON]);
    let counts = source_counts(&ps[0]);
    let others = bearings
        .iter()
        .filter(|b| b.frequency_hz == 666.0 && !b.other_peaks.as_slice().is_empty())
        .count();
    for (mode, p) in ["replay", "daemon"].iter().zip(&mut ps) {
        let stats = *p.pairing_stats().sine().unwrap();
        let (err, kept, combined) = errors(p, 666.0);
        eprintln!(
            "{name} ({mode}): 666 Hz {err:+.3} deg (kept {kept}), combined {combined:+.3} \
             deg; sources {counts:?}; {others} of 200 with other peaks; {} weaker peaks \
             taken, {} left out",
            stats.bearings_other_peak, stats.bearings_no_peak
        );
        // The target is 0.2 deg; measured 0.012 (moving) and 0.019 (fixed).
        assert!(err.abs() < 0.055, "{mode}: 666 Hz off by {err} deg");
        assert!(kept, "{mode}: 666 Hz left out of the combination");
        assert!(
            combined.abs() < 0.06,
            "{mode}: combined off by {combined} deg"
        );
        // Measured 170 to 191 weaker peaks taken, 3 to 9 bearings left out.
        assert!(stats.bearings_other_peak > 90, "{mode}: {stats:?}");
        assert!(stats.bearings_no_peak < 30, "{mode}: {stats:?}");
    }
}

#[test]
fn a_louder_ship_holding_station_on_one_frequency() {
    louder_ship_on_one_frequency(
        interferer(vec![[-2500.0, -1500.0]], 0.0, 666.0, 15.0),
        "fixed",
    );
}

#[test]
fn a_louder_ship_moving_on_one_frequency() {
    louder_ship_on_one_frequency(
        interferer(
            vec![[-3000.0, -500.0], [-1000.0, -2500.0]],
            6.0,
            666.0,
            15.0,
        ),
        "moving",
    );
}

#[test]
#[ignore = "measures the source count on clean runs: cargo test --lib \
            scene_tests::source_count_on_clean_scenes -- --ignored --nocapture"]
fn source_count_on_clean_scenes() {
    let base = Scenario::default();
    let louder = |db: f64| {
        let mut s = base.clone();
        for t in &mut s.tonals {
            t.snr_db_at_1km += db;
        }
        s
    };
    let scenes = [
        (
            "default, seed 8",
            Scenario {
                seed: 8,
                ..base.clone()
            },
        ),
        ("default +20 dB", louder(20.0)),
        ("default -10 dB", louder(-10.0)),
        (
            "3x farther, 12 m/s",
            Scenario {
                ship: Ship {
                    speed_mps: 12.0,
                    route_m: base
                        .ship
                        .route_m
                        .iter()
                        .map(|p| [3.0 * p[0], 3.0 * p[1]])
                        .collect(),
                    source_offset_m: [0.0, 0.0],
                },
                duration_s: 600.0,
                ..base.clone()
            },
        ),
    ];
    for (name, scene) in scenes {
        let (ps, _) = run_scene(&config(), &scene, &[], &[REPLAY]);
        eprintln!(
            "{name}: bearings by sources found {:?}",
            source_counts(&ps[0])
        );
    }
}
