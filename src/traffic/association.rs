//! Which ship a line belongs to, by its Doppler and by its bearings: every ship whose
//! track covers the line's history is tried over the lag window (the clock offset shifts
//! the Doppler curve in time); the line is that ship's when exactly one ship follows it,
//! or one follows it clearly better than the next. A line none follows is a ship without
//! AIS (or no ship).
//!
//! The line's recent bearings are compared with the bearing each ship should have
//! (`predicted`) under the estimate of the passes ended or, before there is one, under the
//! orientations the other lines' bearing tracks agree on (`bearing_track`): where they fit
//! some ship, the ships they miss are ruled out, which tells apart two ships of about the
//! same range rate, and the one ship left is taken as soon as its Doppler agrees so far
//! (before it has varied enough to decide alone). The Doppler must still agree: a ship it
//! rules out stays out whatever the bearings. Where the bearings fit no ship (a ship
//! without AIS, or the array turned since the estimate) the Doppler alone decides.

use std::collections::VecDeque;

use serde::Serialize;

use super::predicted::{BearingBasis, Predictor, MISS_Z};
use crate::bearing::Bearing;
use crate::config::Config;
use crate::ships::{best_doppler_fit, DopplerFit, Fleet, ShipTrack};

/// A line's frequency history must span this long before a try, seconds: a ship at 5 m/s
/// 500 m away changes its range rate by 2 m/s in 100 s, 0.7 Hz at 500 Hz.
pub const MIN_HISTORY_S: f64 = 90.0;
/// Seconds between tries of a line not yet tied to a ship.
pub const RETRY_S: f64 = 30.0;
/// A tied line's check comes this many retries apart.
pub const TIED_RETRY_FACTOR: f64 = 4.0;
/// 1 sigma of a line's frequency about a ship's Doppler curve, Hz, as measured for a
/// strong line: the spectrum's estimate (0.02 Hz) and what the AIS track's position noise
/// and SOG/COG rounding make of the range rate (`ships::tests`: 0.021 to 0.030 Hz rms in
/// all). The floor of the sigma a line is judged with: a faint line's own
/// ([`LINE_ERROR_FACTOR`] times [`line_frequency_sigma_hz`]) is larger.
pub const DOPPLER_SIGMA_HZ: f64 = 0.03;
/// A line's error about its ship's Doppler over its scatter between neighbours
/// ([`line_frequency_sigma_hz`]): the spectrum's estimate also errs slowly, over several
/// periods, which the neighbours do not show (measured on the fading lines of
/// tests/integration/traffic.rs's turn and two other seeds of it: 0.081 to 0.115 Hz
/// robust rms about their own ships where neighbours scatter 0.038 to 0.057, 1.9 to 2.6
/// times, so that at 1 two of the three were detached from their ships some 1.6 km away;
/// a strong line, 0.021 to 0.030 where the spectrum's own is 0.02).
pub const LINE_ERROR_FACTOR: f64 = 2.0;
/// Points of a history below which its own noise is not estimated (4 differences).
pub const MIN_NOISE_POINTS: usize = 8;
/// The best ship must fit this many times better (rms) than the next to be taken when
/// two ships both follow a line.
pub const CLEARLY_BETTER: f64 = 2.0;
/// ... and the next's robust rms must exceed this many of the line's noise sigmas: two
/// fits within the noise are two ships the line follows alike, whatever their ratio. In
/// `bench --traffic`'s first two minutes (13-16 points, the ships' Doppler varied by
/// 1.5-3 m/s) five lines were taken by a ship fitting at 0.005-0.009 Hz from their own
/// at 0.020-0.030 (the noise's sigma 0.03 Hz), and given back at 223-253 s.
pub const CLEARLY_WORSE_SIGMAS: f64 = 1.5;

/// Where a line stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Association {
    /// Not tried yet (too short a history).
    Pending,
    /// Tied to this MMSI.
    Ship(u32),
    /// Two ships follow it about equally, or both within the line's noise
    /// ([`CLEARLY_WORSE_SIGMAS`]): retried later.
    Ambiguous,
    /// No ship heard follows it (a ship without AIS): retried later, as ships come.
    NoShip,
}

