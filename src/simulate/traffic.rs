//! Ships of opportunity in a scenario (issue 15): each ship with AIS has its own route,
//! tonals and identity, is heard from its propeller (dimension B aft of its antenna, on
//! the centre line: where `ships::lever_arm` expects it) and reports its antenna's
//! position as AIS does: at whole UTC seconds, every `report_interval_s`, with its SOG
//! and COG, received a fraction of a second later; static reports every 6 minutes.

use rand::rngs::Xoshiro256PlusPlus;
use rand::RngExt;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::route::Route;
use super::Tonal;
use crate::base::geo::EnuFrame;

/// Seconds between static reports (type 5, or 24 A and B), as ITU-R M.1371 has them.
pub const STATIC_INTERVAL_S: f64 = 360.0;
/// Latency from a report's second to its reception, seconds: uniform in this range.
pub const RECEIVE_LATENCY_S: (f64, f64) = (0.05, 0.95);

/// A ship with AIS, heard by the array and reporting to the AIS log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AisShip {
    /// Its MMSI, 9 digits.
    pub mmsi: u32,
    /// Its name in static reports (at most 20 characters of AIS 6-bit text).
    pub name: String,
    /// "a" (messages 1 and 5) or "b" (18, 24 A and B).
    pub class: AisShipClass,
    /// Seconds between position reports, 2 to 60 (class A under way 2 to 10, B 30).
    pub report_interval_s: f64,
    /// The antenna's distances to bow, stern, port and starboard (AIS A, B, C, D), metres.
    pub dimensions_m: [f64; 4],
    /// Speed along the route, m/s.
    pub speed_mps: f64,
    /// Waypoints [East, North] of the antenna, metres from subarray sensor 0.
    pub route_m: Vec<[f64; 2]>,
    /// As the scenario's: the constant elevation at sensor 0, degrees...
    #[serde(default)]
    pub elevation_deg: f64,
    /// ...or a fixed height above the array's plane, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_height_m: Option<f64>,
    /// AIS position error, metres 1 sigma on East and on North.
    pub position_noise_m: f64,
    pub tonals: Vec<Tonal>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AisShipClass {
    A,
    B,
}

impl AisShip {
    /// The propeller's [forward, starboard] offset from the antenna.
    pub fn source_offset_m(&self) -> [f64; 2] {
        let [_, b, c, d] = self.dimensions_m;
        [-b, 0.5 * (d - c)]
    }

    /// Checks of the scenario's validation, (key under `ais_ships[j]`, message).
    pub(super) fn check(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, m: String| Err((k.to_string(), m));
        if !(100_000_000..=999_999_999).contains(&self.mmsi) {
            return bad("mmsi", format!("{} is not a 9-digit MMSI", self.mmsi));
        }
        if self.name.len() > 20
            || !self
                .name
                .bytes()
                .all(|b| b.is_ascii_uppercase() || b.is_ascii_digit() || b" -.".contains(&b))
        {
            return bad(
                "name",
                format!(
                    "{:?} is not at most 20 of A-Z, 0-9, space, '-' and '.'",
                    self.name
                ),
            );
        }
        if !(self.report_interval_s.is_finite() && (2.0..=60.0).contains(&self.report_interval_s)) {
            return bad(
                "report_interval_s",
                format!("{} is not in [2, 60]", self.report_interval_s),
            );
        }
        // AIS dimensions: A and B up to 511 m, C and D up to 63 m.
        let [a, b, c, d] = self.dimensions_m;
        let whole = |x: f64, hi: f64| x.fract() == 0.0 && (0.0..=hi).contains(&x);
        if !(whole(a, 511.0) && whole(b, 511.0) && whole(c, 63.0) && whole(d, 63.0)) {
            return bad(
                "dimensions_m",
                format!(
                    "{:?} are not whole metres within AIS's 511, 511, 63, 63",
                    self.dimensions_m
                ),
            );
        }
        if !(self.position_noise_m.is_finite() && (0.0..=100.0).contains(&self.position_noise_m)) {
            return bad(
                "position_noise_m",
                format!("{} is not in [0, 100]", self.position_noise_m),
            );
        }
        Ok(())
    }
}

/// One position report as the ship sends it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedPosition {
    pub mmsi: u32,
    pub class: AisShipClass,
    /// UTC ns of the position: a whole second.
    pub report_ns: i64,
    /// UTC ns the receiver stamps it with.
    pub receive_ns: i64,
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    /// 0.1 kn steps, as the message holds them.
    pub sog_knots: f64,
    /// 0.1 degree steps; None while stopped.
    pub cog_deg: Option<f64>,
    /// Whole degrees; None while stopped.
    pub heading_deg: Option<f64>,
}

/// One static report (type 5, or 24 A then B).
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedStatic {
    pub mmsi: u32,
    pub class: AisShipClass,
    pub receive_ns: i64,
    pub name: String,
    pub dimensions_m: [f64; 4],
}

