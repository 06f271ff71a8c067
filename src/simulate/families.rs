//! Route families for evaluation runs (issue 12 item 5): a straight pass, an L (one turn),
//! a U-turn (a reciprocal leg), a loiter (slow circles near one spot) and an endfire
//! crossing (the track crosses the array's axis line). Each is drawn from a random
//! generator within a band of horizontal ranges; turns are arcs (a ship turns on a
//! radius), drawn as chords of at most `ARC_STEP_DEG`.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

/// The widest chord of a drawn turn, degrees of heading.
const ARC_STEP_DEG: f64 = 2.0;
/// Draws tried before a family gives up finding a route within the range band.
const ATTEMPTS: usize = 200;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RouteFamily {
    Straight,
    LTurn,
    UTurn,
    Loiter,
    Endfire,
}

impl RouteFamily {
    pub const ALL: [RouteFamily; 5] = [
        RouteFamily::Straight,
        RouteFamily::LTurn,
        RouteFamily::UTurn,
        RouteFamily::Loiter,
        RouteFamily::Endfire,
    ];

    pub fn name(self) -> &'static str {
        match self {
            RouteFamily::Straight => "straight",
            RouteFamily::LTurn => "l-turn",
            RouteFamily::UTurn => "u-turn",
            RouteFamily::Loiter => "loiter",
            RouteFamily::Endfire => "endfire",
        }
    }

    pub fn from_name(name: &str) -> Option<RouteFamily> {
        RouteFamily::ALL.into_iter().find(|f| f.name() == name)
    }

    /// Whether the route turns (the lag and the orientation separate only then).
    pub fn turns(self) -> bool {
        !matches!(self, RouteFamily::Straight | RouteFamily::Endfire)
    }
}

/// A route drawn for a family: waypoints [East, North] metres from sensor 0, the speed,
/// and the smallest and largest horizontal range of the route.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawnRoute {
    pub route_m: Vec<[f64; 2]>,
    pub speed_mps: f64,
    pub min_range_m: f64,
    pub max_range_m: f64,
}

/// A path drawn as a turtle: legs and arcs from a start point and heading.
struct Turtle {
    points: Vec<[f64; 2]>,
    /// Heading, radians clockwise from North.
    heading: f64,
}

impl Turtle {
    fn new(start: [f64; 2], heading: f64) -> Turtle {
        Turtle {
            points: vec![start],
            heading,
        }
    }

    fn at(&self) -> [f64; 2] {
        self.points[self.points.len() - 1]
    }

    fn leg(&mut self, length: f64) -> &mut Turtle {
        let p = self.at();
        let (s, c) = self.heading.sin_cos();
        self.points.push([p[0] + length * s, p[1] + length * c]);
        self
    }

    /// Turns by `angle` radians (positive: to starboard) on a circle of `radius`.
    fn arc(&mut self, angle: f64, radius: f64) -> &mut Turtle {
        let steps = (angle.abs().to_degrees() / ARC_STEP_DEG).ceil().max(1.0) as usize;
        let d = angle / steps as f64;
        let chord = 2.0 * radius * (d.abs() / 2.0).sin();
        for _ in 0..steps {
            // A chord of the arc leaves along the mean of the headings at its ends.
            self.heading += d / 2.0;
            self.leg(chord);
            self.heading += d / 2.0;
        }
        self
    }
}

/// Smallest and largest distance from the origin to the polyline `points`.
pub fn range_band(points: &[[f64; 2]]) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = 0.0f64;
    for p in points {
        hi = hi.max(p[0].hypot(p[1]));
        lo = lo.min(p[0].hypot(p[1]));
    }
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        if len2 > 0.0 {
            let t = (-(a[0] * d[0] + a[1] * d[1]) / len2).clamp(0.0, 1.0);
            lo = lo.min((a[0] + t * d[0]).hypot(a[1] + t * d[1]));
        }
    }
    (lo, hi)
}

