//! The four pictures of a report, each a pure function from the data to an SVG string.

use super::svg::{
    axes, legend, nice_step, num, padded_range, ramp, series_colour, tick_label, Anchor, Area,
    Scale, Svg, Symbol, TextStyle, Ticks,
};
use super::{thin, Analysis, FrequencySeries, ReportData, SurfaceGrid, MAX_LINE_POINTS};

/// Dots per series beyond which a plot shows every n-th (report.json keeps them all).
pub const MAX_POINTS_PER_SERIES: usize = 20_000;

/// Dots per series beyond which they are put on a half-pixel grid and a dot on the same
/// spot as the one before is left out: invisible at a dot size of several pixels, and
/// long runs stay small.
pub const DENSE_POINTS: usize = 2_000;

/// The dots of a series as drawn (see [`DENSE_POINTS`], [`MAX_POINTS_PER_SERIES`]).
pub fn drawn_dots(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let points = thin(points, MAX_POINTS_PER_SERIES);
    if points.len() <= DENSE_POINTS {
        return points;
    }
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(points.len());
    for (x, y) in points {
        let p = ((x * 2.0).round() / 2.0, (y * 2.0).round() / 2.0);
        if out.last() != Some(&p) {
            out.push(p);
        }
    }
    out
}

fn title(svg: &mut Svg, x: f64, text: &str, subtitle: &str) {
    svg.text(x, 26.0, text, TextStyle::size(17.0).bold());
    svg.text(x, 45.0, subtitle, TextStyle::size(12.5).fill("#555"));
}

fn deg(v: f64) -> String {
    format!("{}\u{b0}", signed(v, 2))
}

/// A number with a proper minus sign.
fn signed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s.trim_start_matches(['-', '0', '.']).is_empty() {
        s.trim_start_matches('-').to_string()
    } else {
        s.replacen('-', "\u{2212}", 1)
    }
}

fn hz(f: f64) -> String {
    if (f - f.round()).abs() < 1e-6 {
        format!("{f:.0} Hz")
    } else {
        format!("{f:.1} Hz")
    }
}

fn lag_text(lag_s: f64) -> String {
    if (lag_s - lag_s.round()).abs() < 1e-6 {
        format!("{lag_s:.0} s")
    } else {
        format!("{lag_s:.2} s")
    }
}

/// The 95% wedge: the array's red, faint enough to leave the track readable.
const BAND: &str = "#c00000";
const BAND_OPACITY: f64 = 0.15;

fn to_px(x: &Scale, y: &Scale, t: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
    t.iter()
        .zip(v)
        .map(|(&a, &b)| (x.map(a), y.map(b)))
        .collect()
}

