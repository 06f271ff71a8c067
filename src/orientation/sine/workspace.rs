//! What the fit holds of each bearing, and the scratch of one frequency's fit (sized once).

/// One bearing as held for the fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stored {
    pub t_ns: i64,
    pub xi: f64,
    /// MUSIC's strongest peak (what the paper's pairing takes; `xi` when no other was).
    pub strongest_xi: f64,
    /// Var(xi) from the Cramer-Rao bound of its SNR.
    pub var: f64,
    /// The update's own tonal power (`Bearing::signal_power`; NaN when unknown).
    pub power: f64,
    /// The memory's shift of its peak as last computed (`memory_shifts`), NaN before.
    pub shift: f64,
}

/// Scratch of one frequency's fit, sized once for `orientation.bearings_kept`.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    pub t: Vec<f64>,
    /// The measured xi less the memory's shift of the peak (`memory`).
    pub xi: Vec<f64>,
    /// The measured xi.
    pub raw: Vec<f64>,
    pub power: Vec<f64>,
    /// MUSIC's peak minus the weighted mean of the remembered directions, per bearing.
    pub shift: Vec<f64>,
    /// m . q at the two points of each bearing's window (`memory::point_offsets`).
    pub window_a: Vec<f64>,
    pub window_b: Vec<f64>,
    pub var_crb: Vec<f64>,
    pub qx: Vec<f64>,
    pub qy: Vec<f64>,
    pub r: Vec<f64>,
    pub interp: Vec<f64>,
    pub var: Vec<f64>,
    pub rob: Vec<f64>,
    pub resid: Vec<f64>,
    pub tmp: Vec<f64>,
}

impl Workspace {
    /// Buffers of `n`, written once so that their pages are resident from the start (the
    /// process's memory then does not creep up as the run fills them).
    pub fn with_capacity(n: usize) -> Workspace {
        let v = || {
            // Not vec![0.0; n]: a zeroed allocation is not resident until written.
            let mut v = Vec::with_capacity(n);
            v.resize(n, 0.0);
            v.clear();
            v
        };
        Workspace {
            t: v(),
            xi: v(),
            raw: v(),
            power: v(),
            shift: v(),
            window_a: v(),
            window_b: v(),
            var_crb: v(),
            qx: v(),
            qy: v(),
            r: v(),
            interp: v(),
            var: v(),
            rob: v(),
            resid: v(),
            tmp: v(),
        }
    }

    pub(super) fn load(&mut self, bearings: &[Stored], epoch_ns: i64) {
        let n = bearings.len();
        for v in [
            &mut self.t,
            &mut self.xi,
            &mut self.raw,
            &mut self.power,
            &mut self.shift,
            &mut self.window_a,
            &mut self.window_b,
            &mut self.var_crb,
            &mut self.qx,
            &mut self.qy,
            &mut self.r,
            &mut self.interp,
            &mut self.var,
            &mut self.rob,
            &mut self.resid,
            &mut self.tmp,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        for (i, b) in bearings.iter().enumerate() {
            self.t[i] = (b.t_ns - epoch_ns) as f64 * 1e-9;
            self.xi[i] = b.xi;
            self.raw[i] = b.xi;
            self.power[i] = b.power;
            self.shift[i] = if b.shift.is_finite() { b.shift } else { 0.0 };
            self.var_crb[i] = b.var;
            self.var[i] = b.var;
            self.rob[i] = 1.0;
        }
    }
}
