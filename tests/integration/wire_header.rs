//! The C header clients use (deploy/include/sonorient.h) against the Rust wire types:
//! the header is compiled with the system C compiler, which prints every size and offset;
//! the iceoryx2 type names are read from the header's comments.

use crate::common;

use std::mem::{offset_of, size_of};
use std::process::Command;

use iceoryx2::prelude::ZeroCopySend;
use sonorient::wire::*;

const HEADER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/include/sonorient.h");

/// (struct, field, Rust offset) for every field, and (struct, Rust size).
macro_rules! layout {
    ($($t:ident { $($f:ident),* $(,)? })*) => {{
        let mut fields: Vec<(&str, &str, usize)> = Vec::new();
        let mut sizes: Vec<(&str, usize)> = Vec::new();
        $(
            $( fields.push((stringify!($t), stringify!($f), offset_of!($t, $f))); )*
            sizes.push((stringify!($t), size_of::<$t>()));
        )*
        (fields, sizes)
    }};
}

#[test]
fn the_c_header_has_the_rust_layouts() {
    let (fields, sizes) = layout! {
        SonorientFrameHeader { layout_version, channels, samples_per_channel, flags, sequence, timestamp_ns, sample_rate_hz }
        SonorientGpsFix { layout_version, quality, timestamp_ns, latitude_deg, longitude_deg, hdop, source_id }
        SonorientBearing { layout_version, frequency_index, timestamp_ns, frequency_hz, xi, peak_over_floor_db, eigen_ratio_db, snapshots, flags }
        SonorientFrequencyEstimate { frequency_hz, orientation_deg, lag_s, eta, delta_deg, pairs, ci95_lo_deg, ci95_hi_deg }
        SonorientOrientation { layout_version, frequencies, timestamp_ns, orientation_deg, u, v, lag_s, eta, delta_deg, pairs, sequence, ci95_lo_deg, ci95_hi_deg, warnings, progress, per_frequency }
        SonorientStatus { layout_version, state, timestamp_ns, last_frame_ns, last_fix_ns, frame_rate_hz, frames, sequence_gaps, frames_rejected_channels, frames_rejected_sample_rate, frames_rejected_non_finite, frames_rejected_empty, frames_rejected_malformed, fixes, fixes_rejected_quality, fixes_rejected_range, fixes_rejected_backwards, fixes_rejected_speed, fixes_rejected_malformed, bearings, pairs, stream_restarts, latency_median_us, latency_p99_us, latency_bearings }
        SonorientFrequencyDetail { state, eta_in_range, side, reserved, inputs_used, inputs_excluded }
        SonorientEstimateDetail { layout_version, frequencies, sequence, method, reserved, per_frequency, next_leg_course_deg, next_leg_duration_s, next_leg_half_width_deg }
        SonorientTrafficShip { mmsi, lines, in_combination, reserved, orientation_deg, ci95_lo_deg, ci95_hi_deg, lag_s, orientation_at_common_lag_deg, bearings }
        SonorientTraffic { layout_version, ships, sequence, ships_used, passes, change, ships_heard, change_after_ns, change_before_ns, before_deg, before_sigma_deg, after_deg, after_sigma_deg, lag_ci95_s, lines, lines_associated, lines_without_ship, lines_ambiguous, ais_positions, ais_refused, ship }
    };
    // INTERFACE.md section 6 fixes the inputs at 40 bytes each.
    assert_eq!(size_of::<SonorientFrameHeader>(), 40);
    assert_eq!(size_of::<SonorientGpsFix>(), 40);

    let dir = common::scratch();
    let mut c = String::from("#include <stdio.h>\n#include <stddef.h>\n");
    c += &format!("#include \"{HEADER}\"\nint main(void) {{\n");
    for (t, f, _) in &fields {
        c += &format!("printf(\"{t}.{f} %zu\\n\", offsetof({t}, {f}));\n");
    }
    for (t, _) in &sizes {
        c += &format!("printf(\"{t} %zu\\n\", sizeof({t}));\n");
    }
    c += "printf(\"MAX_FREQUENCIES %d\\n\", SONORIENT_MAX_FREQUENCIES);\n";
    c += "printf(\"MAX_TRAFFIC_SHIPS %d\\n\", SONORIENT_MAX_TRAFFIC_SHIPS);\n";
    c += "printf(\"LAYOUT_VERSION %d\\n\", SONORIENT_LAYOUT_VERSION);\n";
    c += "printf(\"ESTIMATE_DETAIL_LAYOUT_VERSION %d\\n\", SONORIENT_ESTIMATE_DETAIL_LAYOUT_VERSION);\nreturn 0;\n}\n";
    let src = dir.path().join("layout.c");
    let exe = dir.path().join("layout");
    std::fs::write(&src, c).unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = Command::new(&cc)
        .args(["-std=c99", "-Wall", "-Werror", "-o"])
        .arg(&exe)
        .arg(&src)
        .output()
        .unwrap_or_else(|e| panic!("the C compiler `{cc}` is needed for this test: {e}"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed = String::from_utf8(Command::new(&exe).output().unwrap().stdout).unwrap();
    let mut expected = String::new();
    for (t, f, off) in &fields {
        expected += &format!("{t}.{f} {off}\n");
    }
    for (t, size) in &sizes {
        expected += &format!("{t} {size}\n");
    }
    expected += &format!(
        "MAX_FREQUENCIES {MAX_FREQUENCIES}\nMAX_TRAFFIC_SHIPS {MAX_TRAFFIC_SHIPS}\nLAYOUT_VERSION {LAYOUT_VERSION}\nESTIMATE_DETAIL_LAYOUT_VERSION {ESTIMATE_DETAIL_LAYOUT_VERSION}\n"
    );
    assert_eq!(printed, expected);
}

#[test]
fn the_c_header_names_the_iceoryx2_types() {
    let header = std::fs::read_to_string(HEADER).unwrap();
    // Every "iceoryx2 type name: "X"" comment precedes `typedef struct X`.
    let mut named = Vec::new();
    for part in header.split("iceoryx2 type name: \"").skip(1) {
        let name = part.split('"').next().unwrap();
        let after = &part[name.len()..];
        let typedef = after.split("typedef struct ").nth(1).unwrap();
        assert!(typedef.starts_with(name), "comment {name} on {typedef:.40}");
        named.push(name.to_string());
    }
    // SAFETY: type_name only returns the string given to #[type_name].
    let rust = unsafe {
        [
            SonorientFrameHeader::type_name(),
            SonorientGpsFix::type_name(),
            SonorientBearing::type_name(),
            SonorientFrequencyEstimate::type_name(),
            SonorientOrientation::type_name(),
            SonorientStatus::type_name(),
            SonorientFrequencyDetail::type_name(),
            SonorientEstimateDetail::type_name(),
            SonorientTrafficShip::type_name(),
            SonorientTraffic::type_name(),
        ]
    };
    assert_eq!(named, rust);
    assert_eq!(unsafe { f32::type_name() }, "f32");
}