/// Paper fig. 3: the track in the local frame, the array along its estimated axis, and
/// the estimate's 95% interval, when it has one, as a shaded wedge about the axis.
pub fn track_svg(data: &ReportData, analysis: &Analysis) -> String {
    let (w, h) = (940.0, 760.0);
    let area = Area {
        left: 90.0,
        top: 62.0,
        width: 620.0,
        height: 620.0,
    };
    let mut svg = Svg::new(w, h);
    let e = &data.estimate;
    title(
        &mut svg,
        area.left,
        &format!(
            "Track and array: orientation \u{3b1} = {} clockwise from North",
            deg(e.orientation_deg)
        ),
        &format!(
            "local East-North frame at sensor 0, equal scales; t = 0 at {}; {}",
            analysis.start_utc, data.source
        ),
    );
    let tr = &analysis.track;
    let (u, v) = (e.u, e.v);
    // Bounds of the track and the origin, then of the arrow drawn from it.
    let bounds = |extra: &[(f64, f64)]| {
        let pts = tr.x_m.iter().copied().zip(tr.y_m.iter().copied());
        pts.chain(extra.iter().copied()).chain([(0.0, 0.0)]).fold(
            (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ),
            |(x0, x1, y0, y1), (x, y)| (x0.min(x), x1.max(x), y0.min(y), y1.max(y)),
        )
    };
    let (x0, x1, y0, y1) = bounds(&[]);
    let span = (x1 - x0).max(y1 - y0).max(20.0);
    let arrow_m = 0.22 * span;
    let tip = (arrow_m * u, arrow_m * v);
    let (x0, x1, y0, y1) = bounds(&[tip]);
    let half = ((x1 - x0).max(y1 - y0).max(20.0)) / 2.0 * 1.1;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let xs = Scale::new((cx - half, cx + half), (area.left, area.right()));
    let ys = Scale::new((cy - half, cy + half), (area.bottom(), area.top));
    let xt = Ticks::nice(&xs, 6);
    let yt = Ticks::nice(&ys, 6);
    axes(&mut svg, &area, &xs, &ys, &xt, &yt, "East (m)", "North (m)");

    svg.begin_clip(area.left, area.top, area.width, area.height);
    let (ox, oy) = (xs.map(0.0), ys.map(0.0));
    let far = 4.0 * half;
    let ci95 = e
        .ci95_deg
        .filter(|[lo, hi]| lo.is_finite() && hi.is_finite() && lo <= hi);
    if let Some([lo, hi]) = ci95 {
        // Both ways, as the axis line: alpha's uncertainty turns the whole line. Past
        // 180 deg the two lobes would overlap; they cover the plane by then.
        let hi = hi.min(lo + 180.0);
        let mut wedge = Vec::new();
        for turn in [0.0, 180.0] {
            wedge.push((ox, oy));
            for i in 0..=24 {
                let t = (turn + lo + (hi - lo) * i as f64 / 24.0).to_radians();
                wedge.push((xs.map(far * t.sin()), ys.map(far * t.cos())));
            }
        }
        svg.begin_group("ci95");
        svg.polygon(&wedge, BAND, BAND_OPACITY);
        svg.end_group();
    }
    // The array's axis, both ways, across the plot.
    svg.line(
        xs.map(-far * u),
        ys.map(-far * v),
        xs.map(far * u),
        ys.map(far * v),
        "#bbbbbb",
        1.2,
        Some("7 5"),
    );
    // The track and its fixes.
    svg.begin_group("track");
    let track_px = thin(&to_px(&xs, &ys, &tr.x_m, &tr.y_m), MAX_LINE_POINTS);
    svg.polyline(&track_px, "#777777", 1.2, None);
    svg.points(&track_px, "#0072b2", 4.0);
    svg.end_group();
    let small = TextStyle::size(12.5);
    let ends = (track_px.first().copied(), track_px.last().copied());
    if let (Some(first), Some(last)) = ends {
        svg.circle(first.0, first.1, 6.0, "#009e73", "#ffffff", 1.5);
        svg.circle(last.0, last.1, 6.0, "#d55e00", "#ffffff", 1.5);
    }
    // The array: sensor 0 at the origin, the arrow towards increasing sensor numbers.
    svg.begin_group("array");
    let (tx, ty) = (xs.map(tip.0), ys.map(tip.1));
    let (dx, dy) = {
        let (a, b) = (tx - ox, ty - oy);
        let l = a.hypot(b).max(1e-9);
        (a / l, b / l)
    };
    let base = (tx - 16.0 * dx, ty - 16.0 * dy);
    svg.line(ox, oy, base.0, base.1, "#c00000", 3.0, None);
    svg.polygon(
        &[
            (tx, ty),
            (base.0 - 7.0 * dy, base.1 + 7.0 * dx),
            (base.0 + 7.0 * dy, base.1 - 7.0 * dx),
        ],
        "#c00000",
        1.0,
    );
    svg.circle(ox, oy, 5.0, "#000000", "#ffffff", 1.5);
    svg.end_group();
    svg.end_group();
    // Labels outside the clip, moved to stay inside the plot.
    if let (Some(first), Some(last)) = ends {
        let (t0, t1) = (
            tr.t_s.first().copied().unwrap_or(0.0),
            tr.t_s.last().copied().unwrap_or(0.0),
        );
        label_inside(
            &mut svg,
            &area,
            first,
            &format!("start ({} s)", signed(t0, 0)),
            small.bold(),
        );
        label_inside(
            &mut svg,
            &area,
            last,
            &format!("end ({} s)", signed(t1, 0)),
            small.bold(),
        );
    }
    label_inside(
        &mut svg,
        &area,
        (tx + 4.0 * dx, ty + 4.0 * dy),
        &format!("n, \u{3b1} = {}", deg(e.orientation_deg)),
        TextStyle::size(14.0).bold().fill("#c00000"),
    );
    label_inside(
        &mut svg,
        &area,
        (ox - 4.0 * dx, oy - 4.0 * dy),
        "sensor 0",
        small,
    );

    let mut rows = vec![
        (Symbol::Dot("#0072b2"), format!("fixes ({})", tr.t_s.len())),
        (Symbol::Line("#777777", None), "track".to_string()),
        (Symbol::Dot("#009e73"), "start".to_string()),
        (Symbol::Dot("#d55e00"), "end".to_string()),
        (Symbol::Line("#c00000", None), "array axis n".to_string()),
        (
            Symbol::Line("#bbbbbb", Some("7 5")),
            "axis line (endfire)".to_string(),
        ),
    ];
    if let Some([lo, hi]) = ci95 {
        rows.push((
            Symbol::Shade(BAND, BAND_OPACITY),
            format!("95%: {} to {}", deg(lo), deg(hi)),
        ));
    }
    legend(&mut svg, area.right() + 24.0, area.top + 12.0, &rows);
    let facts = [
        format!("\u{3b1} = {}", deg(e.orientation_deg)),
        format!("u = {}, v = {}", signed(e.u, 4), signed(e.v, 4)),
        format!("lag {} (mean)", lag_text(e.lag_s)),
        format!("\u{3b7} = {:.3} (mean)", e.eta),
        format!("\u{394} = {:.3}\u{b0}", e.delta_deg),
        format!("{} pairs", e.pairs),
    ];
    let fy = area.top + 12.0 + rows.len() as f64 * 20.0 + 24.0;
    svg.text(
        area.right() + 24.0,
        fy,
        "estimate",
        TextStyle::size(13.0).bold(),
    );
    for (i, f) in facts.iter().enumerate() {
        svg.text(area.right() + 24.0, fy + 19.0 * (i + 1) as f64, f, small);
    }
    // North.
    let (nx, ny) = (area.right() + 34.0, fy + 19.0 * facts.len() as f64 + 70.0);
    svg.line(nx, ny, nx, ny - 30.0, "#222", 2.0, None);
    svg.polygon(
        &[
            (nx, ny - 38.0),
            (nx - 6.0, ny - 26.0),
            (nx + 6.0, ny - 26.0),
        ],
        "#222",
        1.0,
    );
    svg.text(
        nx,
        ny + 16.0,
        "N",
        TextStyle::size(14.0).bold().anchor(Anchor::Middle),
    );
    svg.finish()
}