/// The association's settings, from the config.
#[derive(Debug, Clone, Copy)]
pub struct AssociationRule {
    sound_speed_mps: f64,
    lag_window_s: (f64, f64, f64),
    /// Where MUSIC measures: the subarray centre, East-North metres (n unknown: sensor 0,
    /// the difference is within the subarray's length).
    array_m: [f64; 2],
    pub(super) predictor: Predictor,
}

impl AssociationRule {
    pub fn from_config(config: &Config) -> Self {
        let o = &config.orientation;
        AssociationRule {
            sound_speed_mps: config.array.sound_speed_mps,
            lag_window_s: (o.lag_window_s[0], o.lag_window_s[1], o.lag_coarse_step_s),
            array_m: [0.0, 0.0],
            predictor: Predictor::from_config(config),
        }
    }

    /// Whether a line last tried at `last_try_ns` is due at `now_ns` with `history`; a
    /// line tied to a ship is checked again [`TIED_RETRY_FACTOR`] times less often.
    pub fn due(
        &self,
        last_try_ns: Option<i64>,
        now_ns: i64,
        history: &[(i64, f64)],
        tied: bool,
    ) -> bool {
        let (Some(first), Some(last)) = (history.first(), history.last()) else {
            return false;
        };
        if ((last.0 - first.0) as f64) * 1e-9 < MIN_HISTORY_S {
            return false;
        }
        let every = if tied {
            RETRY_S * TIED_RETRY_FACTOR
        } else {
            RETRY_S
        };
        last_try_ns.is_none_or(|t| ((now_ns - t) as f64) * 1e-9 >= every)
    }

    /// The line of frequency history `history` against every ship of `fleet`; with
    /// `bearings` (orientation estimates and the line's held bearings), against the
    /// bearing each ship should have too: [`Self::judge`], then [`Judgement::decide`].
    pub fn associate(
        &self,
        fleet: &Fleet,
        history: &[(i64, f64)],
        bearings: Option<(&[BearingBasis], &VecDeque<Bearing>)>,
    ) -> Association {
        self.judge(fleet, history).decide(self, fleet, bearings)
    }

    /// What the line's Doppler says of every ship of `fleet` whose track covers its
    /// history; the ships it rules out are left out.
    pub fn judge(&self, fleet: &Fleet, history: &[(i64, f64)]) -> Judgement {
        let c = self.sound_speed_mps;
        let (Some(first), Some(last)) = (history.first(), history.last()) else {
            return Judgement {
                ships: Vec::new(),
                sigma_hz: DOPPLER_SIGMA_HZ,
            };
        };
        let reach_ns = ((self.lag_window_s.1.abs().max(self.lag_window_s.0.abs())) * 1e9) as i64;
        // A faint line's frequency scatters more than a strong one's (0.03 to 0.08 Hz
        // between neighbours on the lines of tests/integration/traffic.rs's turn, -33 dB a
        // channel at 1 km): judged at 0.03 Hz a line was refused its own ship.
        let sigma_hz = line_frequency_sigma_hz(history).map_or(DOPPLER_SIGMA_HZ, |s| {
            (LINE_ERROR_FACTOR * s).max(DOPPLER_SIGMA_HZ)
        });
        let mut ships: Vec<Judged> = Vec::new();
        for ship in fleet.ships() {
            // A ship whose track cannot cover half the history at any lag is not tried.
            let Some((t0, t1)) = ship.track.span_ns() else {
                continue;
            };
            let covered = (t1 + reach_ns).min(last.0) - (t0 - reach_ns).max(first.0);
            if ship.track.len() < 3 || 2 * covered < last.0 - first.0 {
                continue;
            }
            let (arm, _) = ship.source_offset_m(fleet.config());
            let Some(fit) = self.doppler_fit(&ship.track, arm, history) else {
                continue;
            };
            // The ship's track must hold most of the history.
            if 2 * fit.points < history.len() {
                continue;
            }
            let doppler = match fit.agrees(sigma_hz, c) {
                Some(true) => Doppler::Follows(fit.robust_rms_hz),
                Some(false) => continue,
                // Not yet varied enough to decide, but within 2 sigma so far.
                None if fit.points >= 8 && fit.robust_rms_hz <= 2.0 * sigma_hz => Doppler::SoFar,
                None => Doppler::Undecided,
            };
            ships.push(Judged {
                mmsi: ship.mmsi,
                arm,
                doppler,
            });
        }
        Judgement { ships, sigma_hz }
    }
}

