//! One frequency's record of pairs and its surfaces, with the side handling (paper eq. 6:
//! eps = +1 right of n, -1 left).

use super::closed_form::CellSolution;
use super::pairing::Matched;
use super::surface::DeltaSurface;
use crate::config::Side;
use crate::orientation::journal_record::Pair;

/// Which side-fixed surface of an auto fit is the better one (G).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Guide {
    Positive,
    Negative,
}

#[derive(Debug, Clone)]
enum SideFit {
    /// side = right (+1) or left (-1): one surface.
    Fixed { eps: i8, surface: DeltaSurface },
    /// side = auto: P (all +1), N (all -1) and A (per-pair labels, the reported one).
    Auto {
        positive: DeltaSurface,
        negative: DeltaSurface,
        labelled: DeltaSurface,
        guide: Guide,
    },
}

/// The pairs of one frequency and the surfaces they feed.
#[derive(Debug, Clone)]
pub struct FrequencyRecord {
    lags: Vec<i64>,
    /// The first `pairs_kept` pairs (capacity reserved at construction).
    pairs: Vec<Pair>,
    pairs_kept: usize,
    /// Every pair added, kept or not.
    pairs_formed: u64,
    fit: SideFit,
    /// Per lag row: pairs labelled right and left in the reported surface.
    row_labels: Vec<(u64, u64)>,
    side_rebuilds: u64,
}

/// eps = sign(v x - u y) for n = [u, v] of `solution`; +1 on the axis.
fn side_of(solution: &CellSolution, x: f64, y: f64) -> i8 {
    if solution.v * x - solution.u * y < 0.0 {
        -1
    } else {
        1
    }
}

fn best_solution(surface: &DeltaSurface) -> Option<CellSolution> {
    surface.best().and_then(|(i, j)| surface.solution(i, j))
}

impl FrequencyRecord {
    pub fn new(
        lags: &[i64],
        etas: &[f64],
        side: Side,
        bearing_origin_m: f64,
        pairs_kept: usize,
    ) -> Self {
        let surface = || DeltaSurface::with_bearing_origin(lags, etas, bearing_origin_m);
        let fit = match side {
            Side::Right => SideFit::Fixed {
                eps: 1,
                surface: surface(),
            },
            Side::Left => SideFit::Fixed {
                eps: -1,
                surface: surface(),
            },
            Side::Auto => SideFit::Auto {
                positive: surface(),
                negative: surface(),
                labelled: surface(),
                // Before any estimate pairs are labelled +1, as in P.
                guide: Guide::Positive,
            },
        };
        FrequencyRecord {
            lags: lags.to_vec(),
            pairs: Vec::with_capacity(pairs_kept),
            pairs_kept,
            pairs_formed: 0,
            fit,
            row_labels: vec![(0, 0); lags.len()],
            side_rebuilds: 0,
        }
    }

    /// The pairs kept: the first `pairs_kept` formed.
    pub fn pairs(&self) -> &[Pair] {
        &self.pairs
    }

    /// Pairs added in all, kept or not.
    pub fn pairs_formed(&self) -> u64 {
        self.pairs_formed
    }

    /// Whether the record is full: with side = auto the labels are then final.
    pub fn is_full(&self) -> bool {
        self.pairs.len() >= self.pairs_kept
    }

    pub fn side_rebuilds(&self) -> u64 {
        self.side_rebuilds
    }

    /// The surface whose best cell is reported (A for auto).
    pub fn surface(&self) -> &DeltaSurface {
        match &self.fit {
            SideFit::Fixed { surface, .. } => surface,
            SideFit::Auto { labelled, .. } => labelled,
        }
    }

    /// The side to report for lag row `lag_index`: the configured one, or for auto the
    /// labels of that row when they agree.
    pub fn reported_side(&self, lag_index: usize) -> Side {
        match (&self.fit, self.row_labels.get(lag_index)) {
            (SideFit::Fixed { eps: 1, .. }, _) => Side::Right,
            (SideFit::Fixed { .. }, _) => Side::Left,
            (SideFit::Auto { .. }, Some(&(right, 0))) if right > 0 => Side::Right,
            (SideFit::Auto { .. }, Some(&(0, left))) if left > 0 => Side::Left,
            (SideFit::Auto { .. }, _) => Side::Auto,
        }
    }