/// A label beside a point, on its right, or on its left where the right would leave the
/// plot; kept within the plot vertically too.
fn label_inside(svg: &mut Svg, area: &Area, at: (f64, f64), text: &str, style: TextStyle<'_>) {
    let width = text.chars().count() as f64 * style.size * 0.62;
    let (x, anchor) = if at.0 + 10.0 + width <= area.right() - 4.0 {
        ((at.0 + 10.0).max(area.left + 4.0), Anchor::Start)
    } else {
        ((at.0 - 10.0).min(area.right() - 4.0), Anchor::End)
    };
    let y = (at.1 + style.size * 0.35).clamp(area.top + style.size + 2.0, area.bottom() - 4.0);
    svg.text(x, y, text, style.anchor(anchor));
}

/// A time axis over the analysis' span.
fn time_scale(analysis: &Analysis, area: &Area) -> Scale {
    let (t0, t1) = analysis.time_span_s;
    let (lo, hi) = padded_range(t0, t1, 0.02, 1.0);
    Scale::new((lo, hi), (area.left, area.right()))
}

fn model_text(f: &FrequencySeries) -> String {
    let m = &f.model;
    format!(
        "predicted{}: \u{3b1} {}, lag {}, \u{3b7} {:.3}",
        if m.from == "combined" {
            " (combined)"
        } else {
            ""
        },
        deg(m.orientation_deg),
        lag_text(m.lag_s),
        m.eta
    )
}

/// Dots of series drawn later are smaller, so coinciding frequencies stay visible.
fn dot_size(i: usize) -> f64 {
    7.0 - 1.9 * (i % 3) as f64
}