/// The ships a line's Doppler leaves open, and what it says of each.
#[derive(Debug, Clone)]
pub struct Judgement {
    ships: Vec<Judged>,
    /// The line's frequency noise it was judged at, Hz (1 sigma).
    sigma_hz: f64,
}

impl Judgement {
    /// The MMSIs of the ships left open.
    pub fn ships(&self) -> impl Iterator<Item = u32> + '_ {
        self.ships.iter().map(|j| j.mmsi)
    }

    /// Whether bearings could decide what the Doppler alone leaves open: it waits or
    /// cannot choose, and some ship's Doppler agrees so far.
    pub fn needs_bearings(&self) -> bool {
        matches!(
            by_doppler(&self.ships, self.sigma_hz),
            Association::Pending | Association::Ambiguous
        ) && self.ships.iter().any(|j| j.doppler != Doppler::Undecided)
    }

    /// The verdict, with `bearings` if any: a ship fits where it fits under one of the
    /// estimates (the passes' one, or those the other lines' bearing tracks leave open,
    /// `bearing_track`), and misses where it misses under all. Where the bearings fit
    /// some ship, those they miss are ruled out; where they fit none, the line is no AIS
    /// ship's or the array has turned since the estimate: the Doppler alone decides, as
    /// before there is an estimate.
    pub fn decide(
        &self,
        rule: &AssociationRule,
        fleet: &Fleet,
        bearings: Option<(&[BearingBasis], &VecDeque<Bearing>)>,
    ) -> Association {
        let fits: Vec<Option<bool>> = self
            .ships
            .iter()
            .map(|j| {
                let ship = fleet.ship(j.mmsi)?;
                let (bases, held) = bearings?;
                bases
                    .iter()
                    .filter_map(|basis| rule.predictor.misfit(basis, ship, j.arm, held))
                    .map(|z| z <= MISS_Z)
                    .reduce(|a, b| a || b)
            })
            .collect();
        if fits.contains(&Some(true)) {
            let left: Vec<(Judged, Option<bool>)> = self
                .ships
                .iter()
                .zip(&fits)
                .filter(|(_, f)| **f != Some(false))
                .map(|(j, f)| (*j, *f))
                .collect();
            // The one ship left, the bearings on it and its Doppler agreeing so far.
            if let [(only, Some(true))] = left.as_slice() {
                if only.doppler != Doppler::Undecided {
                    return Association::Ship(only.mmsi);
                }
            }
            let ships: Vec<Judged> = left.into_iter().map(|(j, _)| j).collect();
            return by_doppler(&ships, self.sigma_hz);
        }
        by_doppler(&self.ships, self.sigma_hz)
    }
}

impl AssociationRule {
    /// The Doppler fit of `history` to `track` (the source at `arm_m` from the antenna),
    /// its lag chosen on the points every lag of the window reads inside the track
    /// ([`best_doppler_fit`]).
    fn doppler_fit(
        &self,
        track: &ShipTrack,
        arm_m: [f64; 2],
        history: &[(i64, f64)],
    ) -> Option<DopplerFit> {
        let c = self.sound_speed_mps;
        best_doppler_fit(track, arm_m, self.array_m, c, self.lag_window_s, history)
    }
}

/// What a line's Doppler says of one ship.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Doppler {
    /// It follows the ship: robust rms, Hz.
    Follows(f64),
    /// Within 2 sigma, but the ship's Doppler has not yet varied enough to tell.
    SoFar,
    /// Too few points to tell.
    Undecided,
}