    /// Stores a matched cell as a pair (while the record has room) and adds it to the
    /// surfaces of its lag row; returns the pair with its side.
    pub fn add(&mut self, m: Matched) -> Option<Pair> {
        let &lag_updates = self.lags.get(m.lag_index)?;
        let held = self.pairs_formed;
        let eps = match &mut self.fit {
            SideFit::Fixed { eps, surface } => {
                surface.add(m.lag_index, m.x_m, m.y_m, m.xi, f64::from(*eps));
                *eps
            }
            SideFit::Auto {
                positive,
                negative,
                labelled,
                guide,
            } => {
                let g = match guide {
                    Guide::Positive => &*positive,
                    Guide::Negative => &*negative,
                };
                // n from A once it holds >= 3 pairs (and has a best cell), else from G.
                let from_a = if held >= 3 {
                    best_solution(labelled)
                } else {
                    None
                };
                let eps = from_a
                    .or_else(|| best_solution(g))
                    .map_or(1, |s| side_of(&s, m.x_m, m.y_m));
                positive.add(m.lag_index, m.x_m, m.y_m, m.xi, 1.0);
                negative.add(m.lag_index, m.x_m, m.y_m, m.xi, -1.0);
                labelled.add(m.lag_index, m.x_m, m.y_m, m.xi, f64::from(eps));
                eps
            }
        };
        self.count_label(m.lag_index, eps);
        let pair = Pair {
            fix_time_ns: m.fix_time_ns,
            bearing_time_ns: m.bearing_time_ns,
            lag_updates,
            x_m: m.x_m,
            y_m: m.y_m,
            xi: m.xi,
            side: eps,
        };
        self.pairs_formed += 1;
        if !self.is_full() {
            self.pairs.push(pair);
            self.follow_guide();
        }
        Some(pair)
    }

    fn count_label(&mut self, lag_index: usize, eps: i8) {
        if let Some(row) = self.row_labels.get_mut(lag_index) {
            if eps > 0 {
                row.0 += 1;
            } else {
                row.1 += 1;
            }
        }
    }

    /// G is the better (lower best Delta; P on ties) of P and N. When it changes, the
    /// labels of A were drawn from the wrong side's estimate, so A is rebuilt from the
    /// stored pairs with labels from G's new estimate. This is rare (early, while few
    /// pairs make both sides fit), and costs O(pairs x etas) once. It is only done while
    /// the record holds every pair (a rebuild from part of them would drop the rest).
    fn follow_guide(&mut self) {
        let SideFit::Auto {
            positive,
            negative,
            labelled,
            guide,
        } = &mut self.fit
        else {
            return;
        };
        let better = match (positive.best_delta(), negative.best_delta()) {
            (Some(p), Some(n)) if n < p => Guide::Negative,
            (None, Some(_)) => Guide::Negative,
            (Some(_), _) => Guide::Positive,
            (None, None) => return,
        };
        if better == *guide {
            return;
        }
        *guide = better;
        let estimate = match better {
            Guide::Positive => best_solution(positive),
            Guide::Negative => best_solution(negative),
        };
        labelled.clear();
        self.row_labels.fill((0, 0));
        for pair in &mut self.pairs {
            pair.side = estimate.map_or(1, |s| side_of(&s, pair.x_m, pair.y_m));
            if let Some(i) = self.lags.iter().position(|&k| k == pair.lag_updates) {
                labelled.add(i, pair.x_m, pair.y_m, pair.xi, f64::from(pair.side));
                if let Some(row) = self.row_labels.get_mut(i) {
                    if pair.side > 0 {
                        row.0 += 1;
                    } else {
                        row.1 += 1;
                    }
                }
            }
        }
        self.side_rebuilds += 1;
    }
}