/// Draws a route of `family` covering `duration_s` for an array of orientation `alpha_deg`,
/// within horizontal ranges [`min_range_m`, `max_range_m`] of sensor 0; None when no draw
/// fits (a band too narrow for the family).
pub fn draw_route<R: Rng + ?Sized>(
    family: RouteFamily,
    rng: &mut R,
    alpha_deg: f64,
    duration_s: f64,
    min_range_m: f64,
    max_range_m: f64,
) -> Option<DrawnRoute> {
    let tau = std::f64::consts::TAU;
    let pi = std::f64::consts::PI;
    for _ in 0..ATTEMPTS {
        let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let (speed, points) = match family {
            RouteFamily::Straight | RouteFamily::LTurn | RouteFamily::UTurn => {
                let speed = rng.random_range(4.0..9.0);
                let length = speed * duration_s;
                // The closest approach of the first leg, its direction and where along the
                // leg the closest point falls.
                let closest =
                    rng.random_range(min_range_m..(0.6 * max_range_m).max(min_range_m * 1.01));
                let towards = rng.random_range(0.0..tau);
                let heading = towards + side * pi / 2.0;
                let first = match family {
                    RouteFamily::Straight => length,
                    _ => rng.random_range(0.35..0.6) * length,
                };
                let behind = rng.random_range(0.2..0.8) * first;
                let c = [closest * towards.sin(), closest * towards.cos()];
                let start = [c[0] - behind * heading.sin(), c[1] - behind * heading.cos()];
                let mut t = Turtle::new(start, heading);
                t.leg(first);
                match family {
                    RouteFamily::LTurn => {
                        let radius = rng.random_range(100.0..300.0);
                        let turn = side * rng.random_range(70.0f64..110.0).to_radians();
                        t.arc(turn, radius);
                        t.leg((length - first - turn.abs() * radius).max(0.2 * length));
                    }
                    RouteFamily::UTurn => {
                        let radius = rng.random_range(100.0..300.0);
                        t.arc(side * pi, radius);
                        t.leg((length - first - pi * radius).max(0.2 * length));
                    }
                    _ => {}
                }
                (speed, t.points)
            }
            RouteFamily::Loiter => {
                // Slow circles (one turning way, or a figure of eight) near one spot.
                let speed = rng.random_range(2.0..4.0);
                let radius = rng.random_range(150.0..400.0);
                let spot = rng.random_range(
                    (min_range_m + radius)..(0.6 * max_range_m).max(min_range_m + radius + 1.0),
                );
                let towards = rng.random_range(0.0..tau);
                let start = [spot * towards.sin(), spot * towards.cos()];
                let mut t = Turtle::new(start, rng.random_range(0.0..tau));
                let figure = rng.random_bool(0.5);
                let mut travelled = 0.0;
                let mut sign = side;
                while travelled < speed * duration_s * 1.05 {
                    t.arc(sign * tau, radius);
                    travelled += tau * radius;
                    if figure {
                        sign = -sign;
                    }
                }
                (speed, t.points)
            }
            RouteFamily::Endfire => {
                // A straight track crossing the axis line (either end) at `cross` metres
                // from the array, at 40 to 90 degrees to it, the crossing mid-run.
                let speed = rng.random_range(4.0..9.0);
                let length = speed * duration_s;
                let cross = rng
                    .random_range((min_range_m * 1.5)..(0.6 * max_range_m).max(min_range_m * 1.6));
                let end = if rng.random_bool(0.5) { 0.0 } else { pi };
                let axis = alpha_deg.to_radians() + end;
                let c = [cross * axis.sin(), cross * axis.cos()];
                let heading = axis + side * rng.random_range(40.0f64..90.0).to_radians();
                let behind = rng.random_range(0.35..0.65) * length;
                let start = [c[0] - behind * heading.sin(), c[1] - behind * heading.cos()];
                let mut t = Turtle::new(start, heading);
                t.leg(length);
                (speed, t.points)
            }
        };
        let (lo, hi) = range_band(&points);
        if lo >= min_range_m && hi <= max_range_m {
            return Some(DrawnRoute {
                route_m: points,
                speed_mps: speed,
                min_range_m: lo,
                max_range_m: hi,
            });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn heading(a: [f64; 2], b: [f64; 2]) -> f64 {
        (b[0] - a[0]).atan2(b[1] - a[1])
    }

    fn length(points: &[[f64; 2]]) -> f64 {
        super::super::scenario::route_length(points)
    }

    #[test]
    fn every_family_draws_within_the_band_and_keeps_its_shape() {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(3);
        for family in RouteFamily::ALL {
            for _ in 0..40 {
                let alpha = rng.random_range(-180.0..180.0);
                let r = draw_route(family, &mut rng, alpha, 240.0, 300.0, 5000.0)
                    .unwrap_or_else(|| panic!("{family:?} draws"));
                let p = &r.route_m;
                let (lo, hi) = range_band(p);
                assert!(lo >= 300.0 && hi <= 5000.0, "{family:?}: {lo} {hi}");
                assert!(
                    length(p) >= 0.999 * r.speed_mps * 240.0,
                    "{family:?} covers the run"
                );
                let first = heading(p[0], p[1]);
                let last = heading(p[p.len() - 2], p[p.len() - 1]);
                let turned = (last - first)
                    .sin()
                    .atan2((last - first).cos())
                    .abs()
                    .to_degrees();
                match family {
                    RouteFamily::Straight | RouteFamily::Endfire => {
                        assert_eq!(p.len(), 2);
                    }
                    RouteFamily::LTurn => assert!((69.0..111.0).contains(&turned), "{turned}"),
                    RouteFamily::UTurn => assert!(turned > 179.0, "{turned}"),
                    RouteFamily::Loiter => {
                        // Circles: the track stays within a diameter of its start.
                        let d = p.iter().map(|q| (q[0] - p[0][0]).hypot(q[1] - p[0][1]));
                        assert!(d.fold(0.0, f64::max) <= 801.0);
                    }
                }
                if family == RouteFamily::Endfire {
                    // The ends lie on either side of the axis line.
                    let n = [alpha.to_radians().sin(), alpha.to_radians().cos()];
                    let across = |q: [f64; 2]| n[0] * q[1] - n[1] * q[0];
                    assert!(across(p[0]) * across(p[1]) < 0.0, "crosses the axis line");
                }
            }
        }
        assert_eq!(RouteFamily::from_name("u-turn"), Some(RouteFamily::UTurn));
        assert_eq!(RouteFamily::from_name("x"), None);
    }
}