const SERIES_AREA: Area = Area {
    left: 84.0,
    top: 62.0,
    width: 660.0,
    height: 470.0,
};

/// Paper fig. 4: measured xi of every bearing (dots), and the prediction along the track
/// (lines), per frequency.
pub fn bearings_svg(data: &ReportData, analysis: &Analysis) -> String {
    let area = SERIES_AREA;
    let mut svg = Svg::new(1060.0, 610.0);
    title(
        &mut svg,
        area.left,
        "Bearings \u{3be} against time: measured (dots) and predicted from the estimate (lines)",
        &format!(
            "t = 0 s at {} (UTC start of the recording); {}",
            analysis.start_utc, data.source
        ),
    );
    let values = analysis
        .frequencies
        .iter()
        .flat_map(|f| f.measured.xi.iter().chain(&f.predicted.xi))
        .copied();
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let (lo, hi) = if lo.is_finite() {
        padded_range(lo, hi, 0.05, 0.02)
    } else {
        (-1.0, 1.0)
    };
    let xs = time_scale(analysis, &area);
    let ys = Scale::new((lo, hi), (area.bottom(), area.top));
    axes(
        &mut svg,
        &area,
        &xs,
        &ys,
        &Ticks::nice(&xs, 8),
        &Ticks::nice(&ys, 7),
        "time from start (s)",
        "\u{3be} (sine of azimuth from broadside)",
    );
    let mut rows = Vec::new();
    svg.begin_clip(area.left, area.top, area.width, area.height);
    // The lines under the dots; later series thinner and smaller, so that frequencies
    // that coincide all stay visible.
    for (i, f) in analysis.frequencies.iter().enumerate() {
        svg.begin_group(&format!("series predicted f{i}"));
        let line_width = 2.8 - 0.9 * (i % 3) as f64;
        let pts = to_px(&xs, &ys, &f.predicted.t_s, &f.predicted.xi);
        svg.polyline(&pts, series_colour(i), line_width, None);
        svg.end_group();
    }
    for (i, f) in analysis.frequencies.iter().enumerate() {
        let c = series_colour(i);
        svg.begin_group(&format!("series measured f{i}"));
        let pts = to_px(&xs, &ys, &f.measured.t_s, &f.measured.xi);
        svg.points(&drawn_dots(&pts), c, dot_size(i));
        svg.end_group();
        rows.push((
            Symbol::Dot(c),
            format!("{} measured ({})", hz(f.frequency_hz), f.measured.xi.len()),
        ));
        rows.push((Symbol::Line(c, None), model_text(f)));
    }
    svg.end_group();
    legend(&mut svg, area.right() + 18.0, area.top + 12.0, &rows);
    svg.finish()
}

/// Measured minus predicted xi against time per frequency, a zero line, rms in the legend.
pub fn residuals_svg(data: &ReportData, analysis: &Analysis) -> String {
    let area = SERIES_AREA;
    let mut svg = Svg::new(1060.0, 610.0);
    title(
        &mut svg,
        area.left,
        "Residuals: measured minus predicted \u{3be}",
        &format!(
            "t = 0 s at {} (UTC start of the recording); {}",
            analysis.start_utc, data.source
        ),
    );
    let m = analysis
        .frequencies
        .iter()
        .flat_map(|f| f.residuals.xi.iter())
        .fold(0.0f64, |a, r| a.max(r.abs()));
    let half = (m * 1.1).max(1e-3);
    let xs = time_scale(analysis, &area);
    let ys = Scale::new((-half, half), (area.bottom(), area.top));
    axes(
        &mut svg,
        &area,
        &xs,
        &ys,
        &Ticks::nice(&xs, 8),
        &Ticks::nice(&ys, 6),
        "time from start (s)",
        "measured \u{2212} predicted \u{3be}",
    );
    let mut rows = Vec::new();
    svg.begin_clip(area.left, area.top, area.width, area.height);
    svg.line(
        area.left,
        ys.map(0.0),
        area.right(),
        ys.map(0.0),
        "#000000",
        1.2,
        None,
    );
    for (i, f) in analysis.frequencies.iter().enumerate() {
        let c = series_colour(i);
        svg.begin_group(&format!("series residuals f{i}"));
        let pts = to_px(&xs, &ys, &f.residuals.t_s, &f.residuals.xi);
        svg.points(&drawn_dots(&pts), c, dot_size(i));
        svg.end_group();
        let text = match f.residual_rms_xi {
            Some(rms) => format!(
                "{}: rms {:.4} ({} bearings{})",
                hz(f.frequency_hz),
                rms,
                f.residuals.xi.len(),
                if f.model.from == "combined" {
                    ", combined estimate"
                } else {
                    ""
                }
            ),
            None => format!("{}: no prediction", hz(f.frequency_hz)),
        };
        rows.push((Symbol::Dot(c), text));
    }
    svg.end_group();
    rows.push((Symbol::Line("#000000", None), "zero".to_string()));
    legend(&mut svg, area.right() + 18.0, area.top + 12.0, &rows);
    svg.finish()
}

