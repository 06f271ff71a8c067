//! WGS84 geodetic <-> ECEF <-> local East-North-Up (INTERFACE.md section 1): the local
//! frame is the plane tangent to the ellipsoid at the array's reference point (subarray
//! sensor 0), reached through ECEF rather than by scaling latitude and longitude.

/// WGS84 semi-major axis, metres.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// First eccentricity squared, e^2 = f (2 - f).
const E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// Earth-centred, Earth-fixed coordinates (metres) of a geodetic point.
pub fn geodetic_to_ecef(latitude_deg: f64, longitude_deg: f64, height_m: f64) -> [f64; 3] {
    let (sin_lat, cos_lat) = latitude_deg.to_radians().sin_cos();
    let (sin_lon, cos_lon) = longitude_deg.to_radians().sin_cos();
    // Prime-vertical radius of curvature.
    let n = WGS84_A / (1.0 - E2 * sin_lat * sin_lat).sqrt();
    [
        (n + height_m) * cos_lat * cos_lon,
        (n + height_m) * cos_lat * sin_lon,
        (n * (1.0 - E2) + height_m) * sin_lat,
    ]
}

/// Geodetic latitude, longitude (degrees) and ellipsoidal height (metres) of an ECEF point.
///
/// Fixed-point iteration on latitude, tan(lat) = (z + e^2 N sin lat) / p, started from
/// Bowring's estimate; near the ellipsoid each step shrinks the error by about e^2 (~1/150),
/// so a handful of steps reach machine precision. The height is taken as
/// p cos(lat) + z sin(lat) - a sqrt(1 - e^2 sin^2 lat), which stays accurate at the poles
/// (unlike p / cos(lat) - N).
pub fn ecef_to_geodetic(ecef: [f64; 3]) -> (f64, f64, f64) {
    let [x, y, z] = ecef;
    let p = x.hypot(y);
    let longitude = y.atan2(x);
    // Bowring's initial latitude through the parametric latitude.
    let b = WGS84_A * (1.0 - WGS84_F);
    let ep2 = E2 / (1.0 - E2);
    let beta = (WGS84_A * z).atan2(b * p);
    let (sb, cb) = beta.sin_cos();
    let mut latitude = (z + ep2 * b * sb * sb * sb).atan2(p - E2 * WGS84_A * cb * cb * cb);
    for _ in 0..10 {
        let s = latitude.sin();
        let n = WGS84_A / (1.0 - E2 * s * s).sqrt();
        let next = (z + E2 * n * s).atan2(p);
        let done = (next - latitude).abs() < 1e-15;
        latitude = next;
        if done {
            break;
        }
    }
    let (s, c) = latitude.sin_cos();
    let height = p * c + z * s - WGS84_A * (1.0 - E2 * s * s).sqrt();
    (latitude.to_degrees(), longitude.to_degrees(), height)
}

/// The local East-North-Up frame tangent to WGS84 at a reference point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnuFrame {
    origin_ecef: [f64; 3],
    /// Rows: the East, North and Up unit vectors in ECEF.
    rotation: [[f64; 3]; 3],
}

impl EnuFrame {
    /// The frame at the given reference point (the array's subarray sensor 0).
    pub fn new(latitude_deg: f64, longitude_deg: f64, height_m: f64) -> Self {
        let (sin_lat, cos_lat) = latitude_deg.to_radians().sin_cos();
        let (sin_lon, cos_lon) = longitude_deg.to_radians().sin_cos();
        EnuFrame {
            origin_ecef: geodetic_to_ecef(latitude_deg, longitude_deg, height_m),
            rotation: [
                [-sin_lon, cos_lon, 0.0],
                [-sin_lat * cos_lon, -sin_lat * sin_lon, cos_lat],
                [cos_lat * cos_lon, cos_lat * sin_lon, sin_lat],
            ],
        }
    }

    /// East, North, Up metres of a geodetic point relative to the reference point.
    pub fn to_enu(&self, latitude_deg: f64, longitude_deg: f64, height_m: f64) -> [f64; 3] {
        let p = geodetic_to_ecef(latitude_deg, longitude_deg, height_m);
        let d = [
            p[0] - self.origin_ecef[0],
            p[1] - self.origin_ecef[1],
            p[2] - self.origin_ecef[2],
        ];
        let r = &self.rotation;
        [0, 1, 2].map(|i| r[i][0] * d[0] + r[i][1] * d[1] + r[i][2] * d[2])
    }

