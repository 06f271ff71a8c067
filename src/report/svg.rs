//! A small hand-written SVG writer: a document with a `viewBox`, rectangles, lines,
//! polylines, point clouds as one path, escaped text; linear scales with "nice" ticks and
//! a perceptual colour ramp. Pure: everything ends in a `String`.

use std::fmt::Write;

/// Colours of the series, one per frequency (Okabe-Ito, readable for colour-blind people).
pub const PALETTE: [&str; 8] = [
    "#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9", "#000000", "#f0e442",
];

/// The colour of series `i`.
pub fn series_colour(i: usize) -> &'static str {
    PALETTE[i % PALETTE.len()]
}

/// Escapes text for element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            // Control characters are not allowed in XML 1.0.
            c if (c as u32) < 0x20 && c != '\t' && c != '\n' && c != '\r' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A coordinate with one decimal (a tenth of a pixel), without "-0" or a trailing ".0".
pub fn num(v: f64) -> String {
    let v = if v.is_finite() { v } else { 0.0 };
    let r = (v * 10.0).round() / 10.0;
    let r = if r == 0.0 { 0.0 } else { r };
    if r.fract() == 0.0 {
        format!("{r:.0}")
    } else {
        format!("{r:.1}")
    }
}

/// Horizontal anchoring of a text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    Start,
    Middle,
    End,
}

impl Anchor {
    fn as_str(self) -> &'static str {
        match self {
            Anchor::Start => "start",
            Anchor::Middle => "middle",
            Anchor::End => "end",
        }
    }
}

/// How a text is drawn.
#[derive(Debug, Clone, Copy)]
pub struct TextStyle<'a> {
    pub size: f64,
    pub anchor: Anchor,
    pub bold: bool,
    pub fill: &'a str,
    /// Degrees, about the anchor point (-90: reads bottom to top).
    pub rotate: f64,
}

impl Default for TextStyle<'_> {
    fn default() -> Self {
        TextStyle {
            size: 13.0,
            anchor: Anchor::Start,
            bold: false,
            fill: "#222",
            rotate: 0.0,
        }
    }
}

impl<'a> TextStyle<'a> {
    pub fn size(size: f64) -> Self {
        TextStyle {
            size,
            ..Default::default()
        }
    }
    pub fn anchor(mut self, anchor: Anchor) -> Self {
        self.anchor = anchor;
        self
    }
    pub fn bold(mut self) -> Self {
        self.bold = true;
        self
    }
    pub fn fill(mut self, fill: &'a str) -> Self {
        self.fill = fill;
        self
    }
    pub fn rotate(mut self, deg: f64) -> Self {
        self.rotate = deg;
        self
    }
}

/// An SVG document being written.
#[derive(Debug, Clone)]
pub struct Svg {
    buf: String,
    clips: usize,
}

impl Svg {
    /// A `width` x `height` document (user units = pixels at 1:1) on a white background.
    pub fn new(width: f64, height: f64) -> Svg {
        let mut buf = String::with_capacity(16 * 1024);
        let _ = write!(
            buf,
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
             <svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" \
             viewBox=\"0 0 {w} {h}\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\">\n\
             <rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" fill=\"#ffffff\"/>\n",
            w = num(width),
            h = num(height)
        );
        Svg { buf, clips: 0 }
    }