/// Every report of `ships` whose second falls in GPS seconds [first_s, last_s] from
/// `start_ns`, in receive order, placed by `frame`: report seconds start at a random
/// phase per ship, then every `report_interval_s` rounded to whole seconds.
pub fn plan_reports(
    ships: &[AisShip],
    frame: &EnuFrame,
    start_ns: i64,
    (first_s, last_s): (f64, f64),
    rng: &mut Xoshiro256PlusPlus,
) -> (Vec<PlannedPosition>, Vec<PlannedStatic>) {
    let (mut positions, mut statics) = (Vec::new(), Vec::new());
    let latency = |rng: &mut Xoshiro256PlusPlus| {
        let (lo, hi) = RECEIVE_LATENCY_S;
        (rng.random_range(lo..hi) * 1e9) as i64
    };
    // Whole UTC seconds are whole seconds from start_ns only if start_ns is one.
    let second_offset_ns = start_ns.rem_euclid(1_000_000_000);
    for ship in ships {
        let route = Route::new(&ship.route_m, ship.speed_mps);
        let phase = rng.random_range(0.0..ship.report_interval_s);
        let mut next_static = first_s + rng.random_range(0.0..60.0);
        let mut k = 0u64;
        loop {
            let t = (first_s + phase + k as f64 * ship.report_interval_s).round()
                - second_offset_ns as f64 * 1e-9;
            k += 1;
            if t > last_s {
                break;
            }
            if t < first_s {
                continue;
            }
            let p = route.position(t);
            let e: f64 = rng.sample(StandardNormal);
            let n: f64 = rng.sample(StandardNormal);
            let (lat, lon, _) = frame.to_geodetic(
                p[0] + ship.position_noise_m * e,
                p[1] + ship.position_noise_m * n,
                0.0,
            );
            let v = route.velocity(t);
            let speed = v[0].hypot(v[1]);
            let course = v[0].atan2(v[1]).to_degrees().rem_euclid(360.0);
            let report_ns = start_ns + (t * 1e9).round() as i64;
            positions.push(PlannedPosition {
                mmsi: ship.mmsi,
                class: ship.class,
                report_ns,
                receive_ns: report_ns + latency(rng),
                latitude_deg: lat,
                longitude_deg: lon,
                sog_knots: (speed * 3600.0 / 1852.0 * 10.0).round() / 10.0,
                cog_deg: (speed > 0.0).then(|| ((course * 10.0).round() / 10.0) % 360.0),
                heading_deg: (speed > 0.0).then(|| course.round() % 360.0),
            });
            if t >= next_static {
                statics.push(PlannedStatic {
                    mmsi: ship.mmsi,
                    class: ship.class,
                    receive_ns: report_ns + latency(rng),
                    name: ship.name.clone(),
                    dimensions_m: ship.dimensions_m,
                });
                next_static += STATIC_INTERVAL_S;
            }
        }
    }
    positions.sort_by_key(|p| p.receive_ns);
    statics.sort_by_key(|s| s.receive_ns);
    (positions, statics)
}

/// The lines of the AIS log of `positions` and `statics`, in receive order, each
/// sentence with its NMEA 4.10 TAG block (`c:` the receive time, to the millisecond):
/// class A as type 1 and 5, class B as 18 and 24 A then B; channels alternate A and B,
/// and multi-fragment messages take sequential ids 0 to 9 in turn.
pub fn ais_log_lines(positions: &[PlannedPosition], statics: &[PlannedStatic]) -> Vec<String> {
    ais_messages(positions, statics)
        .into_iter()
        .flat_map(|(_, lines)| lines)
        .collect()
}

/// The same, one entry per message as a receiver sends it (a UDP datagram of its
/// sentences, all fragments together), with its receive time (UTC ns).
pub fn ais_messages(
    positions: &[PlannedPosition],
    statics: &[PlannedStatic],
) -> Vec<(i64, Vec<String>)> {
    use crate::formats::ais::write as ais;
    let mut messages: Vec<(i64, ais::Armoured)> =
        Vec::with_capacity(positions.len() + statics.len());
    for p in positions {
        let fields = ais::PositionFields {
            mmsi: p.mmsi,
            latitude_deg: p.latitude_deg,
            longitude_deg: p.longitude_deg,
            sog_knots: Some(p.sog_knots),
            cog_deg: p.cog_deg,
            heading_deg: p.heading_deg,
            // A whole UTC second: report_ns is one.
            second: (p.report_ns.div_euclid(1_000_000_000).rem_euclid(60)) as u8,
        };
        let armoured = match p.class {
            AisShipClass::A => ais::class_a_position(1, &fields),
            AisShipClass::B => ais::class_b_position(&fields),
        };
        messages.push((p.receive_ns, armoured));
    }
    for s in statics {
        let fields = ais::StaticFields {
            mmsi: s.mmsi,
            name: s.name.clone(),
            call_sign: String::new(),
            ship_type: 70,
            // Validated as whole metres within AIS's ranges.
            dimensions_m: s.dimensions_m.map(|d| d as u16),
        };
        match s.class {
            AisShipClass::A => messages.push((s.receive_ns, ais::static_and_voyage(&fields))),
            AisShipClass::B => {
                messages.push((s.receive_ns, ais::static_report_a(s.mmsi, &s.name)));
                messages.push((s.receive_ns + 1_000_000, ais::static_report_b(&fields)));
            }
        }
    }
    messages.sort_by_key(|m| m.0);
    let mut out = Vec::with_capacity(messages.len());
    let mut sequence = 0u8;
    for (k, (receive_ns, armoured)) in messages.iter().enumerate() {
        let channel = if k % 2 == 0 { 'A' } else { 'B' };
        let seconds = (receive_ns.div_euclid(1_000_000) as f64) * 1e-3;
        let tagged = ais::tagged_lines(seconds, armoured, channel, sequence);
        if tagged.len() > 1 {
            sequence = (sequence + 1) % 10;
        }
        out.push((*receive_ns, tagged));
    }
    out
}