/// How Delta values map onto the colour ramp: linear, or logarithmic when they span
/// more than a factor of 20.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColourScale {
    pub min: f64,
    pub max: f64,
    pub log: bool,
}

impl ColourScale {
    pub fn of(values: impl Iterator<Item = f64>) -> Option<ColourScale> {
        let (min, max) = values
            .filter(|v| v.is_finite())
            .fold(None, |acc: Option<(f64, f64)>, v| {
                Some(acc.map_or((v, v), |(a, b)| (a.min(v), b.max(v))))
            })?;
        Some(ColourScale {
            min,
            max,
            log: min > 0.0 && max / min > 20.0,
        })
    }

    /// 0 (smallest Delta) ..= 1 (largest).
    pub fn t(&self, v: f64) -> f64 {
        let f = |x: f64| if self.log { x.ln() } else { x };
        let span = f(self.max) - f(self.min);
        if span.is_nan() || span <= 0.0 {
            return 0.5;
        }
        ((f(v) - f(self.min)) / span).clamp(0.0, 1.0)
    }

    /// Values to label on the colour bar.
    pub fn ticks(&self) -> Vec<f64> {
        if !self.log {
            let t = super::svg::nice_ticks(self.min, self.max, 6);
            return if t.is_empty() { vec![self.min] } else { t };
        }
        let mut out = Vec::new();
        let mut p = 10f64.powf(self.min.log10().floor());
        while p <= self.max * 1.000001 && out.len() < 40 {
            for m in [1.0, 2.0, 5.0] {
                let v = m * p;
                if v >= self.min * 0.999999 && v <= self.max * 1.000001 {
                    out.push(v);
                }
            }
            p *= 10.0;
        }
        out
    }
}

/// Colour levels: neighbouring cells of one level are drawn as one rectangle.
const LEVELS: f64 = 96.0;
const NO_FIT: &str = "#d9d9d9";

fn spacing(values: &[f64], fallback: f64) -> f64 {
    values
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > 0.0)
        .fold(None, |acc: Option<f64>, d| {
            Some(acc.map_or(d, |a| a.min(d)))
        })
        .unwrap_or(fallback)
}

/// Paper fig. 5: Delta(k, eta) of each frequency as a heat map over lag and eta, one panel
/// per frequency on a shared colour scale, the best cell marked.
pub fn surface_svg(data: &ReportData) -> String {
    let grids = &data.surfaces;
    let n = grids.len().max(1);
    let cols = n.min(4);
    let rows = n.div_ceil(cols);
    let (panel_w, panel_h) = (270.0, 560.0);
    let (left, top) = (20.0, 70.0);
    let width = left + cols as f64 * panel_w + 150.0;
    let height = top + rows as f64 * panel_h + 30.0;
    let mut svg = Svg::new(width, height);
    title(
        &mut svg,
        left + 10.0,
        "\u{394}(k, \u{3b7}): the search for the minimum (paper fig. 5)",
        &format!(
            "colour: \u{394} in degrees (2 asin(\u{394}/2)), grey: no fit; \u{25cb} best cell, \
             white dots: smallest \u{394} of each lag; {}",
            data.source
        ),
    );
    let colour = ColourScale::of(
        grids
            .iter()
            .flat_map(|g| g.delta_deg.iter().flatten().flatten().copied()),
    );
    if grids.is_empty() || colour.is_none() {
        svg.text(
            left + 10.0,
            top + 40.0,
            "no surface holds a fit (fewer than two pairs per cell)",
            TextStyle::size(14.0),
        );
    }
    for (p, g) in grids.iter().enumerate() {
        let (col, row) = ((p % cols) as f64, (p / cols) as f64);
        let area = Area {
            left: left + col * panel_w + 74.0,
            top: top + row * panel_h + 64.0,
            width: panel_w - 94.0,
            height: panel_h - 150.0,
        };
        surface_panel(&mut svg, g, &area, colour.as_ref(), data.update_s);
    }
    if let Some(cs) = colour {
        colour_bar(
            &mut svg,
            &cs,
            left + cols as f64 * panel_w + 30.0,
            top + 64.0,
            410.0,
        );
    }
    svg.finish()
}