    /// Appends markup as it is (the caller escapes).
    pub fn raw(&mut self, s: &str) {
        self.buf.push_str(s);
    }

    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, fill: &str, stroke: Option<&str>) {
        let _ = write!(
            self.buf,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\"",
            num(x),
            num(y),
            num(w.max(0.0)),
            num(h.max(0.0)),
            escape(fill)
        );
        if let Some(s) = stroke {
            let _ = write!(self.buf, " stroke=\"{}\"", escape(s));
        }
        self.buf.push_str("/>\n");
    }

    /// A line; `dash` is an SVG dash array such as "6 4".
    #[allow(clippy::too_many_arguments)]
    pub fn line(
        &mut self,
        x1: f64,
        y1: f64,
        x2: f64,
        y2: f64,
        stroke: &str,
        width: f64,
        dash: Option<&str>,
    ) {
        let _ = write!(
            self.buf,
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-width=\"{}\"",
            num(x1),
            num(y1),
            num(x2),
            num(y2),
            escape(stroke),
            width
        );
        if let Some(d) = dash {
            let _ = write!(self.buf, " stroke-dasharray=\"{}\"", escape(d));
        }
        self.buf.push_str("/>\n");
    }

    /// An open polyline through `points` (nothing for fewer than two).
    pub fn polyline(
        &mut self,
        points: &[(f64, f64)],
        stroke: &str,
        width: f64,
        dash: Option<&str>,
    ) {
        if points.len() < 2 {
            return;
        }
        self.buf.push_str("<polyline points=\"");
        self.push_points(points);
        let _ = write!(
            self.buf,
            "\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" stroke-linejoin=\"round\"",
            escape(stroke),
            width
        );
        if let Some(d) = dash {
            let _ = write!(self.buf, " stroke-dasharray=\"{}\"", escape(d));
        }
        self.buf.push_str("/>\n");
    }

    /// "x,y x,y ..." of a polyline or polygon.
    fn push_points(&mut self, points: &[(f64, f64)]) {
        for (i, &(x, y)) in points.iter().enumerate() {
            if i > 0 {
                self.buf.push(' ');
            }
            let _ = write!(self.buf, "{},{}", num(x), num(y));
        }
    }

    /// The border of a plot area.
    pub fn frame(&mut self, area: &Area) {
        self.rect(
            area.left,
            area.top,
            area.width,
            area.height,
            "none",
            Some("#444"),
        );
    }

    /// A closed, filled polygon.
    pub fn polygon(&mut self, points: &[(f64, f64)], fill: &str, opacity: f64) {
        if points.len() < 3 {
            return;
        }
        self.buf.push_str("<polygon points=\"");
        self.push_points(points);
        let _ = writeln!(
            self.buf,
            "\" fill=\"{}\" fill-opacity=\"{}\"/>",
            escape(fill),
            opacity
        );
    }

    /// Round dots of `diameter` at `points`, all in one path (a zero-length segment per
    /// point with round caps): a few bytes a point, so thousands stay small.
    pub fn points(&mut self, points: &[(f64, f64)], colour: &str, diameter: f64) {
        if points.is_empty() {
            return;
        }
        self.buf.push_str("<path class=\"points\" d=\"");
        for &(x, y) in points {
            let _ = write!(self.buf, "M{} {}h0", num(x), num(y));
        }
        let _ = writeln!(
            self.buf,
            "\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" stroke-linecap=\"round\"/>",
            escape(colour),
            diameter
        );
    }

    pub fn circle(&mut self, cx: f64, cy: f64, r: f64, fill: &str, stroke: &str, width: f64) {
        let _ = writeln!(
            self.buf,
            "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"{}\" stroke=\"{}\" stroke-width=\"{}\"/>",
            num(cx),
            num(cy),
            num(r),
            escape(fill),
            escape(stroke),
            width
        );
    }

    /// A text (escaped) at (x, y), y being the baseline.
    pub fn text(&mut self, x: f64, y: f64, text: &str, style: TextStyle<'_>) {
        let _ = write!(
            self.buf,
            "<text x=\"{}\" y=\"{}\" font-size=\"{}\" fill=\"{}\"",
            num(x),
            num(y),
            style.size,
            escape(style.fill)
        );
        if style.anchor != Anchor::Start {
            let _ = write!(self.buf, " text-anchor=\"{}\"", style.anchor.as_str());
        }
        if style.bold {
            self.buf.push_str(" font-weight=\"bold\"");
        }
        if style.rotate != 0.0 {
            let _ = write!(
                self.buf,
                " transform=\"rotate({} {} {})\"",
                style.rotate,
                num(x),
                num(y)
            );
        }
        let _ = writeln!(self.buf, ">{}</text>", escape(text));
    }

    /// Opens a group clipped to a rectangle (close with [`Svg::end_group`]).
    pub fn begin_clip(&mut self, x: f64, y: f64, w: f64, h: f64) {
        self.clips += 1;
        let id = format!("clip{}", self.clips);
        let _ = writeln!(
            self.buf,
            "<clipPath id=\"{id}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath>\n\
             <g clip-path=\"url(#{id})\">",
            num(x),
            num(y),
            num(w),
            num(h)
        );
    }

    /// Opens a plain group with a class (for readers of the file and the tests).
    pub fn begin_group(&mut self, class: &str) {
        let _ = writeln!(self.buf, "<g class=\"{}\">", escape(class));
    }

    pub fn end_group(&mut self) {
        self.buf.push_str("</g>\n");
    }

    /// Defines a vertical linear gradient `id` (top `stops[last]`, bottom `stops[0]`).
    pub fn vertical_gradient(&mut self, id: &str, stops: &[String]) {
        let _ = write!(
            self.buf,
            "<defs><linearGradient id=\"{}\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">",
            escape(id)
        );
        let n = stops.len().max(2) - 1;
        for (i, c) in stops.iter().enumerate() {
            let _ = write!(
                self.buf,
                "<stop offset=\"{:.3}\" stop-color=\"{}\"/>",
                i as f64 / n as f64,
                escape(c)
            );
        }
        self.buf.push_str("</linearGradient></defs>\n");
    }

    /// The finished document.
    pub fn finish(mut self) -> String {
        self.buf.push_str("</svg>\n");
        self.buf
    }
}

