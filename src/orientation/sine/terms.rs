//! The terms of the sine method's model of the scene and the chain, each of which can be
//! switched off to show what it is worth. Not configuration: the method always uses them
//! all ([`ModelTerms::ALL`]); the accuracy tests (`src/evaluate/model_terms_tests.rs`)
//! switch one off at a time and require the error on a time-domain run to grow.

/// Which model terms the fit uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelTerms {
    /// The covariance memory's shift of MUSIC's peak beyond the weighted mean of the
    /// updates' directions (`memory.rs`); off: the remembered mean alone.
    pub memory_shift: bool,
    /// Each update's direction weighted in the memory by its tonal power; off: equal.
    pub power_weights: bool,
    /// The constant elevation held at sensor 0 (the source rho0 tan psi above the plane,
    /// rho0 from sensor 0); off: held at the subarray centre.
    pub elevation_at_sensor0: bool,
    /// The Doppler scaling of xi, c / (c + slant range rate); off: none.
    pub doppler: bool,
    /// The interval widened over the lag's profile (`lag_profile`); off: the covariance's
    /// alone (its lag a quadratic), as before issue 17.
    pub lag_profile: bool,
    /// Student's t for the variance factor measured on few independent bearings
    /// (`uncertainty::covariance`, `Uncertainty::interval_factor`); off: the Gaussian's z.
    pub small_sample: bool,
}

impl ModelTerms {
    /// Every term: what the method uses.
    pub const ALL: ModelTerms = ModelTerms {
        memory_shift: true,
        power_weights: true,
        elevation_at_sensor0: true,
        doppler: true,
        lag_profile: true,
        small_sample: true,
    };
}

impl Default for ModelTerms {
    fn default() -> Self {
        ModelTerms::ALL
    }
}
