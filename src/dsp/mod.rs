//! Pure DSP stages of the bearing chain (paper sections 3-4, INTERFACE.md section 2):
//! snapshot spectra ([`spectrum`]), covariance estimation with remembering factor,
//! forward-backward averaging and spatial smoothing ([`covariance`]), and the MUSIC
//! scan ([`music`]).

pub mod covariance;
pub mod eigen;
pub mod kernels;
pub mod music;
pub mod order;
pub mod spectrum;

// Tests across the stages (steering vector, covariance, MUSIC together); each stage's own
// unit tests are at the end of its file.
#[cfg(test)]
mod tests;

/// Complex double, the sample type of every spectrum and covariance.
pub type C64 = num_complex::Complex<f64>;

/// Fills `out` with the steering vector of a plane wave of bearing `xi` at `frequency_hz`
/// on a uniform line of `out.len()` sensors: a_m = exp(+j 2 pi f m d xi / c)
/// (INTERFACE.md section 2: sensor m is reached earlier by m d xi / c).
pub fn steering_vector(
    xi: f64,
    frequency_hz: f64,
    spacing_m: f64,
    sound_speed_mps: f64,
    out: &mut [C64],
) {
    let phase_step = 2.0 * std::f64::consts::PI * frequency_hz * spacing_m * xi / sound_speed_mps;
    for (m, a) in out.iter_mut().enumerate() {
        // From the phase directly (not by repeated multiplication) so that no rounding
        // accumulates along the array.
        *a = C64::from_polar(1.0, phase_step * m as f64);
    }
}