/// A linear map from a data interval onto a pixel interval (either may be reversed: the
/// y axis maps upwards).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    pub d0: f64,
    pub d1: f64,
    pub r0: f64,
    pub r1: f64,
}

impl Scale {
    pub fn new(domain: (f64, f64), range: (f64, f64)) -> Scale {
        Scale {
            d0: domain.0,
            d1: domain.1,
            r0: range.0,
            r1: range.1,
        }
    }

    pub fn map(&self, v: f64) -> f64 {
        let span = self.d1 - self.d0;
        if span == 0.0 || !span.is_finite() {
            return (self.r0 + self.r1) / 2.0;
        }
        self.r0 + (v - self.d0) / span * (self.r1 - self.r0)
    }

    /// Pixels per data unit (signed).
    pub fn ratio(&self) -> f64 {
        let span = self.d1 - self.d0;
        if span == 0.0 {
            0.0
        } else {
            (self.r1 - self.r0) / span
        }
    }
}

/// A step of 1, 2, 2.5 or 5 times a power of ten giving the number of intervals over
/// `span` closest to `target`.
pub fn nice_step(span: f64, target: usize) -> f64 {
    let span = span.abs();
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let target = target.max(1) as f64;
    let p = 10f64.powf((span / target).log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .map(|m| m * p)
        .into_iter()
        .min_by(|a, b| {
            let fa = (span / a - target).abs();
            let fb = (span / b - target).abs();
            fa.total_cmp(&fb)
        })
        .unwrap_or(p)
}

/// Ticks at multiples of a nice step within [lo, hi] (about `target` intervals).
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    if !(lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    if lo == hi {
        return vec![lo];
    }
    let step = nice_step(hi - lo, target);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last)
        .take(1000)
        .map(|i| {
            let v = i as f64 * step;
            if v.abs() < step * 1e-9 {
                0.0
            } else {
                v
            }
        })
        .collect()
}

/// A tick label with just the decimals its step needs.
pub fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step.is_finite() && step > 0.0 && step < 1.0 {
        let d = (-step.log10()).ceil() as usize;
        // 2.5 x 10^-k needs one more.
        if ((step * 10f64.powi(d as i32)) - (step * 10f64.powi(d as i32)).round()).abs() > 1e-6 {
            d + 1
        } else {
            d
        }
    } else if (step.fract()).abs() > 1e-9 {
        1
    } else {
        0
    };
    let s = format!("{v:.decimals$}");
    // A minus sign a person reads as one.
    if s.starts_with('-') && s.trim_start_matches(['-', '0', '.']).is_empty() {
        s.trim_start_matches('-').to_string()
    } else {
        s.replacen('-', "\u{2212}", 1)
    }
}

/// A data range with a margin, never empty: equal ends are widened by `min_half_width`
/// (or 5 % of their magnitude, whichever is larger).
pub fn padded_range(lo: f64, hi: f64, pad_fraction: f64, min_half_width: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    let span = hi - lo;
    let half = (span / 2.0 * (1.0 + 2.0 * pad_fraction))
        .max(min_half_width)
        .max(if span == 0.0 { lo.abs() * 0.05 } else { 0.0 });
    let mid = (lo + hi) / 2.0;
    (mid - half, mid + half)
}

