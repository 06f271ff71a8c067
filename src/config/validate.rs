//! The one validation of a config: every key's range, physical where physics sets it,
//! the relations between keys, and the memory the grids a key sizes would take. Errors
//! name the key. Everything downstream takes a validated config and does not re-check it.

use super::*;

/// The most cells (lags x etas) of the paper method's Delta(k, eta) surface per
/// frequency: at about 100 bytes a cell (sums and the cell's last solution), 1e7 cells are
/// 1 GB per frequency, the memory budget of the estimator.
pub const MAX_PAPER_GRID_CELLS: usize = 10_000_000;
/// The most channels of a frame: a WAV file's channel count is 16 bits.
pub const MAX_CHANNELS: usize = 65_535;
/// The most subarray sensors: MUSIC's eigendecomposition is O(M^3) per update.
pub const MAX_SENSORS: usize = 1024;
/// The largest source height the sine method's height model fits or takes, metres.
pub const MAX_SOURCE_HEIGHT_M: f64 = 2000.0;

impl Config {
    /// Checks every value's range and the relations between keys.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |key: &str, message: String| ConfigError::Invalid {
            origin: origin.to_string(),
            key: key.to_string(),
            message,
        };
        let a = &self.array;
        if !(a.latitude_deg.is_finite() && a.latitude_deg.abs() <= 90.0) {
            return Err(bad(
                "array.latitude_deg",
                format!("{} is not in [-90, 90]", a.latitude_deg),
            ));
        }
        if !(a.longitude_deg.is_finite() && a.longitude_deg.abs() <= 180.0) {
            return Err(bad(
                "array.longitude_deg",
                format!("{} is not in [-180, 180]", a.longitude_deg),
            ));
        }
        if !(1..=MAX_CHANNELS).contains(&a.channels) {
            return Err(bad(
                "array.channels",
                format!(
                    "{} is not in 1..={MAX_CHANNELS} (a WAV file's channel count is 16 bits)",
                    a.channels
                ),
            ));
        }
        if !(2..=MAX_SENSORS).contains(&a.sensors) {
            return Err(bad(
                "array.sensors",
                format!("{} is not in 2..={MAX_SENSORS}", a.sensors),
            ));
        }
        if a.first_channel
            .checked_add(a.sensors)
            .is_none_or(|end| end > a.channels)
        {
            let key = if a.first_channel >= a.channels {
                "array.first_channel"
            } else {
                "array.sensors"
            };
            return Err(bad(
                key,
                format!(
                    "first_channel {} + sensors {} exceeds channels {}",
                    a.first_channel, a.sensors, a.channels
                ),
            ));
        }
        // Hydrophone lines are spaced from centimetres to tens of metres; 1e-300 m once
        // validated and gave an orientation 130 deg off.
        if !(a.spacing_m.is_finite() && (1e-3..=100.0).contains(&a.spacing_m)) {
            return Err(bad(
                "array.spacing_m",
                format!(
                    "{} m is not a sensor spacing in [0.001, 100] m",
                    a.spacing_m
                ),
            ));
        }
        if !(a.sound_speed_mps.is_finite() && (1000.0..=2000.0).contains(&a.sound_speed_mps)) {
            return Err(bad(
                "array.sound_speed_mps",
                format!(
                    "{} m/s is not a sound speed in water (1000..2000)",
                    a.sound_speed_mps
                ),
            ));
        }

        let b = &self.bearing;
        // "auto" lists none here; its keys are checked with the line keys below.
        if !b.frequencies_hz.is_auto() && b.frequencies_hz.is_empty() {
            return Err(bad("bearing.frequencies_hz", "lists no frequency".into()));
        }
        if b.frequencies_hz.len() > MAX_FREQUENCIES {
            return Err(bad(
                "bearing.frequencies_hz",
                format!(
                    "{} frequencies; the orientation message carries at most {}",
                    b.frequencies_hz.len(),
                    MAX_FREQUENCIES
                ),
            ));
        }
        for (i, &f) in b.frequencies_hz.iter().enumerate() {
            if !(f.is_finite() && f > 0.0) {
                return Err(bad(
                    "bearing.frequencies_hz",
                    format!("entry {i} ({f}) is not a positive frequency"),
                ));
            }
            // d <= c / (2 f): beyond it the scan over xi in [-1, 1] sees grating lobes.
            if a.spacing_m.is_finite() && a.spacing_m > a.sound_speed_mps / (2.0 * f) {
                return Err(bad(
                    "bearing.frequencies_hz",
                    format!(
                        "{f} Hz: half a wavelength ({:.3} m) is shorter than array.spacing_m \
                         ({} m), so bearings would alias",
                        a.sound_speed_mps / (2.0 * f),
                        a.spacing_m
                    ),
                ));
            }
            if b.frequencies_hz[..i].contains(&f) {
                return Err(bad(
                    "bearing.frequencies_hz",
                    format!("{f} Hz is listed twice"),
                ));
            }
        }
        if !(b.snapshot_s.is_finite() && (1e-3..=60.0).contains(&b.snapshot_s)) {
            return Err(bad(
                "bearing.snapshot_s",
                format!("{} s is not in [0.001, 60]", b.snapshot_s),
            ));
        }
        // A tonal within one spectral bin of 0 Hz cannot be told from the DC offset.
        if let Some(&f) = b.frequencies_hz.iter().find(|&&f| f * b.snapshot_s < 1.0) {
            return Err(bad(
                "bearing.frequencies_hz",
                format!(
                    "{f} Hz is within one spectral bin ({} Hz at snapshot_s = {} s) of 0 Hz",
                    1.0 / b.snapshot_s,
                    b.snapshot_s
                ),
            ));
        }
        // One hour bounds the window buffer (sensors x update_s x rate) and k U in ns.
        if !(b.update_s.is_finite() && b.update_s >= b.snapshot_s && b.update_s <= 3600.0) {
            return Err(bad(
                "bearing.update_s",
                format!(
                    "{} s is not between one snapshot ({} s) and 3600 s",
                    b.update_s, b.snapshot_s
                ),
            ));
        }
        if b.update_s / b.snapshot_s > 4096.0 {
            return Err(bad(
                "bearing.snapshot_s",
                format!(
                    "{} snapshots per update (update_s / snapshot_s) exceed 4096",
                    (b.update_s / b.snapshot_s).round()
                ),
            ));
        }
        if let FftLen::Fixed(n) = b.fft_len {
            if !(8..=1 << 22).contains(&n) {
                return Err(bad(
                    "bearing.fft_len",
                    format!("{n} is not between 8 and 4194304"),
                ));
            }
        }
        if !(b.remembering_factor.is_finite() && (0.0..1.0).contains(&b.remembering_factor)) {
            return Err(bad(
                "bearing.remembering_factor",
                format!("{} is not in [0, 1)", b.remembering_factor),
            ));
        }
        if b.smoothing_subarrays == 0 || b.smoothing_subarrays >= a.sensors {
            return Err(bad(
                "bearing.smoothing_subarrays",
                format!(
                    "{} must be at least 1 and less than array.sensors ({})",
                    b.smoothing_subarrays, a.sensors
                ),
            ));
        }
        let smoothed = a.sensors - b.smoothing_subarrays + 1;
        if let Sources::Fixed(sources) = b.sources {
            if sources == 0 || sources >= smoothed {
                return Err(bad(
                    "bearing.sources",
                    format!(
                        "{sources} must be at least 1 and less than the smoothed size {smoothed}"
                    ),
                ));
            }
            let rank = b.smoothing_subarrays * if b.forward_backward { 2 } else { 1 };
            if sources > rank && sources > 1 {
                return Err(bad(
                    "bearing.sources",
                    format!(
                        "{sources} coherent sources need smoothing rank >= sources; smoothing \
                         gives {rank}"
                    ),
                ));
            }
        }
        if !(b.scan_step.is_finite() && b.scan_step > 0.0 && b.scan_step <= 0.1) {
            return Err(bad(
                "bearing.scan_step",
                format!("{} is not in (0, 0.1]", b.scan_step),
            ));
        }
        if !(b.refine_tolerance.is_finite()
            && b.refine_tolerance > 0.0
            && b.refine_tolerance <= b.scan_step)
        {
            return Err(bad(
                "bearing.refine_tolerance",
                format!("{} is not in (0, scan_step]", b.refine_tolerance),
            ));
        }

        self.validate_lines(&bad)?;

        let o = &self.orientation;
        for (key, n) in [
            ("orientation.bearings_kept", o.bearings_kept),
            ("orientation.fixes_kept", o.fixes_kept),
        ] {
            if !(16..=1_000_000).contains(&n) {
                return Err(bad(key, format!("{n} is not in [16, 1000000]")));
            }
        }
        if !o
            .source_offset_sigma_m
            .iter()
            .all(|x| x.is_finite() && (0.0..=1000.0).contains(x))
        {
            return Err(bad(
                "orientation.source_offset_sigma_m",
                format!(
                    "{:?} is not a pair of uncertainties between 0 and 1000 m",
                    o.source_offset_sigma_m
                ),
            ));
        }
        if !o
            .source_offset_m
            .iter()
            .all(|x| x.is_finite() && x.abs() <= 1000.0)
        {
            return Err(bad(
                "orientation.source_offset_m",
                format!(
                    "{:?} is not a pair of finite offsets within 1000 m",
                    o.source_offset_m
                ),
            ));
        }
        if !(o.gps_sigma_m.is_finite() && (0.0..=1000.0).contains(&o.gps_sigma_m)) {
            return Err(bad(
                "orientation.gps_sigma_m",
                format!("{} is not in [0, 1000] m", o.gps_sigma_m),
            ));
        }
        if !(o.target_ci_deg.is_finite() && o.target_ci_deg > 0.0 && o.target_ci_deg <= 90.0) {
            return Err(bad(
                "orientation.target_ci_deg",
                format!("{} is not a half-width in (0, 90] deg", o.target_ci_deg),
            ));
        }
        if !(o.max_ship_accel_mps2.is_finite() && o.max_ship_accel_mps2 > 0.0) {
            return Err(bad(
                "orientation.max_ship_accel_mps2",
                format!("{} is not a positive acceleration", o.max_ship_accel_mps2),
            ));
        }
        if o.method == Method::Sine && !(o.eta_min > 0.0 && o.eta_max >= o.eta_min) {
            return Err(bad(
                "orientation.eta_min",
                format!("eta range [{}, {}] is empty", o.eta_min, o.eta_max),
            ));
        }
        if self.orientation.pairs_kept > 10_000_000 {
            return Err(bad(
                "orientation.pairs_kept",
                format!(
                    "{} exceeds 10000000 (560 MB per frequency)",
                    self.orientation.pairs_kept
                ),
            ));
        }

        let l = &self.live;
        if l.service_root.is_empty() || l.service_root.len() > 200 {
            return Err(bad(
                "live.service_root",
                "must be 1 to 200 characters".into(),
            ));
        }
        if l.state_dir.as_os_str().is_empty() {
            return Err(bad("live.state_dir", "is empty".into()));
        }
        if !(1..=1_000_000).contains(&l.frame_buffer) {
            return Err(bad(
                "live.frame_buffer",
                format!("{} is not in 1..=1000000", l.frame_buffer),
            ));
        }
        if !(1..=1_000_000).contains(&l.fix_buffer) {
            return Err(bad(
                "live.fix_buffer",
                format!("{} is not in 1..=1000000", l.fix_buffer),
            ));
        }
        if !(l.frame_deadline_s.is_finite() && l.frame_deadline_s > 0.0) {
            return Err(bad(
                "live.frame_deadline_s",
                format!("{} is not a positive duration", l.frame_deadline_s),
            ));
        }
        if !(l.max_ship_speed_mps.is_finite() && l.max_ship_speed_mps > 0.0) {
            return Err(bad(
                "live.max_ship_speed_mps",
                format!("{} is not a positive speed", l.max_ship_speed_mps),
            ));
        }

        let r = &self.record;
        if !(r.chunk_s.is_finite() && (1.0..=86_400.0).contains(&r.chunk_s)) {
            return Err(bad(
                "record.chunk_s",
                format!("{} s is not in [1, 86400]", r.chunk_s),
            ));
        }

        let w = &self.web;
        if w.listen.parse::<std::net::SocketAddr>().is_err() {
            return Err(bad(
                "web.listen",
                format!(
                    "{:?} is not an address and port such as 127.0.0.1:8090",
                    w.listen
                ),
            ));
        }
        // The curves of every estimate are computed over the histories under the view's
        // lock: 100000 keeps that within tens of milliseconds.
        if !(16..=100_000).contains(&w.history_points) {
            return Err(bad(
                "web.history_points",
                format!("{} is not in [16, 100000]", w.history_points),
            ));
        }
        if !(w.updates_per_s.is_finite() && (0.1..=20.0).contains(&w.updates_per_s)) {
            return Err(bad(
                "web.updates_per_s",
                format!("{} is not in [0.1, 20]", w.updates_per_s),
            ));
        }
        if !(1..=100_000).contains(&w.max_pages) {
            return Err(bad(
                "web.max_pages",
                format!("{} is not in [1, 100000]", w.max_pages),
            ));
        }

        self.ais
            .check()
            .map_err(|(key, message)| bad(&key, message))?;

        let o = &self.orientation;
        if o.lag_step_updates <= 0 {
            return Err(bad(
                "orientation.lag_step_updates",
                format!("{} is not positive", o.lag_step_updates),
            ));
        }
        if o.lag_max_updates < o.lag_min_updates {
            return Err(bad(
                "orientation.lag_max_updates",
                format!(
                    "{} is below lag_min_updates {}",
                    o.lag_max_updates, o.lag_min_updates
                ),
            ));
        }
        if o.lag_min_updates.unsigned_abs() > 100_000 || o.lag_max_updates.unsigned_abs() > 100_000
        {
            return Err(bad(
                "orientation.lag_max_updates",
                format!(
                    "lags {}..={} reach beyond 100000 updates",
                    o.lag_min_updates, o.lag_max_updates
                ),
            ));
        }
        // i128: extreme values must give this error, not an overflow.
        if (i128::from(o.lag_max_updates) - i128::from(o.lag_min_updates))
            / i128::from(o.lag_step_updates)
            > 1000
        {
            return Err(bad(
                "orientation.lag_max_updates",
                "more than 1000 lags in the grid".into(),
            ));
        }
        let [lag_lo, lag_hi] = o.lag_window_s;
        if !(lag_lo.is_finite()
            && lag_hi.is_finite()
            && lag_lo.abs() <= 3600.0
            && lag_hi.abs() <= 3600.0)
        {
            return Err(bad(
                "orientation.lag_window_s",
                format!("[{lag_lo}, {lag_hi}] s is not within [-3600, 3600] s"),
            ));
        }
        if lag_hi < lag_lo {
            return Err(bad(
                "orientation.lag_window_s",
                format!("largest {lag_hi} s is below smallest {lag_lo} s"),
            ));
        }
        let step = o.lag_coarse_step_s;
        if !(step.is_finite() && step > 0.0) {
            return Err(bad(
                "orientation.lag_coarse_step_s",
                format!("{step} s is not positive"),
            ));
        }
        if (lag_hi - lag_lo) / step > 1000.0 {
            return Err(bad(
                "orientation.lag_coarse_step_s",
                format!("{step} s gives more than 1000 lags over lag_window_s"),
            ));
        }
        if let SourceHeight::Metres(h) = o.source_height_m {
            if !(h.is_finite() && (0.0..=MAX_SOURCE_HEIGHT_M).contains(&h)) {
                return Err(bad(
                    "orientation.source_height_m",
                    format!("{h} m is not \"fit\" or in [0, {MAX_SOURCE_HEIGHT_M}] m"),
                ));
            }
        }
        if !(o.eta_step.is_finite() && o.eta_step > 0.0) {
            return Err(bad(
                "orientation.eta_step",
                format!("{} is not positive", o.eta_step),
            ));
        }
        if !(o.eta_min.is_finite() && o.eta_min > 0.0) {
            return Err(bad(
                "orientation.eta_min",
                format!("{} is not positive", o.eta_min),
            ));
        }
        if !(o.eta_max.is_finite() && o.eta_max >= o.eta_min && o.eta_max <= 2.0) {
            return Err(bad(
                "orientation.eta_max",
                format!("{} is not in [eta_min, 2]", o.eta_max),
            ));
        }
        if (o.eta_max - o.eta_min) / o.eta_step > 100_000.0 {
            return Err(bad(
                "orientation.eta_step",
                "more than 100000 eta values in the grid".into(),
            ));
        }
        // The paper method holds a Delta(k, eta) surface per frequency; the sine method
        // searches its lag only and has no eta grid.
        let cells = o.paper_grid_cells();
        if o.method == Method::Paper && cells > MAX_PAPER_GRID_CELLS {
            return Err(bad(
                "orientation.eta_step",
                format!(
                    "the paper method's grid of {} lags x {} etas = {cells} cells per \
                     frequency exceeds the memory budget of {MAX_PAPER_GRID_CELLS} cells \
                     (about 1 GB); widen eta_step or narrow the lags",
                    o.lags_updates().len(),
                    cells / o.lags_updates().len().max(1)
                ),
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

    /// Issue 11, item 8: values that validated and then gave nonsense or unbounded sizes.
    #[test]
    fn unphysical_values_are_refused_by_key() {
        for (from, to, key) in [
            ("spacing_m = 1.0", "spacing_m = 1e-300", "array.spacing_m"),
            ("spacing_m = 1.0", "spacing_m = 1e-4", "array.spacing_m"),
            ("spacing_m = 1.0", "spacing_m = 150.0", "array.spacing_m"),
            (
                "channels = 32",
                "channels = 9223372036854775807",
                "array.channels",
            ),
            ("channels = 32", "channels = 65536", "array.channels"),
            (
                "source_offset_m = [0.0, 0.0]",
                "source_offset_m = [0.0, 0.0, 0.0]",
                "source_offset_m",
            ),
            (
                "source_offset_m = [0.0, 0.0]",
                "source_offset_m = [0.0]",
                "source_offset_m",
            ),
            (
                "target_ci_deg = 0.1",
                "target_ci_deg = 0.0",
                "orientation.target_ci_deg",
            ),
            (
                "source_offset_sigma_m = [25.0, 5.0]",
                "source_offset_sigma_m = [-1.0, 5.0]",
                "orientation.source_offset_sigma_m",
            ),
            (
                "frequencies_hz = [444.0, 666.0, 702.0]",
                "frequencies_hz = [444.0, 4.0]",
                "bearing.frequencies_hz",
            ),
            (
                "lag_window_s = [-30.0, 30.0]",
                "lag_window_s = [30.0, -30.0]",
                "orientation.lag_window_s",
            ),
            (
                "lag_window_s = [-30.0, 30.0]",
                "lag_window_s = [-1e9, 30.0]",
                "orientation.lag_window_s",
            ),
            (
                "lag_window_s = [-30.0, 30.0]",
                "lag_window_s = [-30.0]",
                "lag_window_s",
            ),
            (
                "lag_coarse_step_s = 2.0",
                "lag_coarse_step_s = 0.0",
                "orientation.lag_coarse_step_s",
            ),
            (
                "lag_coarse_step_s = 2.0",
                "lag_coarse_step_s = 0.001",
                "orientation.lag_coarse_step_s",
            ),
            (
                "source_height_m = \"fit\"",
                "source_height_m = -5.0",
                "orientation.source_height_m",
            ),
            (
                "source_height_m = \"fit\"",
                "source_height_m = \"guess\"",
                "source_height_m",
            ),
            ("elevation = \"auto\"", "elevation = \"flat\"", "elevation"),
        ] {
            let err = error_of(from, to);
            assert!(err.contains(key), "{to}: {err}");
        }
        // The edges of the ranges still pass.
        for (from, to) in [
            ("spacing_m = 1.0", "spacing_m = 0.5"),
            ("channels = 32", "channels = 65535"),
        ] {
            let text = DEFAULT_CONFIG_TOML.replace(from, to);
            Config::from_toml_str(&text, "t.toml").unwrap();
        }
    }

    /// Issue 11, item 2: a grid that validated and then aborted allocating 3.8 GB is
    /// refused for the paper method, and allowed for the sine method, which has no eta
    /// grid.
    #[test]
    fn the_paper_grid_is_held_to_the_memory_budget() {
        let huge = DEFAULT_CONFIG_TOML
            .replace("lag_max_updates = 6", "lag_max_updates = 999")
            .replace("eta_step = 0.001", "eta_step = 2.1e-6");
        let sine = Config::from_toml_str(&huge, "t.toml").unwrap();
        assert_eq!(sine.orientation.method, Method::Sine);
        assert_eq!(sine.orientation.paper_grid_cells(), 1000 * 95239);
        let paper = huge.replace("method = \"sine\"", "method = \"paper\"");
        let err = Config::from_toml_str(&paper, "t.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("orientation.eta_step") && err.contains("95239000 cells"),
            "{err}"
        );
        // The shipped grid: 7 lags x 201 etas.
        assert_eq!(Config::default().orientation.paper_grid_cells(), 7 * 201);
    }
}