fn surface_panel(
    svg: &mut Svg,
    g: &SurfaceGrid,
    area: &Area,
    colour: Option<&ColourScale>,
    update_s: f64,
) {
    let dl = spacing(&g.lag_s, update_s * g.lag_block as f64);
    let de = spacing(&g.etas, 0.01);
    let (lag_lo, lag_hi) = g
        .lag_s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let (eta_lo, eta_hi) = g
        .etas
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let head = TextStyle::size(15.0).bold();
    svg.text(area.left, area.top - 40.0, &hz(g.frequency_hz), head);
    let small = TextStyle::size(12.0);
    match &g.best {
        Some(b) => {
            let k = g.lags_updates.get(b.lag_index).copied().unwrap_or(0);
            svg.text(
                area.left,
                area.top - 23.0,
                &format!(
                    "best: lag {} (k = {k}), \u{3b7} {:.3}",
                    lag_text(b.lag_s),
                    b.eta
                ),
                small,
            );
            svg.text(
                area.left,
                area.top - 8.0,
                &format!("\u{394} = {:.3}\u{b0}", b.delta_deg),
                small,
            );
        }
        None => svg.text(area.left, area.top - 23.0, "no estimate", small),
    }
    if !(lag_lo.is_finite() && eta_lo.is_finite()) {
        return;
    }
    let xs = Scale::new(
        (lag_lo - dl / 2.0, lag_hi + dl / 2.0),
        (area.left, area.right()),
    );
    let ys = Scale::new(
        (eta_lo - de / 2.0, eta_hi + de / 2.0),
        (area.bottom(), area.top),
    );
    let xticks = if g.lag_s.len() <= 13 {
        let step = spacing(&g.lag_s, 1.0);
        Ticks {
            values: g.lag_s.clone(),
            labels: g.lag_s.iter().map(|&v| tick_label(v, step)).collect(),
        }
    } else {
        Ticks::nice(&xs, 6)
    };
    let yticks = Ticks::nice(&ys, 8);
    axes(
        svg,
        area,
        &xs,
        &ys,
        &xticks,
        &yticks,
        &format!("lag (s), k = lag / {}", lag_text(update_s)),
        "\u{3b7} = cos \u{3c8}",
    );
    // Cells, over the grid lines: runs of same-level neighbours along eta, one path per
    // colour level, edges on whole pixels so that neighbours meet without seams.
    let mut paths: Vec<(String, String)> = Vec::new();
    for (i, &lag) in g.lag_s.iter().enumerate() {
        let (x0, x1) = (
            xs.map(lag - dl / 2.0).round(),
            xs.map(lag + dl / 2.0).round(),
        );
        let Some(row) = g.delta_deg.get(i) else {
            continue;
        };
        let fill_of = |v: Option<f64>| -> String {
            match (v, colour) {
                (Some(v), Some(cs)) => ramp((cs.t(v) * LEVELS).round() / LEVELS),
                _ => NO_FIT.to_string(),
            }
        };
        let mut run: Option<(String, f64, f64)> = None; // fill, y top, y bottom
        let mut emit = |fill: String, top: f64, bottom: f64| {
            if bottom <= top {
                return;
            }
            let d = format!(
                "M{} {}h{}v{}h-{}z",
                num(x0),
                num(top),
                num(x1 - x0),
                num(bottom - top),
                num(x1 - x0)
            );
            match paths.iter_mut().find(|(f, _)| *f == fill) {
                Some((_, path)) => path.push_str(&d),
                None => paths.push((fill, d)),
            }
        };
        for (j, &eta) in g.etas.iter().enumerate() {
            let fill = fill_of(row.get(j).copied().flatten());
            let (ya, yb) = (
                ys.map(eta + de / 2.0).round(),
                ys.map(eta - de / 2.0).round(),
            );
            let (top, bottom) = (ya.min(yb), ya.max(yb));
            run = match run {
                Some((f, t, b)) if f == fill => Some((f, t.min(top), b.max(bottom))),
                Some((f, t, b)) => {
                    emit(f, t, b);
                    Some((fill, top, bottom))
                }
                None => Some((fill, top, bottom)),
            };
        }
        if let Some((f, t, b)) = run {
            emit(f, t, b);
        }
    }
    svg.raw("<g class=\"cells\" shape-rendering=\"crispEdges\">\n");
    for (fill, d) in &paths {
        svg.raw(&format!("<path d=\"{d}\" fill=\"{fill}\"/>\n"));
    }
    svg.raw("</g>\n");
    svg.frame(&area);
    // The smallest Delta of each lag.
    let minima: Vec<(f64, f64)> = g
        .lag_s
        .iter()
        .zip(&g.delta_deg)
        .filter_map(|(&lag, row)| {
            let (j, _) = row
                .iter()
                .enumerate()
                .filter_map(|(j, v)| v.map(|v| (j, v)))
                .fold(None, |acc: Option<(usize, f64)>, (j, v)| match acc {
                    Some((_, b)) if b <= v => acc,
                    _ => Some((j, v)),
                })?;
            Some((xs.map(lag), ys.map(*g.etas.get(j)?)))
        })
        .collect();
    svg.begin_group("row-minima");
    svg.points(&minima, "#ffffff", 3.5);
    svg.end_group();
    if let Some(b) = &g.best {
        if let (Some(&lag), Some(&eta)) = (g.lag_s.get(b.lag_index), g.etas.get(b.eta_index)) {
            let (bx, by) = (xs.map(lag), ys.map(eta));
            svg.begin_group("best");
            svg.circle(bx, by, 7.0, "none", "#ffffff", 3.0);
            svg.circle(bx, by, 7.0, "none", "#d00000", 1.5);
            svg.end_group();
        }
    }
}