/// A colour ramp for t in [0, 1]: viridis (dark blue for small Delta, yellow for large).
pub fn ramp(t: f64) -> String {
    const STOPS: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (71.0, 44.0, 122.0),
        (59.0, 81.0, 139.0),
        (44.0, 113.0, 142.0),
        (33.0, 144.0, 141.0),
        (39.0, 173.0, 129.0),
        (92.0, 200.0, 99.0),
        (170.0, 220.0, 50.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        mix(a.0, b.0),
        mix(a.1, b.1),
        mix(a.2, b.2)
    )
}

/// A plot area in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Area {
    pub left: f64,
    pub top: f64,
    pub width: f64,
    pub height: f64,
}

impl Area {
    pub fn right(&self) -> f64 {
        self.left + self.width
    }
    pub fn bottom(&self) -> f64 {
        self.top + self.height
    }
}

/// Axis ticks: positions (data units) and the step they were made with.
#[derive(Debug, Clone, PartialEq)]
pub struct Ticks {
    pub values: Vec<f64>,
    pub labels: Vec<String>,
}

impl Ticks {
    /// Nice ticks over a scale's domain.
    pub fn nice(scale: &Scale, target: usize) -> Ticks {
        let (lo, hi) = (scale.d0.min(scale.d1), scale.d0.max(scale.d1));
        let values = nice_ticks(lo, hi, target);
        let step = if values.len() >= 2 {
            values[1] - values[0]
        } else {
            nice_step(hi - lo, target)
        };
        let labels = values.iter().map(|&v| tick_label(v, step)).collect();
        Ticks { values, labels }
    }
}

/// Draws a frame around `area` with grid lines, tick marks and labels on the left and
/// bottom, and the axis titles.
#[allow(clippy::too_many_arguments)]
pub fn axes(
    svg: &mut Svg,
    area: &Area,
    x: &Scale,
    y: &Scale,
    xticks: &Ticks,
    yticks: &Ticks,
    xtitle: &str,
    ytitle: &str,
) {
    svg.begin_group("axes");
    for &v in &xticks.values {
        let px = x.map(v);
        svg.line(px, area.top, px, area.bottom(), "#e4e4e4", 1.0, None);
    }
    for &v in &yticks.values {
        let py = y.map(v);
        svg.line(area.left, py, area.right(), py, "#e4e4e4", 1.0, None);
    }
    svg.frame(&area);
    let small = TextStyle::size(12.0);
    for (&v, label) in xticks.values.iter().zip(&xticks.labels) {
        let px = x.map(v);
        svg.line(
            px,
            area.bottom(),
            px,
            area.bottom() + 5.0,
            "#444",
            1.0,
            None,
        );
        svg.text(
            px,
            area.bottom() + 19.0,
            label,
            small.anchor(Anchor::Middle),
        );
    }
    for (&v, label) in yticks.values.iter().zip(&yticks.labels) {
        let py = y.map(v);
        svg.line(area.left - 5.0, py, area.left, py, "#444", 1.0, None);
        svg.text(area.left - 8.0, py + 4.0, label, small.anchor(Anchor::End));
    }
    let title = TextStyle::size(14.0);
    svg.text(
        area.left + area.width / 2.0,
        area.bottom() + 42.0,
        xtitle,
        title.anchor(Anchor::Middle),
    );
    let ty = area.top + area.height / 2.0;
    svg.text(
        area.left - 58.0,
        ty,
        ytitle,
        title.anchor(Anchor::Middle).rotate(-90.0),
    );
    svg.end_group();
}

