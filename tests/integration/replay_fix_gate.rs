//! Issue 11 item 6: the WAV replay gates fixes as the daemon does. Runs of 3 or 5 fixes
//! jumped 10 km or 900 m (consistent with each other) on the default scenario leave the
//! estimate within a few thousandths of a degree of the clean replay (-35.2063; truth
//! -35.20). Before the gate, 5 fixes moved 10 km gave -38.54 deg.
//!
//! Measured (debug build, before the course velocity was smoothed, issue 12): clean
//! -35.210436; 5 x 10 km -35.209293; 3 x 10 km -35.210602; 5 x 900 m -35.209293. Clean
//! since: -35.206254. The bound, 0.0035 deg, is 3x the largest shift (0.00114 deg: the
//! refused fixes leave a 5 s hole in the track).

use crate::common;

use common::sonorient;

/// The NMEA checksum of a sentence body.
fn checksum(body: &str) -> String {
    format!("{:02X}", body.bytes().fold(0u8, |a, b| a ^ b))
}

/// `log` with the latitude of fixes `first..first + count` (counted by RMC) moved
/// `north_m` north, checksums rewritten.
fn jumped(log: &str, first: usize, count: usize, north_m: f64) -> String {
    let mut out = String::new();
    let mut k: isize = -1;
    for line in log.lines() {
        let star = line.find('*').expect("a checksum");
        let mut f: Vec<String> = line[1..star].split(',').map(str::to_string).collect();
        let rmc = f[0].ends_with("RMC");
        if rmc {
            k += 1;
        }
        if k >= first as isize && k < (first + count) as isize {
            let i = if rmc { 3 } else { 2 };
            let deg: f64 = f[i][..2].parse().unwrap();
            let min: f64 = f[i][2..].parse().unwrap();
            let lat = deg + min / 60.0 + north_m / 111_400.0;
            let d = lat.trunc();
            f[i] = format!("{:02}{:09.6}", d as u32, (lat - d) * 60.0);
        }
        let body = f.join(",");
        out.push_str(&format!("${body}*{}\n", checksum(&body)));
    }
    out
}

fn replay(dir: &std::path::Path, gps: &std::path::Path) -> f64 {
    let o = sonorient(&[
        "replay",
        "--wav",
        dir.join("frames.wav").to_str().unwrap(),
        "--start",
        "2026-06-01T10:00:00Z",
        "--gps",
        gps.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v["orientation_deg"].as_f64().expect("orientation_deg")
}

#[test]
fn short_runs_of_jumped_fixes_do_not_move_the_file_replay() {
    let scratch = common::scratch();
    let run = common::default_run();
    let track = std::fs::read_to_string(run.nmea()).unwrap();
    let clean = replay(&run.path, &run.nmea());
    // Against the truth, -35.20 deg: measured -0.006 deg off (-35.2063).
    assert!((clean - -35.20).abs() < 0.02, "{clean}");
    for (count, north_m) in [(5, 10_000.0), (3, 10_000.0), (5, 900.0)] {
        let gps = scratch.path().join(format!("jump-{count}-{north_m}.nmea"));
        std::fs::write(&gps, jumped(&track, 200, count, north_m)).unwrap();
        let alpha = replay(&run.path, &gps);
        assert!(
            (alpha - clean).abs() < 0.0035,
            "{count} fixes moved {north_m} m: {alpha} deg, clean {clean}"
        );
    }
}