/// One ship the line's Doppler does not rule out.
#[derive(Debug, Clone, Copy)]
struct Judged {
    mmsi: u32,
    /// Its noise source from its antenna, [forward, starboard] metres.
    arm: [f64; 2],
    doppler: Doppler,
}

/// The Doppler's verdict over `judged` (the line's noise `sigma_hz`): the one ship that
/// follows, or the one that follows clearly better than the next ([`CLEARLY_BETTER`],
/// the next beyond [`CLEARLY_WORSE_SIGMAS`]).
fn by_doppler(judged: &[Judged], sigma_hz: f64) -> Association {
    // A ship whose Doppler has not yet varied enough may still be the line's: the answer
    // waits for it (over a short stretch two nearly straight Doppler ramps can match by
    // chance, so a ship is not taken for being the only one to match while another
    // cannot be judged).
    if judged
        .iter()
        .any(|j| !matches!(j.doppler, Doppler::Follows(_)))
    {
        return Association::Pending;
    }
    let mut following: Vec<(u32, f64)> = judged
        .iter()
        .filter_map(|j| match j.doppler {
            Doppler::Follows(rms) => Some((j.mmsi, rms)),
            _ => None,
        })
        .collect();
    following.sort_by(|a, b| a.1.total_cmp(&b.1));
    match following.as_slice() {
        [] => Association::NoShip,
        [(mmsi, _)] => Association::Ship(*mmsi),
        [(mmsi, best), (_, next), ..]
            if *next >= CLEARLY_BETTER * best && *next > CLEARLY_WORSE_SIGMAS * sigma_hz =>
        {
            Association::Ship(*mmsi)
        }
        _ => Association::Ambiguous,
    }
}

/// A line's frequency noise, Hz 1 sigma, from its own history: each point less the cubic
/// through its two neighbours either side (Lagrange weights w_j), over that difference's
/// sigma (sqrt(1 + sum w_j^2) times the point's), robustly (1.4826 times the median
/// absolute value). The cubic follows the Doppler's bend past the closest point, which the
/// straight line through the nearest two did not (a clean pass at 300 m, 12 m/s, 540 Hz
/// read as 0.027 Hz of noise, 0.1 Hz as 0.14). None with fewer than [`MIN_NOISE_POINTS`]
/// points.
pub fn line_frequency_sigma_hz(history: &[(i64, f64)]) -> Option<f64> {
    if history.len() < MIN_NOISE_POINTS {
        return None;
    }
    let mut scaled: Vec<f64> = history
        .windows(5)
        .filter_map(|w| {
            let t = |k: usize| (w[k].0 - w[2].0) as f64 * 1e-9;
            let (mut line, mut ww) = (0.0, 0.0);
            for j in [0, 1, 3, 4] {
                let weight: f64 = [0, 1, 3, 4]
                    .iter()
                    .filter(|&&k| k != j)
                    .map(|&k| t(k) / (t(k) - t(j)))
                    .product();
                line += weight * w[j].1;
                ww += weight * weight;
            }
            let e = (w[2].1 - line) / (1.0 + ww).sqrt();
            e.is_finite().then_some(e.abs())
        })
        .collect();
    crate::base::stats::robust_sigma(&mut scaled)
}

#[cfg(test)]
mod tests {
    use rand::rngs::Xoshiro256PlusPlus;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    use super::*;

    /// 540 Hz from a ship passing 300 m off at 12 m/s, every 8 s for 200 s about its
    /// closest point (one period missed), with `noise_hz` of Gaussian noise.
    fn passing(noise_hz: f64, seed: u64) -> Vec<(i64, f64)> {
        let (f0, c, v, d) = (540.0, 1480.0, 12.0, 300.0);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let unit = Normal::new(0.0, 1.0).unwrap();
        (0..26)
            .filter(|&k| k != 17)
            .map(|k| {
                let t = 8.0 * k as f64 - 100.0;
                let rdot = v * v * t / (d * d + v * v * t * t).sqrt();
                let f = f0 * c / (c + rdot) + noise_hz * unit.sample(&mut rng);
                ((t * 1e9) as i64, f)
            })
            .collect()
    }