/// One legend entry's symbol.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Symbol<'a> {
    Dot(&'a str),
    Line(&'a str, Option<&'a str>),
    /// A square filled as a shaded area is: colour, opacity.
    Shade(&'a str, f64),
}

/// A legend: one symbol and text per row, from (x, y) downwards.
pub fn legend(svg: &mut Svg, x: f64, y: f64, rows: &[(Symbol<'_>, String)]) {
    svg.begin_group("legend");
    for (i, (symbol, text)) in rows.iter().enumerate() {
        let cy = y + i as f64 * 20.0;
        match *symbol {
            Symbol::Dot(c) => svg.points(&[(x + 9.0, cy - 4.0)], c, 7.0),
            Symbol::Line(c, dash) => svg.line(x, cy - 4.0, x + 18.0, cy - 4.0, c, 2.0, dash),
            Symbol::Shade(c, opacity) => {
                let (l, t) = (x + 3.0, cy - 10.0);
                let corners = [(l, t), (l + 12.0, t), (l + 12.0, t + 12.0), (l, t + 12.0)];
                svg.polygon(&corners, c, opacity);
            }
        }
        svg.text(x + 24.0, cy, text, TextStyle::size(12.5));
    }
    svg.end_group();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped() {
        assert_eq!(
            escape("a<b & \"c\" 'd'>"),
            "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;"
        );
        let mut s = Svg::new(10.0, 10.0);
        s.text(1.0, 2.0, "</text><script>&", TextStyle::default());
        let doc = s.finish();
        assert!(
            doc.contains("&lt;/text&gt;&lt;script&gt;&amp;</text>"),
            "{doc}"
        );
        assert!(!doc.contains("<script>"));
    }

    #[test]
    fn numbers_are_short() {
        assert_eq!(num(12.0), "12");
        assert_eq!(num(12.345), "12.3");
        assert_eq!(num(-0.01), "0");
        assert_eq!(num(f64::NAN), "0");
    }

    #[test]
    fn ticks_are_nice() {
        assert_eq!(
            nice_ticks(0.0, 10.0, 5),
            vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
        );
        assert_eq!(
            nice_ticks(-0.93, 0.41, 5),
            vec![-0.75, -0.5, -0.25, 0.0, 0.25]
        );
        assert_eq!(nice_ticks(3.0, 3.0, 5), vec![3.0]);
        let t = nice_ticks(0.851, 1.049, 5);
        assert_eq!(t.len(), 3, "{t:?}"); // 0.9, 0.95, 1.0: 0.85 and 1.05 are outside
        assert!((t[0] - 0.9).abs() < 1e-12);
        assert_eq!(tick_label(0.25, 0.25), "0.25");
        assert_eq!(tick_label(-0.5, 0.25), "\u{2212}0.50");
        assert_eq!(tick_label(-0.0, 0.25), "0.00");
        assert_eq!(tick_label(1500.0, 500.0), "1500");
        assert_eq!(tick_label(0.95, 0.05), "0.95");
        assert_eq!(tick_label(2.5, 2.5), "2.5");
    }

    #[test]
    fn scales_map_both_ways_and_survive_empty_domains() {
        let x = Scale::new((0.0, 10.0), (100.0, 200.0));
        assert_eq!(x.map(5.0), 150.0);
        let y = Scale::new((-1.0, 1.0), (500.0, 100.0));
        assert_eq!(y.map(1.0), 100.0);
        assert_eq!(y.map(0.0), 300.0);
        let flat = Scale::new((2.0, 2.0), (0.0, 50.0));
        assert_eq!(flat.map(2.0), 25.0);
        assert_eq!(padded_range(0.3, 0.3, 0.05, 0.01), (0.285, 0.315));
        assert_eq!(padded_range(0.0, 0.0, 0.05, 0.01), (-0.01, 0.01));
        let (lo, hi) = padded_range(0.0, 1.0, 0.05, 0.0);
        assert!((lo + 0.05).abs() < 1e-12 && (hi - 1.05).abs() < 1e-12);
    }

    #[test]
    fn points_are_one_path() {
        let mut s = Svg::new(10.0, 10.0);
        s.points(&[(1.0, 2.0), (3.0, 4.0), (5.0, 6.0)], "#000", 3.0);
        let doc = s.finish();
        assert_eq!(doc.matches("<path").count(), 1);
        assert_eq!(doc.matches("h0").count(), 3);
        assert!(doc.contains("M1 2h0M3 4h0M5 6h0"));
    }

    #[test]
    fn ramp_ends() {
        assert_eq!(ramp(0.0), "#440154");
        assert_eq!(ramp(1.0), "#fde725");
        assert_eq!(ramp(f64::NAN), "#440154");
    }
}
