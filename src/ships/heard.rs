//! Test truth: the frequency heard at the array from a tone on a moving source, from the
//! solved emission times alone (phase is f0 t_e at emission), independent of the Doppler
//! formula `doppler` fits.

/// The emission time of the sound from `route` (East, North at GPS time t), `height_m`
/// above the array's plane, that reaches the origin at GPS time `arrival`: bisection.
pub fn emission_time(route: &dyn Fn(f64) -> [f64; 2], height_m: f64, arrival: f64, c: f64) -> f64 {
    let (mut lo, mut hi) = (arrival - 60.0, arrival);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        let p = route(mid);
        let r = (p[0] * p[0] + p[1] * p[1] + height_m * height_m).sqrt();
        if mid + r / c > arrival {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The frequency heard at `arrival` of a tone `f0` emitted on `route`: f0 d(t_e)/dt, by a
/// central difference of the solved emission times.
pub fn heard_hz(
    route: &dyn Fn(f64) -> [f64; 2],
    height_m: f64,
    arrival: f64,
    f0: f64,
    c: f64,
) -> f64 {
    let h = 1e-3;
    let later = emission_time(route, height_m, arrival + h, c);
    let earlier = emission_time(route, height_m, arrival - h, c);
    f0 * (later - earlier) / (2.0 * h)
}