    /// A faint line's noise is found from its own history, the Doppler's bend near the
    /// closest point (0.3 Hz between neighbours there) left out; too short, none.
    /// Measured: 0.0037 Hz on the clean pass (the straight line through two neighbours
    /// read 0.027); 0.1 Hz of noise read as 0.106 on average over 200 runs (an
    /// independent Python transcription, 2000 runs: 0.105, one run 0.034 rms about it).
    #[test]
    fn a_line_knows_its_own_frequency_noise() {
        let clean = line_frequency_sigma_hz(&passing(0.0, 1)).unwrap();
        assert!(clean < 0.011, "{clean}");
        let runs = 200;
        let mean = (0..runs)
            .map(|seed| line_frequency_sigma_hz(&passing(0.1, seed)).unwrap())
            .sum::<f64>()
            / runs as f64;
        assert!((mean - 0.1).abs() < 0.015, "{mean}");
        assert!(line_frequency_sigma_hz(&passing(0.1, 1)[..MIN_NOISE_POINTS - 1]).is_none());
    }

    /// Two ships that both follow a line: the one fitting twice as well is taken only
    /// where the other fits worse than the line's noise by 1.5 of its sigmas. The first
    /// case is `bench --traffic`'s line 7 at 103 s: taken by a ship fitting at 0.009 Hz
    /// from its own at 0.030 (noise 0.03 Hz), and given back at 223 s.
    #[test]
    fn a_ship_fitting_better_within_the_noise_is_not_taken() {
        let judged = |rms: &[f64]| -> Vec<Judged> {
            rms.iter()
                .enumerate()
                .map(|(k, &r)| Judged {
                    mmsi: 101 * (k as u32 + 1),
                    arm: [0.0, 0.0],
                    doppler: Doppler::Follows(r),
                })
                .collect()
        };
        let sigma = 0.03;
        assert_eq!(
            by_doppler(&judged(&[0.009, 0.030, 0.038]), sigma),
            Association::Ambiguous
        );
        assert_eq!(
            by_doppler(&judged(&[0.050, 0.009]), sigma),
            Association::Ship(202)
        );
        assert_eq!(
            by_doppler(&judged(&[0.030, 0.050]), sigma),
            Association::Ambiguous
        );
        assert_eq!(by_doppler(&judged(&[0.020]), sigma), Association::Ship(101));
        // The boundary: the next at 1.47 and 1.53 sigma.
        assert_eq!(
            by_doppler(&judged(&[0.020, 0.044]), sigma),
            Association::Ambiguous
        );
        assert_eq!(
            by_doppler(&judged(&[0.020, 0.046]), sigma),
            Association::Ship(101)
        );
        // A faint line's own noise: what is clear at 0.03 Hz is within 0.05 Hz's.
        assert_eq!(
            by_doppler(&judged(&[0.020, 0.070]), 0.03),
            Association::Ship(101)
        );
        assert_eq!(
            by_doppler(&judged(&[0.020, 0.070]), 0.05),
            Association::Ambiguous
        );
        let mut waiting = judged(&[0.009, 0.050]);
        waiting[1].doppler = Doppler::SoFar;
        assert_eq!(by_doppler(&waiting, sigma), Association::Pending);
    }

    /// A judgement is made at the line's own noise, twice its scatter where that is above
    /// the 0.03 Hz floor, and `by_doppler` reads it. Measured: 0.069 Hz for 0.05 Hz of
    /// noise (its scatter read as 0.034 on this draw), the floor for a clean line.
    #[test]
    fn a_judgement_is_made_at_the_lines_own_noise() {
        let config = crate::config::Config::default();
        let rule = AssociationRule::from_config(&config);
        let fleet = Fleet::from_config(&config);
        let faint = rule.judge(&fleet, &passing(0.05, 3));
        assert!((0.05..0.09).contains(&faint.sigma_hz), "{faint:?}");
        let clean = rule.judge(&fleet, &passing(0.0, 3));
        assert_eq!(clean.sigma_hz, DOPPLER_SIGMA_HZ, "{clean:?}");
    }
}
