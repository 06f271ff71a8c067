//! The keys of lines found, not configured (`bearing.frequencies_hz = "auto"`): the band,
//! the line count and the long-integration spectrum. Checked whether or not "auto" is
//! chosen, so that a file stays valid when it is switched on.

use super::*;

/// The most lines `bearing.max_lines` may follow at once: each is a MUSIC estimate per
/// update and a covariance per snapshot; 64 covers the lines of several ships.
pub const MAX_LINES: usize = 64;

impl Config {
    pub(super) fn validate_lines(
        &self,
        bad: &dyn Fn(&str, String) -> ConfigError,
    ) -> Result<(), ConfigError> {
        let (a, b) = (&self.array, &self.bearing);
        let [low, high] = b.band_hz;
        if !(low.is_finite() && high.is_finite() && low < high) {
            return Err(bad(
                "bearing.band_hz",
                format!("[{low}, {high}] Hz is not a band [lowest, highest]"),
            ));
        }
        // As for a listed frequency: a line within one snapshot bin of 0 Hz has no phase.
        if low * b.snapshot_s < 1.0 {
            return Err(bad(
                "bearing.band_hz",
                format!(
                    "lowest {low} Hz is within one spectral bin ({} Hz at snapshot_s = {} s) \
                     of 0 Hz",
                    1.0 / b.snapshot_s,
                    b.snapshot_s
                ),
            ));
        }
        // d <= c / (2 f): beyond it the scan over xi in [-1, 1] sees grating lobes.
        let alias_hz = a.sound_speed_mps / (2.0 * a.spacing_m);
        if high > alias_hz {
            return Err(bad(
                "bearing.band_hz",
                format!(
                    "highest {high} Hz is above c / (2 d) = {alias_hz} Hz \
                     (array.sound_speed_mps / (2 array.spacing_m)), where bearings alias"
                ),
            ));
        }
        if !(1..=MAX_LINES).contains(&b.max_lines) {
            return Err(bad(
                "bearing.max_lines",
                format!("{} is not in 1..={MAX_LINES}", b.max_lines),
            ));
        }
        // 20 s: the segment buffer is sensors x segment samples, 88 MB at 48 kHz.
        let segment = b.lofar_segment_s;
        if !(segment.is_finite() && (0.1..=20.0).contains(&segment)) {
            return Err(bad(
                "bearing.lofar_segment_s",
                format!("{segment} s is not in [0.1, 20]"),
            ));
        }
        if high - low < 2.0 / segment {
            return Err(bad(
                "bearing.band_hz",
                format!(
                    "[{low}, {high}] Hz is narrower than two spectral bins ({} Hz each at \
                     lofar_segment_s = {segment} s)",
                    1.0 / segment
                ),
            ));
        }
        let integration = b.lofar_integration_s;
        if !(integration.is_finite() && integration >= segment && integration <= 600.0) {
            return Err(bad(
                "bearing.lofar_integration_s",
                format!("{integration} s is not between one segment ({segment} s) and 600 s"),
            ));
        }
        if !(b.line_snr_db.is_finite() && (0.0..=60.0).contains(&b.line_snr_db)) {
            return Err(bad(
                "bearing.line_snr_db",
                format!("{} dB is not in [0, 60]", b.line_snr_db),
            ));
        }
        let accel = b.line_range_accel_mps2;
        if !(accel.is_finite() && accel > 0.0 && accel <= 10.0) {
            return Err(bad(
                "bearing.line_range_accel_mps2",
                format!("{accel} m/s^2 is not in (0, 10]"),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn error_of(from: &str, to: &str) -> String {
        let text = DEFAULT_CONFIG_TOML.replace(from, to);
        assert_ne!(
            text, DEFAULT_CONFIG_TOML,
            "{from} is not in the shipped config"
        );
        match Config::from_toml_str(&text, "t.toml") {
            Ok(_) => panic!("{to} was accepted"),
            Err(e) => e.to_string(),
        }
    }

    /// With AIS on and no list, the lines are found: "auto" is the default; without AIS
    /// (or with a list) the key stays required as it was.
    #[test]
    fn frequencies_default_to_auto_when_ais_is_on() {
        let list = "frequencies_hz = [444.0, 666.0, 702.0]\n";
        let listen = ("udp_listen = \"\"", "udp_listen = \"127.0.0.1:10110\"");
        let ais_no_list = DEFAULT_CONFIG_TOML
            .replace(list, "")
            .replace(listen.0, listen.1);
        let c = Config::from_toml_str(&ais_no_list, "t").unwrap();
        assert_eq!(c.bearing.frequencies_hz, Frequencies::Auto);
        assert_eq!(c.ais.udp_listen, "127.0.0.1:10110");
        let ais_and_list = DEFAULT_CONFIG_TOML.replace(listen.0, listen.1);
        let c = Config::from_toml_str(&ais_and_list, "t").unwrap();
        assert_eq!(c.bearing.frequencies_hz.len(), 3);
        let err = error_of(list, "");
        assert!(err.contains("frequencies_hz"), "{err}");
        // A wrong key still named on this path.
        let err = Config::from_toml_str(
            &ais_no_list.replace("[bearing]", "[bearing]\nbogus = 1"),
            "t",
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("bogus"), "{err}");
    }

    #[test]
    fn the_shipped_line_keys_and_auto() {
        let b = Config::default().bearing;
        assert_eq!(b.band_hz, [100.0, 740.0]);
        // c / (2 d) of the shipped array.
        let a = Config::default().array;
        assert_eq!(b.band_hz[1], a.sound_speed_mps / (2.0 * a.spacing_m));
        assert_eq!(
            (b.max_lines, b.lofar_segment_s, b.lofar_integration_s),
            (8, 1.0, 8.0)
        );
        assert_eq!((b.line_snr_db, b.line_range_accel_mps2), (8.0, 0.5));
        let list = "frequencies_hz = [444.0, 666.0, 702.0]";
        let auto = DEFAULT_CONFIG_TOML.replace(list, "frequencies_hz = \"auto\"");
        let c = Config::from_toml_str(&auto, "t").unwrap();
        assert_eq!(c.bearing.frequencies_hz, Frequencies::Auto);
        assert!(c.bearing.frequencies_hz.is_empty(), "auto reads as no list");
        let err = c.bearing.frequency_list().unwrap_err().to_string();
        assert!(err.contains("bearing.frequencies_hz"), "{err}");
        // Both forms go back to what they were read from.
        let back = toml::to_string(&c.bearing).unwrap();
        assert!(back.contains("frequencies_hz = \"auto\""), "{back}");
        let listed = Config::default().bearing;
        assert_eq!(listed.frequency_list().unwrap(), &[444.0, 666.0, 702.0]);
        let back: BearingConfig = toml::from_str(&toml::to_string(&listed).unwrap()).unwrap();
        assert_eq!(back, listed);
    }

    #[test]
    fn line_keys_out_of_range_are_named() {
        let list = "frequencies_hz = [444.0, 666.0, 702.0]";
        for (from, to, key) in [
            (list, "frequencies_hz = \"many\"", "frequencies_hz"),
            (list, "frequencies_hz = 444.0", "frequencies_hz"),
            (
                "band_hz = [100.0, 740.0]",
                "band_hz = [740.0, 100.0]",
                "bearing.band_hz",
            ),
            (
                "band_hz = [100.0, 740.0]",
                "band_hz = [100.0, 800.0]",
                "bearing.band_hz",
            ),
            (
                "band_hz = [100.0, 740.0]",
                "band_hz = [4.0, 740.0]",
                "bearing.band_hz",
            ),
            (
                "band_hz = [100.0, 740.0]",
                "band_hz = [100.0, 101.0]",
                "bearing.band_hz",
            ),
            ("band_hz = [100.0, 740.0]", "band_hz = [100.0]", "band_hz"),
            (
                "band_hz = [100.0, 740.0]",
                "band_hz = [1.0, 2.0, 3.0]",
                "band_hz",
            ),
            ("max_lines = 8", "max_lines = 0", "bearing.max_lines"),
            ("max_lines = 8", "max_lines = 65", "bearing.max_lines"),
            (
                "lofar_segment_s = 1.0",
                "lofar_segment_s = 0.01",
                "bearing.lofar_segment_s",
            ),
            (
                "lofar_integration_s = 8.0",
                "lofar_integration_s = 0.5",
                "bearing.lofar_integration_s",
            ),
            (
                "line_snr_db = 8.0",
                "line_snr_db = -1.0",
                "bearing.line_snr_db",
            ),
            (
                "line_snr_db = 8.0",
                "line_snr_db = nan",
                "bearing.line_snr_db",
            ),
            (
                "line_range_accel_mps2 = 0.5",
                "line_range_accel_mps2 = 0.0",
                "bearing.line_range_accel_mps2",
            ),
        ] {
            let err = error_of(from, to);
            assert!(err.contains(key), "{to}: {err}");
        }
        // An "auto" config is checked as well: its band against the array's spacing.
        let auto = DEFAULT_CONFIG_TOML
            .replace(
                "frequencies_hz = [444.0, 666.0, 702.0]",
                "frequencies_hz = \"auto\"",
            )
            .replace("spacing_m = 1.0", "spacing_m = 2.0");
        let err = Config::from_toml_str(&auto, "t").unwrap_err().to_string();
        assert!(
            err.contains("bearing.band_hz") && err.contains("370"),
            "{err}"
        );
    }
}