fn colour_bar(svg: &mut Svg, cs: &ColourScale, x: f64, top: f64, height: f64) {
    let stops: Vec<String> = (0..=32).map(|i| ramp(i as f64 / 32.0)).collect();
    svg.vertical_gradient("delta-ramp", &stops);
    svg.text(x, top - 14.0, "\u{394} (deg)", TextStyle::size(13.0).bold());
    svg.raw(&format!(
        "<rect class=\"colour-bar\" x=\"{}\" y=\"{}\" width=\"20\" height=\"{}\" fill=\"url(#delta-ramp)\" stroke=\"#444\"/>\n",
        super::svg::num(x),
        super::svg::num(top),
        super::svg::num(height)
    ));
    let ticks = cs.ticks();
    let step = if cs.log {
        0.0
    } else {
        ticks
            .windows(2)
            .map(|w| w[1] - w[0])
            .next()
            .unwrap_or_else(|| nice_step(cs.max - cs.min, 6))
    };
    for v in ticks {
        let y = top + height * (1.0 - cs.t(v));
        svg.line(x + 20.0, y, x + 26.0, y, "#444", 1.0, None);
        let label = if cs.log {
            log_label(v)
        } else {
            tick_label(v, step)
        };
        svg.text(x + 29.0, y + 4.0, &label, TextStyle::size(12.0));
    }
    let note = if cs.log { "log scale" } else { "linear scale" };
    svg.text(
        x,
        top + height + 20.0,
        note,
        TextStyle::size(11.5).fill("#555"),
    );
}

fn log_label(v: f64) -> String {
    if v >= 1.0 {
        format!("{v:.0}")
    } else {
        let d = (-v.log10()).ceil().max(1.0) as usize;
        format!("{v:.d$}")
    }
}