    /// Latitude, longitude (degrees, longitude in [-180, 180]) and height (metres) of a
    /// local East, North, Up point.
    pub fn to_geodetic(&self, east: f64, north: f64, up: f64) -> (f64, f64, f64) {
        let r = &self.rotation;
        let o = &self.origin_ecef;
        // The rotation is orthonormal: its transpose takes ENU back to ECEF.
        let ecef = [0, 1, 2].map(|j| o[j] + r[0][j] * east + r[1][j] * north + r[2][j] * up);
        ecef_to_geodetic(ecef)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// (origin lat, lon, h), (point lat, lon, h), expected [e, n, u]: computed with
    /// pymap3d 3.2.0 `geodetic2enu` (WGS84), not by this module.
    #[allow(clippy::type_complexity)]
    const PYMAP3D_GEODETIC2ENU: &[((f64, f64, f64), (f64, f64, f64), [f64; 3])] = &[
        (
            (54.6, 18.8, 0.0),
            (54.61, 18.81, 0.0),
            [646.1334172050224, 1113.208336305886, -0.12980498846195587],
        ),
        (
            (54.6, 18.8, 0.0),
            (54.5, 18.9, -20.0),
            [6478.7210150287265, -11126.872894459757, -32.98913774483117],
        ),
        (
            (54.6, 18.8, 0.0),
            (54.7, 18.5, 10.0),
            [-19341.156210134046, 11172.992960406451, -29.04627234391137],
        ),
        (
            (54.6, 18.8, 0.0),
            (54.55, 18.95, 5.0),
            [9706.2471436214, -5555.431225274926, -4.78856074966734],
        ),
        (
            (54.6, 18.8, 0.0),
            (54.78, 18.8, 0.0),
            [
                4.729372449219227e-11,
                20037.172817586677,
                -31.47450015443792,
            ],
        ),
        (
            (54.6, 18.8, 0.0),
            (54.6, 18.6, 0.0),
            [-12925.809673969865, 18.389133607341897, -13.068477029305663],
        ),
        // Across the antimeridian.
        (
            (-16.5, 179.95, 12.0),
            (-16.45, -179.9, 3.0),
            [16018.720604429629, 5527.228425913964, -31.519286251056656],
        ),
        // Over the North pole.
        (
            (89.95, 30.0, 0.0),
            (89.99, -150.0, 100.0),
            [0.0, 6701.742253976357, 96.49097563704314],
        ),
    ];

    #[test]
    fn to_enu_matches_pymap3d_to_a_millimetre() {
        for &((olat, olon, oh), (lat, lon, h), expected) in PYMAP3D_GEODETIC2ENU {
            let enu = EnuFrame::new(olat, olon, oh).to_enu(lat, lon, h);
            for i in 0..3 {
                assert!(
                    (enu[i] - expected[i]).abs() < 1e-3,
                    "origin ({olat}, {olon}) point ({lat}, {lon}): {enu:?} vs {expected:?}"
                );
            }
        }
    }

    #[test]
    fn to_geodetic_matches_pymap3d_enu2geodetic() {
        // pymap3d 3.2.0 `enu2geodetic` at origin (54.6, 18.8, 0).
        let frame = EnuFrame::new(54.6, 18.8, 0.0);
        let cases = [
            (
                [1000.0, 2000.0, -5.0],
                (54.61796584286903, 18.81547971386126, -4.608201225530449),
            ),
            (
                [-15000.0, 8000.0, 30.0],
                (54.671643524390696, 18.56749962053924, 52.616161815626285),
            ),
        ];
        for ([e, n, u], (lat, lon, h)) in cases {
            let (glat, glon, gh) = frame.to_geodetic(e, n, u);
            assert!((glat - lat).abs() < 1e-9, "{glat} vs {lat}");
            assert!((glon - lon).abs() < 1e-9, "{glon} vs {lon}");
            assert!((gh - h).abs() < 1e-3, "{gh} vs {h}");
        }
    }

    #[test]
    fn ecef_of_the_equator_and_pole_are_the_axes() {
        // Independent: the equator at longitude 0 lies at x = a; the pole at z = b.
        let p = geodetic_to_ecef(0.0, 0.0, 0.0);
        assert!((p[0] - WGS84_A).abs() < 1e-9 && p[1].abs() < 1e-9 && p[2].abs() < 1e-9);
        let b = WGS84_A * (1.0 - WGS84_F);
        let q = geodetic_to_ecef(90.0, 0.0, 10.0);
        assert!(q[0].abs() < 1e-6 && (q[2] - (b + 10.0)).abs() < 1e-9);
        let (lat, _, h) = ecef_to_geodetic([0.0, 0.0, b + 10.0]);
        assert!((lat - 90.0).abs() < 1e-12 && (h - 10.0).abs() < 1e-9);
    }

    proptest! {
        #[test]
        fn round_trip_to_a_nanodegree(
            olat in -89.5f64..89.5, olon in -180.0f64..180.0,
            dlat in -0.2f64..0.2, dlon in -0.2f64..0.2, h in -100.0f64..100.0,
        ) {
            let frame = EnuFrame::new(olat, olon, 0.0);
            let (lat, lon) = (olat + dlat, olon + dlon);
            let enu = frame.to_enu(lat, lon, h);
            let (lat2, lon2, h2) = frame.to_geodetic(enu[0], enu[1], enu[2]);
            prop_assert!((lat2 - lat).abs() < 1e-9, "{} vs {}", lat2, lat);
            // Longitude may come back wrapped into [-180, 180].
            let wrapped = (lon2 - lon + 540.0).rem_euclid(360.0) - 180.0;
            prop_assert!(wrapped.abs() < 1e-9 && (h2 - h).abs() < 1e-3);
        }

        #[test]
        fn geodetic_ecef_round_trip(lat in -90.0f64..=90.0, lon in -179.99f64..179.99,
                                    h in -1000.0f64..10_000.0) {
            let (l2, o2, h2) = ecef_to_geodetic(geodetic_to_ecef(lat, lon, h));
            prop_assert!((l2 - lat).abs() < 1e-9 && (h2 - h).abs() < 1e-3);
            if lat.abs() < 89.999 {
                prop_assert!((o2 - lon).abs() < 1e-9);
            }
        }
    }
}
