//! The ship's route: a polyline in the local East-North frame travelled at constant speed,
//! starting at the first waypoint at GPS time 0 (start_utc) and held at both ends.

/// Half the distance along the route over which the heading turns through a waypoint.
pub const HEADING_SPAN_M: f64 = 5.0;

#[derive(Clone)]
pub struct Route {
    points: Vec<[f64; 2]>,
    /// Distance along the route to each waypoint; `cumulative[0] = 0`.
    cumulative: Vec<f64>,
    speed_mps: f64,
    /// The segment of the last look-up: the generator asks for nearby distances, so that
    /// a route of many waypoints (turns drawn as arcs) is searched only on a miss.
    hint: std::cell::Cell<usize>,
}

/// Segments either side of the hint tried before a binary search.
const HINT_REACH: usize = 4;

impl Route {
    /// `points` must not be empty (the scenario is validated before).
    pub fn new(points: &[[f64; 2]], speed_mps: f64) -> Route {
        let mut cumulative = Vec::with_capacity(points.len());
        let mut total = 0.0;
        cumulative.push(0.0);
        for w in points.windows(2) {
            total += (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            cumulative.push(total);
        }
        let points = if points.is_empty() {
            vec![[0.0, 0.0]]
        } else {
            points.to_vec()
        };
        cumulative.truncate(points.len());
        Route {
            points,
            cumulative,
            speed_mps,
            hint: std::cell::Cell::new(1),
        }
    }

    fn length(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// The segment `(i - 1, i)` that holds distance `s` in (0, length], if any.
    fn segment(&self, s: f64) -> Option<usize> {
        if !(s > 0.0 && s <= self.length()) {
            return None;
        }
        // The segment i holds s when cumulative[i - 1] < s <= cumulative[i].
        let holds = |i: usize| self.cumulative[i - 1] < s && s <= self.cumulative[i];
        let n = self.points.len();
        let h = self.hint.get();
        for i in h.saturating_sub(HINT_REACH).max(1)..(h + HINT_REACH + 1).min(n) {
            if holds(i) {
                self.hint.set(i);
                return Some(i);
            }
        }
        // First waypoint at or beyond s: i >= 1 since cumulative[0] = 0 < s, and
        // i < len since cumulative[len - 1] = length >= s.
        let i = self.cumulative.partition_point(|&c| c < s);
        let found = (i >= 1 && i < n).then_some(i);
        if let Some(i) = found {
            self.hint.set(i);
        }
        found
    }

    /// East, North metres at GPS time `t_s` (seconds from start_utc).
    pub fn position(&self, t_s: f64) -> [f64; 2] {
        self.position_at_distance((self.speed_mps * t_s).clamp(0.0, self.length()))
    }

    /// East, North metres at distance `s` in [0, length] along the route.
    fn position_at_distance(&self, s: f64) -> [f64; 2] {
        match self.segment(s) {
            None if s > 0.0 => self.points[self.points.len() - 1],
            None => self.points[0],
            Some(i) => {
                let (a, b) = (self.points[i - 1], self.points[i]);
                // cumulative[i] >= s > cumulative[i - 1]: the segment has positive length.
                let f =
                    (s - self.cumulative[i - 1]) / (self.cumulative[i] - self.cumulative[i - 1]);
                [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
            }
        }
    }

    /// The unit heading [East, North] at GPS time `t_s`, for the lever arm: the direction
    /// from the point `HEADING_SPAN_M` behind to the point as far ahead along the route
    /// (ends held), so that it turns continuously through a waypoint (over twice that
    /// distance) and is the leg's direction elsewhere. None on a route without length.
    pub fn heading(&self, t_s: f64) -> Option<[f64; 2]> {
        if self.length() <= 0.0 {
            return None;
        }
        let s = (self.speed_mps * t_s).clamp(0.0, self.length());
        let at = |s: f64| self.position_at_distance(s.clamp(0.0, self.length()));
        let (a, b) = (at(s - HEADING_SPAN_M), at(s + HEADING_SPAN_M));
        let (de, dn) = (b[0] - a[0], b[1] - a[1]);
        let norm = (de * de + dn * dn).sqrt();
        if norm > 1e-6 {
            return Some([de / norm, dn / norm]);
        }
        // An exact reversal at a waypoint: the leg's own direction.
        let i = self
            .segment(s.max(1e-9))
            .unwrap_or(1)
            .min(self.points.len() - 1);
        let (p, q) = (self.points[i - 1], self.points[i]);
        let len = (q[0] - p[0]).hypot(q[1] - p[1]);
        (len > 0.0).then(|| [(q[0] - p[0]) / len, (q[1] - p[1]) / len])
    }

    /// Velocity [East, North] m/s at GPS time `t_s`; zero while held at an end.
    pub fn velocity(&self, t_s: f64) -> [f64; 2] {
        let s = self.speed_mps * t_s;
        match self.segment(s) {
            Some(i) if s < self.length() => {
                let (a, b) = (self.points[i - 1], self.points[i]);
                let len = self.cumulative[i] - self.cumulative[i - 1];
                [
                    self.speed_mps * (b[0] - a[0]) / len,
                    self.speed_mps * (b[1] - a[1]) / len,
                ]
            }
            _ => [0.0, 0.0],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_along_a_right_angle_route() {
        let r = Route::new(&[[0.0, 0.0], [30.0, 40.0], [30.0, 0.0]], 5.0);
        assert_eq!(r.position(-3.0), [0.0, 0.0]);
        let p = r.position(5.0); // 25 m along the 50 m first leg
        assert!((p[0] - 15.0).abs() < 1e-12 && (p[1] - 20.0).abs() < 1e-12);
        let p = r.position(12.0); // 60 m: 10 m down the second leg
        assert!((p[0] - 30.0).abs() < 1e-12 && (p[1] - 30.0).abs() < 1e-12);
        assert_eq!(r.position(100.0), [30.0, 0.0]);
        assert_eq!(r.velocity(1.0), [3.0, 4.0]);
        assert_eq!(r.velocity(12.0), [0.0, -5.0]);
        assert_eq!(r.velocity(-1.0), [0.0, 0.0]);
        assert_eq!(r.velocity(100.0), [0.0, 0.0]);
    }

    #[test]
    fn heading_follows_the_legs_and_turns_continuously() {
        let r = Route::new(&[[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]], 10.0);
        let close = |h: Option<[f64; 2]>, e: [f64; 2]| {
            let h = h.expect("a heading");
            (h[0] - e[0]).abs() < 1e-12 && (h[1] - e[1]).abs() < 1e-12
        };
        assert!(close(r.heading(-5.0), [1.0, 0.0]));
        assert!(close(r.heading(5.0), [1.0, 0.0]));
        // At the corner: half way between east and north.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!(close(r.heading(10.0), [h, h]));
        assert!(close(r.heading(15.0), [0.0, 1.0]));
        assert!(close(r.heading(100.0), [0.0, 1.0]));
        assert_eq!(Route::new(&[[7.0, 8.0]], 5.0).heading(1.0), None);
        // An exact reversal keeps a heading.
        let u = Route::new(&[[0.0, 0.0], [100.0, 0.0], [0.0, 0.0]], 10.0);
        assert!(u.heading(10.0).is_some());
    }

    #[test]
    fn single_waypoint_and_repeated_waypoints_hold() {
        let r = Route::new(&[[7.0, 8.0]], 5.0);
        assert_eq!(r.position(10.0), [7.0, 8.0]);
        assert_eq!(r.velocity(10.0), [0.0, 0.0]);
        let r = Route::new(&[[0.0, 0.0], [0.0, 0.0], [0.0, 10.0]], 1.0);
        let p = r.position(4.0);
        assert!(p[0].abs() < 1e-12 && (p[1] - 4.0).abs() < 1e-12);
    }
}
