//! The Delta(k, eta) surface of one frequency (paper section 4, eq. 19): one `CellSums` per
//! grid cell, updated row by row as pairs arrive, with the best cell kept current.

use super::closed_form::{CellSolution, CellSums, RowPair};

/// Cells of a lag x eta grid, row-major by lag (rows in `lags` order, columns in `etas`
/// order, i.e. eta from eta_max down as in the paper).
#[derive(Debug, Clone, PartialEq)]
pub struct DeltaSurface {
    lags: Vec<i64>,
    etas: Vec<f64>,
    /// 1 / eta per column.
    inv_etas: Vec<f64>,
    cells: Vec<CellSums>,
    /// Where along n, from the origin, the bearings were measured (0: at the origin).
    bearing_origin_m: f64,
    /// Per lag row: the first eta column with the smallest Delta (largest
    /// [`CellSums::fit_quality`]) among cells with >= 2 pairs, and that quality.
    row_best: Vec<Option<(usize, f64)>>,
}

impl DeltaSurface {
    pub fn new(lags: &[i64], etas: &[f64]) -> Self {
        Self::with_bearing_origin(lags, etas, 0.0)
    }

    /// A surface for bearings measured `bearing_origin_m` along n from the origin of the
    /// fixes (see [`CellSums::add_at_eta_from`]).
    pub fn with_bearing_origin(lags: &[i64], etas: &[f64], bearing_origin_m: f64) -> Self {
        DeltaSurface {
            bearing_origin_m,
            lags: lags.to_vec(),
            etas: etas.to_vec(),
            inv_etas: etas.iter().map(|e| 1.0 / e).collect(),
            cells: vec![CellSums::default(); lags.len() * etas.len()],
            row_best: vec![None; lags.len()],
        }
    }

    pub fn lags(&self) -> &[i64] {
        &self.lags
    }

    pub fn etas(&self) -> &[f64] {
        &self.etas
    }

    /// Empties every cell (keeps the grid).
    pub fn clear(&mut self) {
        self.cells.fill(CellSums::default());
        self.row_best.fill(None);
    }

    /// Adds a pair to every cell of row `lag_index`: O(etas), never a refit. A bearing with
    /// |xi / eta| > 1 is counted as excluded in that cell. Out-of-range rows are ignored
    /// (the estimator only passes indices of its own grid).
    pub fn add(&mut self, lag_index: usize, x: f64, y: f64, xi: f64, eps: f64) {
        let n = self.etas.len();
        let Some(row) = self.cells.get_mut(lag_index * n..(lag_index + 1) * n) else {
            return;
        };
        let mut best: Option<(usize, f64)> = None;
        let pair = RowPair::new(x, y, xi, eps);
        for (j, (cell, &inv_eta)) in row.iter_mut().zip(&self.inv_etas).enumerate() {
            cell.add_row_pair(&pair, inv_eta, self.bearing_origin_m);
            if cell.pairs >= 2 {
                if let Some(quality) = cell.fit_quality() {
                    if best.is_none_or(|(_, q)| quality > q) {
                        best = Some((j, quality));
                    }
                }
            }
        }
        if let Some(slot) = self.row_best.get_mut(lag_index) {
            *slot = best;
        }
    }

    /// The sums of cell (lag_index, eta_index).
    pub fn cell(&self, lag_index: usize, eta_index: usize) -> Option<&CellSums> {
        if eta_index >= self.etas.len() {
            return None;
        }
        self.cells.get(lag_index * self.etas.len() + eta_index)
    }

    /// The fit of a cell; None without pairs (or without a direction).
    pub fn solution(&self, lag_index: usize, eta_index: usize) -> Option<CellSolution> {
        self.cell(lag_index, eta_index).and_then(CellSums::solve)
    }

    /// Delta of a cell, or None.
    pub fn delta(&self, lag_index: usize, eta_index: usize) -> Option<f64> {
        self.solution(lag_index, eta_index).map(|s| s.delta)
    }

    /// Pairs included in a cell.
    pub fn pairs(&self, lag_index: usize, eta_index: usize) -> u64 {
        self.cell(lag_index, eta_index).map_or(0, |c| c.pairs)
    }

    /// Pairs excluded from a cell because |xi / eta| > 1.
    pub fn excluded(&self, lag_index: usize, eta_index: usize) -> u64 {
        self.cell(lag_index, eta_index).map_or(0, |c| c.excluded)
    }

    /// The best cell (lag_index, eta_index): minimum Delta among cells with >= 2 pairs, the
    /// first in grid order on ties. O(lags) from the kept row minima.
    pub fn best(&self) -> Option<(usize, usize)> {
        let mut best: Option<(usize, usize, f64)> = None;
        for (i, row) in self.row_best.iter().enumerate() {
            if let Some((j, q)) = *row {
                if best.is_none_or(|(_, _, bq)| q > bq) {
                    best = Some((i, j, q));
                }
            }
        }
        best.map(|(i, j, _)| (i, j))
    }

    /// Delta of the best cell.
    pub fn best_delta(&self) -> Option<f64> {
        self.best().and_then(|(i, j)| self.delta(i, j))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exclusion_is_counted_per_cell() {
        // etas 1.0, 0.9, 0.8: xi = 0.85 fits at 1.0 and 0.9 (0.944) but not 0.8 (1.0625);
        // xi = -0.95 fits only at 1.0.
        let mut s = DeltaSurface::new(&[0, 1], &[1.0, 0.9, 0.8]);
        s.add(1, 300.0, 400.0, 0.85, 1.0);
        s.add(1, 310.0, 390.0, -0.95, 1.0);
        assert_eq!([s.pairs(1, 0), s.pairs(1, 1), s.pairs(1, 2)], [2, 1, 0]);
        assert_eq!(
            [s.excluded(1, 0), s.excluded(1, 1), s.excluded(1, 2)],
            [0, 1, 2]
        );
        // Row 0 untouched; the empty cell has no Delta.
        assert_eq!((s.pairs(0, 0), s.excluded(0, 0)), (0, 0));
        assert_eq!(s.delta(1, 2), None);
        // Only cell (1, 0) has 2 pairs.
        assert_eq!(s.best(), Some((1, 0)));
    }

    #[test]
    fn best_takes_minimum_and_first_on_ties() {
        let mut s = DeltaSurface::new(&[0, 1], &[1.0, 1.0]);
        assert_eq!(s.best(), None);
        // Two identical columns: ties go to the first. Row 1 gets a perfect fit (two
        // targets at their exact bearings for n = North), row 0 a poor one.
        for (row, xi2) in [(0usize, -0.5), (1, 0.6)] {
            s.add(row, 0.0, 1000.0, 1.0, 1.0);
            s.add(row, 800.0, 600.0, xi2, 1.0);
        }
        assert_eq!(s.best(), Some((1, 0)));
        assert!(s.best_delta().unwrap() < 1e-7);
        assert!(s.delta(0, 0).unwrap() > 0.1);
        let sol = s.solution(1, 0).unwrap();
        assert!(sol.orientation_deg.abs() < 1e-9);
        s.clear();
        assert_eq!((s.best(), s.pairs(1, 0)), (None, 0));
    }
}
