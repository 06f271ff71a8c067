//! The report's pictures: well-formed XML, the expected series and points, data at the
//! pixels the axes say, escaped text, the edge cases; report.json; the file errors.

use super::plots::{self, ColourScale};
use super::*;
use crate::config::Config;
use crate::orientation::PaperEstimator;

const S: i64 = 1_000_000_000;
const T0: i64 = 1_800_000_000 * S;

/// An element of a parsed document.
#[derive(Debug, Clone)]
struct Element {
    name: String,
    attrs: Vec<(String, String)>,
    text: String,
    /// Names of the enclosing elements, outermost first.
    parents: Vec<String>,
}

impl Element {
    fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
    fn num(&self, key: &str) -> f64 {
        self.attr(key)
            .and_then(|v| v.parse().ok())
            .unwrap_or(f64::NAN)
    }
    fn class(&self) -> &str {
        self.attr("class").unwrap_or("")
    }
}

fn unescape(s: &str) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = s;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        let end = rest[i..].find(';').ok_or(format!("bare & in {s:?}"))?;
        out.push_str(match &rest[i..i + end + 1] {
            "&amp;" => "&",
            "&lt;" => "<",
            "&gt;" => ">",
            "&quot;" => "\"",
            "&#39;" => "'",
            e => return Err(format!("unknown entity {e}")),
        });
        rest = &rest[i + end + 1..];
    }
    out.push_str(rest);
    if out.contains('<') && s.contains('<') {
        return Err(format!("raw < in {s:?}"));
    }
    Ok(out)
}

/// A small XML well-formedness check and parser: one root, balanced tags, quoted
/// attributes, only the five entities, no raw `<` or `&` in text. Returns every element
/// (with its direct text) in document order.
fn parse_xml(doc: &str) -> Result<Vec<Element>, String> {
    let mut elements: Vec<Element> = Vec::new();
    let mut stack: Vec<(String, usize)> = Vec::new();
    let mut roots = 0;
    let mut rest = doc;
    if let Some(r) = rest.strip_prefix("<?xml") {
        let end = r.find("?>").ok_or("unterminated declaration")?;
        rest = &r[end + 2..];
    }
    loop {
        let lt = rest.find('<');
        let text = &rest[..lt.unwrap_or(rest.len())];
        let text = unescape(text)?;
        match stack.last() {
            Some(&(_, idx)) => elements[idx].text.push_str(&text),
            None if !text.trim().is_empty() => {
                return Err(format!("text outside the root: {text:?}"))
            }
            None => {}
        }
        let Some(lt) = lt else { break };
        rest = &rest[lt + 1..];
        let gt = rest.find('>').ok_or("unterminated tag")?;
        let tag = &rest[..gt];
        rest = &rest[gt + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let (open, _) = stack.pop().ok_or(format!("</{name}> closes nothing"))?;
            if open != name.trim() {
                return Err(format!("<{open}> closed by </{name}>"));
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name_end = body.find(char::is_whitespace).unwrap_or(body.len());
        let name = &body[..name_end];
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == ':')
        {
            return Err(format!("bad element name in <{tag}>"));
        }
        let mut attrs = Vec::new();
        let mut a = body[name_end..].trim_start();
        while !a.is_empty() {
            let eq = a
                .find('=')
                .ok_or(format!("attribute without value in <{tag}>"))?;
            let key = a[..eq].trim().to_string();
            let after = &a[eq + 1..];
            let quote = after.chars().next().ok_or("no value")?;
            if quote != '"' {
                return Err(format!("unquoted attribute {key} in <{tag}>"));
            }
            let close = after[1..].find('"').ok_or("unterminated attribute")?;
            let value = unescape(&after[1..1 + close])?;
            if attrs.iter().any(|(k, _): &(String, String)| *k == key) {
                return Err(format!("repeated attribute {key}"));
            }
            attrs.push((key, value));
            a = after[close + 2..].trim_start();
        }
        if stack.is_empty() {
            roots += 1;
        }
        elements.push(Element {
            name: name.to_string(),
            attrs,
            text: String::new(),
            parents: stack.iter().map(|(n, _)| n.clone()).collect(),
        });
        if !self_closing {
            stack.push((name.to_string(), elements.len() - 1));
        }
    }
    if let Some((open, _)) = stack.last() {
        return Err(format!("<{open}> never closed"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements"));
    }
    Ok(elements)
}

/// Every element of one SVG, checked.
fn svg_elements(doc: &str) -> Vec<Element> {
    let els = parse_xml(doc).unwrap_or_else(|e| panic!("not well-formed: {e}"));
    assert_eq!(els[0].name, "svg");
    assert!(els[0].attr("viewBox").is_some());
    els
}

/// The dots of a `points` path: "M x y h0" each.
fn dots(path_d: &str) -> Vec<(f64, f64)> {
    path_d
        .split('M')
        .filter(|p| !p.is_empty())
        .map(|p| {
            let p = p.trim_end_matches("h0");
            let mut it = p.split(' ').map(|v| v.parse::<f64>().unwrap());
            (it.next().unwrap(), it.next().unwrap())
        })
        .collect()
}

fn polyline(points: &str) -> Vec<(f64, f64)> {
    points
        .split(' ')
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
}

/// The path or polyline inside the group of class `class`.
fn in_group<'a>(els: &'a [Element], class: &str) -> Vec<&'a Element> {
    let start = els
        .iter()
        .position(|e| e.name == "g" && e.class() == class)
        .unwrap_or_else(|| panic!("no group {class}"));
    let depth = els[start].parents.len();
    els[start + 1..]
        .iter()
        .take_while(|e| e.parents.len() > depth)
        .collect()
}

/// Parses a tick label ("−0.25", "1500").
fn label_value(text: &str) -> Option<f64> {
    text.replace('\u{2212}', "-").parse().ok()
}

/// Least-squares line px = a + b value through the tick labels chosen by `pick`.
fn axis_fit(els: &[Element], pick: impl Fn(&Element) -> Option<(f64, f64)>) -> (f64, f64) {
    let pts: Vec<(f64, f64)> = els
        .iter()
        .filter(|e| e.name == "text" && e.parents.iter().any(|p| p == "g"))
        .filter_map(pick)
        .collect();
    assert!(pts.len() >= 2, "too few tick labels: {pts:?}");
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let b = sxy / sxx;
    for p in &pts {
        assert!(
            (my + b * (p.0 - mx) - p.1).abs() < 0.3,
            "ticks not on a line: {pts:?}"
        );
    }
    (my - b * mx, b)
}

/// Y axis ticks: labels anchored at the end, just left of the area; their baseline is
/// 4 px below the tick.
fn y_axis(els: &[Element], area_left: f64) -> (f64, f64) {
    axis_fit(els, |e| {
        let x = e.num("x");
        ((x - (area_left - 8.0)).abs() < 0.05 && e.attr("text-anchor") == Some("end"))
            .then(|| Some((label_value(&e.text)?, e.num("y") - 4.0)))
            .flatten()
    })
}

/// X axis ticks: labels centred 19 px below the area's bottom.
fn x_axis(els: &[Element], area_bottom: f64) -> (f64, f64) {
    x_axis_within(els, area_bottom, f64::NEG_INFINITY, f64::INFINITY)
}

/// [`x_axis`] of the panel between `left` and `right`.
fn x_axis_within(els: &[Element], area_bottom: f64, left: f64, right: f64) -> (f64, f64) {
    axis_fit(els, |e| {
        let x = e.num("x");
        ((e.num("y") - (area_bottom + 19.0)).abs() < 0.05
            && e.attr("text-anchor") == Some("middle")
            && (left..=right).contains(&x))
        .then(|| Some((label_value(&e.text)?, x)))
        .flatten()
    })
}

/// A noiseless run at alpha 40 deg: the ship on a straight line right of n, a fix every
/// 2 s, each bearing stamped `lag_updates` updates after the fix it describes, measured
/// at the subarray centre of the default array.
fn noiseless(frequencies: &[f64], lag_updates: i64, source: &str) -> ReportData {
    let mut config = Config::default();
    config.bearing.frequencies_hz = frequencies.to_vec().into();
    // Bearings made with the paper's model (the ship at t - lag, whole updates): the paper
    // method fits them exactly.
    config.orientation.method = crate::config::Method::Paper;
    let origin_m = config.bearing_origin_m();
    let (u, v) = 40f64.to_radians().sin_cos();
    let mut estimator = PaperEstimator::from_config(&config).unwrap();
    let mut track = Vec::new();
    let mut bearings = Vec::new();
    let lag_ns = lag_updates * 2 * S;
    for i in 0..80i64 {
        let t = T0 + i * 2 * S;
        let along = -900.0 + 25.0 * i as f64;
        let (x, y) = (along * u + 700.0 * v, along * v - 700.0 * u);
        track.push(LocalFix {
            timestamp_ns: t,
            x_m: x,
            y_m: y,
        });
        let (dx, dy) = (x - origin_m * u, y - origin_m * v);
        let xi = (u * dx + v * dy) / dx.hypot(dy);
        for &f in frequencies {
            bearings.push(BearingPoint {
                timestamp_ns: t + lag_ns,
                frequency_hz: f,
                xi,
            });
        }
    }
    // Bearings and fixes in time order, as a replay feeds them.
    let mut events: Vec<(i64, Option<usize>, Option<usize>)> = track
        .iter()
        .enumerate()
        .map(|(i, f)| (f.timestamp_ns, Some(i), None))
        .chain(
            bearings
                .iter()
                .enumerate()
                .map(|(j, b)| (b.timestamp_ns, None, Some(j))),
        )
        .collect();
    events.sort_by_key(|e| (e.0, e.2.is_some()));
    for (_, fix, bearing) in events {
        if let Some(i) = fix {
            estimator.add_fix(track[i]);
        }
        if let Some(j) = bearing {
            let b = &bearings[j];
            estimator.add_bearing(&crate::bearing::Bearing::clean(
                b.timestamp_ns,
                b.frequency_hz,
                b.xi,
            ));
        }
    }
    let estimate = estimator.estimate().expect("an estimate");
    ReportData {
        source: source.to_string(),
        start_ns: T0,
        update_s: 2.0,
        bearing_origin_m: origin_m,
        frequencies_hz: frequencies.to_vec(),
        track,
        bearings,
        estimate,
        surfaces: SurfaceGrid::of_estimator(&estimator, 2.0),
        fitted: crate::report::fitted_of(&estimator),
    }
}

#[test]
fn a_noiseless_run_is_predicted_exactly() {
    let data = noiseless(&[444.0, 666.0], 2, "sim");
    let e = &data.estimate;
    assert!((e.orientation_deg - 40.0).abs() < 1e-6, "{e:?}");
    assert_eq!(e.lag_s, 4.0);
    let a = analyse(&data);
    assert_eq!(a.frequencies.len(), 2);
    for f in &a.frequencies {
        assert_eq!(f.model.from, "frequency");
        assert_eq!(f.measured.xi.len(), 80);
        // Every bearing describes a fix: all covered, the residual nothing.
        assert_eq!(f.bearings_outside_track, 0);
        assert_eq!(f.residuals.xi.len(), 80);
        assert!(f.residual_rms_xi.unwrap() < 1e-6, "{:?}", f.residual_rms_xi);
        // The curve: one knot per fix, lag later.
        assert_eq!(f.predicted.t_s.len(), 80);
        assert_eq!(f.predicted.t_s[0], 4.0);
        assert!((f.predicted.xi[10] - f.measured.xi[10]).abs() < 1e-6);
    }
    assert_eq!(a.track.t_s[1], 2.0);
    assert_eq!(a.time_span_s, (4.0, 162.0));
}

#[test]
fn the_track_is_interpolated_linearly_and_not_extrapolated() {
    let track = [
        LocalFix {
            timestamp_ns: 10 * S,
            x_m: 0.0,
            y_m: 100.0,
        },
        LocalFix {
            timestamp_ns: 12 * S,
            x_m: 20.0,
            y_m: 80.0,
        },
    ];
    assert_eq!(track_at(&track, 11 * S), Some((10.0, 90.0)));
    assert_eq!(track_at(&track, 10 * S), Some((0.0, 100.0)));
    assert_eq!(track_at(&track, 12 * S), Some((20.0, 80.0)));
    assert_eq!(track_at(&track, 9 * S), None);
    assert_eq!(track_at(&track, 13 * S), None);
    assert_eq!(track_at(&[], 0), None);
    // n North, eta 0.9: a ship due North gives 0.9, due East 0 (broadside), and from a
    // measuring point 100 m along n, a ship at (100, 100) is abeam.
    let m = Model {
        orientation_deg: 0.0,
        u: 0.0,
        v: 1.0,
        lag_s: 0.0,
        eta: 0.9,
        from: "frequency",
    };
    assert!((predict_xi(&m, 0.0, 0.0, 50.0).unwrap() - 0.9).abs() < 1e-12);
    assert!(predict_xi(&m, 0.0, 50.0, 0.0).unwrap().abs() < 1e-12);
    assert!(predict_xi(&m, 100.0, 100.0, 100.0).unwrap().abs() < 1e-12);
    assert_eq!(predict_xi(&m, 0.0, 0.0, 0.0), None);
}

#[test]
fn every_picture_is_well_formed_and_names_its_files() {
    let data = noiseless(&[444.0, 666.0, 702.0], 2, "sim");
    let files = render(&data);
    let names: Vec<&str> = files.iter().map(|(n, _)| *n).collect();
    assert_eq!(
        names,
        [
            TRACK_SVG,
            BEARINGS_SVG,
            SURFACE_SVG,
            RESIDUALS_SVG,
            REPORT_JSON
        ]
    );
    for (name, text) in &files[..4] {
        let els = svg_elements(text);
        assert!(els.iter().any(|e| e.name == "text"), "{name} has no text");
        assert!(text.len() < 200_000, "{name}: {} bytes", text.len());
    }
}

#[test]
fn the_track_plot_has_equal_scales_north_up_and_the_array_at_the_origin() {
    let data = noiseless(&[444.0], 0, "sim");
    let a = analyse(&data);
    let doc = plots::track_svg(&data, &a);
    let els = svg_elements(&doc);
    let track = in_group(&els, "track");
    let line = track.iter().find(|e| e.name == "polyline").unwrap();
    let px = polyline(line.attr("points").unwrap());
    assert_eq!(px.len(), 80);
    let fixes = dots(
        track
            .iter()
            .find(|e| e.name == "path")
            .unwrap()
            .attr("d")
            .unwrap(),
    );
    assert_eq!(fixes.len(), 80);
    // The axes' tick labels give the mapping; both scales are the same, y upwards.
    let (ax, bx) = x_axis(&els, 62.0 + 620.0);
    let (ay, by) = y_axis(&els, 90.0);
    assert!(
        (bx + by).abs() < 1e-3 * bx.abs(),
        "x {bx} px/m, y {by} px/m"
    );
    assert!(bx > 0.0);
    for (k, f) in [0usize, 40, 79].map(|k| (k, data.track[k])) {
        assert!((ax + bx * f.x_m - px[k].0).abs() < 0.2, "fix {k} x");
        assert!((ay + by * f.y_m - px[k].1).abs() < 0.2, "fix {k} y");
    }
    // Sensor 0 is the origin; the arrow points along n (alpha 40: up and to the right).
    let array = in_group(&els, "array");
    let origin = array.iter().find(|e| e.name == "circle").unwrap();
    assert!((origin.num("cx") - ax).abs() < 0.2 && (origin.num("cy") - ay).abs() < 0.2);
    let shaft = array.iter().find(|e| e.name == "line").unwrap();
    let (dx, dy) = (
        shaft.num("x2") - shaft.num("x1"),
        shaft.num("y2") - shaft.num("y1"),
    );
    let drawn = dx.atan2(-dy).to_degrees();
    assert!((drawn - 40.0).abs() < 0.5, "arrow at {drawn} deg");
    assert!(
        doc.contains("n, \u{3b1} = 40.00\u{b0}"),
        "the arrow is labelled with alpha"
    );
    assert!(doc.contains("start (0 s)") && doc.contains("end (158 s)"));
}

#[test]
fn the_track_plot_shades_the_95_percent_interval_about_the_axis() {
    // One frequency: the paper's estimate has no interval, and nothing is shaded.
    let mut data = noiseless(&[444.0], 0, "sim");
    assert_eq!(data.estimate.ci95_deg, None);
    let doc = plots::track_svg(&data, &analyse(&data));
    let els = svg_elements(&doc);
    assert!(!els.iter().any(|e| e.class() == "ci95"));
    assert!(!els.iter().any(|e| e.attr("fill-opacity") == Some("0.15")));
    assert!(!doc.contains("95%"), "a legend entry without an interval");

    data.estimate.ci95_deg = Some([37.5, 42.25]);
    let doc = plots::track_svg(&data, &analyse(&data));
    let els = svg_elements(&doc);
    let wedge = in_group(&els, "ci95");
    assert_eq!(wedge.len(), 1);
    assert_eq!(wedge[0].name, "polygon");
    assert_eq!(wedge[0].attr("fill"), Some("#c00000"));
    assert_eq!(wedge[0].attr("fill-opacity"), Some("0.15"));
    // Two lobes from sensor 0: 37.5 to 42.25 deg clockwise from North, and opposite.
    let (ax, _) = x_axis(&els, 62.0 + 620.0);
    let (ay, _) = y_axis(&els, 90.0);
    let pts = polyline(wedge[0].attr("points").unwrap());
    assert_eq!(pts.len(), 2 * 26);
    for (lobe, turn) in [(&pts[..26], 0.0), (&pts[26..], 180.0)] {
        assert!((lobe[0].0 - ax).abs() < 0.2 && (lobe[0].1 - ay).abs() < 0.2);
        let angle = |p: (f64, f64)| (p.0 - ax).atan2(ay - p.1).to_degrees().rem_euclid(360.0);
        for (p, want) in [(lobe[1], 37.5 + turn), (lobe[25], 42.25 + turn)] {
            assert!((angle(p) - want).abs() < 0.05, "{} not {want}", angle(p));
        }
    }
    let legend = in_group(&els, "legend");
    let text = "95%: 37.50\u{b0} to 42.25\u{b0}";
    assert!(legend.iter().any(|e| e.text == text), "{doc}");
}

#[test]
fn the_bearing_plot_has_every_point_and_curve_where_the_axes_say() {
    let data = noiseless(&[444.0, 666.0, 702.0], 2, "sim");
    let a = analyse(&data);
    let doc = plots::bearings_svg(&data, &a);
    let els = svg_elements(&doc);
    let (ax, bx) = x_axis(&els, 62.0 + 470.0);
    let (ay, by) = y_axis(&els, 84.0);
    assert!(bx > 0.0 && by < 0.0);
    for (i, f) in a.frequencies.iter().enumerate() {
        let g = in_group(&els, &format!("series measured f{i}"));
        let pts = dots(g[0].attr("d").unwrap());
        assert_eq!(pts.len(), f.measured.t_s.len());
        for k in [0, 33, 79] {
            assert!((ax + bx * f.measured.t_s[k] - pts[k].0).abs() < 0.2);
            assert!((ay + by * f.measured.xi[k] - pts[k].1).abs() < 0.2);
        }
        let g = in_group(&els, &format!("series predicted f{i}"));
        assert_eq!(
            polyline(g[0].attr("points").unwrap()).len(),
            f.predicted.t_s.len()
        );
    }
    assert_eq!(
        doc.matches("class=\"points\"").count(),
        3 + 3,
        "3 series, 6 legend dots"
    );
    assert!(
        doc.contains("2027-01-15T08:00:00Z"),
        "the UTC start is in the title"
    );
}

#[test]
fn the_residual_plot_has_a_zero_line_and_the_rms_in_its_legend() {
    let mut data = noiseless(&[444.0], 0, "sim");
    // Known residuals: every other bearing 0.01 off.
    for (k, b) in data.bearings.iter_mut().enumerate() {
        if k % 2 == 1 {
            b.xi += 0.01;
        }
    }
    let a = analyse(&data);
    let rms = a.frequencies[0].residual_rms_xi.unwrap();
    assert!((rms - 0.01 / 2f64.sqrt()).abs() < 1e-3, "{rms}");
    let doc = plots::residuals_svg(&data, &a);
    let els = svg_elements(&doc);
    let (ay, by) = y_axis(&els, 84.0);
    let pts = dots(in_group(&els, "series residuals f0")[0].attr("d").unwrap());
    assert_eq!(pts.len(), 80);
    let r = &a.frequencies[0].residuals.xi;
    for k in [0, 1, 50, 51] {
        assert!((ay + by * r[k] - pts[k].1).abs() < 0.2, "residual {k}");
    }
    let zero = els
        .iter()
        .find(|e| e.name == "line" && e.attr("stroke") == Some("#000000"))
        .unwrap();
    assert!((zero.num("y1") - ay).abs() < 0.2);
    assert!(
        doc.contains(&format!("444 Hz: rms {rms:.4} (80 bearings)")),
        "{doc}"
    );
}

#[test]
fn the_surface_marks_the_best_cell_on_its_axes() {
    let data = noiseless(&[444.0, 666.0], 2, "sim");
    let doc = plots::surface_svg(&data);
    let els = svg_elements(&doc);
    let best = data.surfaces[0].best.unwrap();
    assert_eq!(best.lag_s, 4.0);
    // Panel 0's area: left 20 + 74, top 70 + 64, 410 high.
    let (ax, bx) = x_axis_within(&els, 134.0 + 410.0, 94.0, 94.0 + 176.0);
    let (ay, by) = y_axis(&els, 94.0);
    let marks: Vec<&Element> = in_group(&els, "best")
        .into_iter()
        .filter(|e| e.name == "circle")
        .collect();
    assert!((marks[0].num("cx") - (ax + bx * best.lag_s)).abs() < 0.2);
    assert!((marks[0].num("cy") - (ay + by * best.eta)).abs() < 0.2);
    // One best mark per panel, a colour bar, cells of every lag.
    assert_eq!(doc.matches("class=\"best\"").count(), 2);
    assert!(doc.contains("class=\"colour-bar\""));
    assert_eq!(doc.matches("<g class=\"cells\"").count(), 2);
    assert!(doc.contains("best: lag 4 s (k = 2)"));
}

#[test]
fn text_is_escaped_everywhere() {
    let data = noiseless(&[444.0], 0, "run <1> & \"2\"");
    for (name, text) in render(&data) {
        if name.ends_with(".svg") {
            svg_elements(&text);
            assert!(text.contains("run &lt;1&gt; &amp; &quot;2&quot;"), "{name}");
            assert!(!text.contains("run <1>"), "{name}");
        }
    }
}

#[test]
fn one_frequency_and_a_frequency_without_estimate() {
    // 702 Hz is configured but has no bearing: no estimate, no fit, predicted from the
    // combined estimate; the pictures still draw.
    let mut data = noiseless(&[444.0], 0, "sim");
    data.frequencies_hz.push(702.0);
    let mut empty = data.surfaces[0].clone();
    empty.frequency_hz = 702.0;
    empty.best = None;
    for row in &mut empty.delta_deg {
        row.fill(None);
    }
    data.surfaces.push(empty);
    let a = analyse(&data);
    assert_eq!(a.frequencies[1].model.from, "combined");
    assert!(a.frequencies[1].measured.t_s.is_empty());
    assert_eq!(a.frequencies[1].residual_rms_xi, None);
    for (_, text) in &render(&data)[..4] {
        svg_elements(text);
    }
    let residuals = plots::residuals_svg(&data, &a);
    assert!(residuals.contains("702 Hz: no prediction"));
    let surface = plots::surface_svg(&data);
    assert!(surface.contains("no estimate"));
    assert_eq!(surface.matches("class=\"best\"").count(), 1);
}

#[test]
fn degenerate_ranges_still_draw() {
    // A ship coming straight in along n: every xi the same; one fix only; no surfaces.
    let mut data = noiseless(&[444.0], 0, "sim");
    let xi = 0.5;
    for b in &mut data.bearings {
        b.xi = xi;
    }
    data.track.truncate(1);
    data.surfaces.clear();
    let a = analyse(&data);
    for (name, text) in &render(&data)[..4] {
        let els = svg_elements(text);
        assert!(
            !text.contains("NaN") && !text.contains("inf"),
            "{name} has a non-finite number"
        );
        if *name == BEARINGS_SVG {
            let pts = dots(in_group(&els, "series measured f0")[0].attr("d").unwrap());
            assert_eq!(pts.len(), 80);
            // All on one row, inside the plot.
            assert!(pts.iter().all(|p| (p.1 - pts[0].1).abs() < 1e-9));
            assert!(pts[0].1 > 62.0 && pts[0].1 < 532.0);
        }
    }
    assert!(plots::surface_svg(&data).contains("no surface holds a fit"));
    assert_eq!(a.frequencies[0].residuals.xi.len(), 1);
    // And nothing at all.
    data.track.clear();
    data.bearings.clear();
    for (_, text) in &render(&data)[..4] {
        svg_elements(text);
    }
}

#[test]
fn long_runs_keep_the_files_small() {
    // 6 h of bearings every 2 s at three frequencies (32400 points), fixes every second.
    let mut data = noiseless(&[444.0, 666.0, 702.0], 0, "sim");
    let (u, v) = 40f64.to_radians().sin_cos();
    data.track = (0..21_600i64)
        .map(|i| {
            let along = -5000.0 + 0.5 * i as f64;
            LocalFix {
                timestamp_ns: T0 + i * S,
                x_m: along * u + 900.0 * v,
                y_m: along * v - 900.0 * u,
            }
        })
        .collect();
    data.bearings = (0..10_800i64)
        .flat_map(|i| {
            [444.0, 666.0, 702.0].map(|f| BearingPoint {
                timestamp_ns: T0 + (2 * i + 1) * S,
                frequency_hz: f,
                xi: ((i as f64) / 2000.0).sin(),
            })
        })
        .collect();
    let a = analyse(&data);
    assert!(a.frequencies[0].predicted.t_s.len() <= MAX_LINE_POINTS + 1);
    for (name, text) in &render(&data)[..4] {
        let els = svg_elements(text);
        eprintln!("long run: {name} {} bytes", text.len());
        assert!(text.len() < 300_000, "{name}: {} bytes", text.len());
        if *name == BEARINGS_SVG {
            let pts = dots(in_group(&els, "series measured f0")[0].attr("d").unwrap());
            // Dots on the same half pixel as the one before are left out.
            assert!(pts.len() > 1000 && pts.len() < 10_800, "{} dots", pts.len());
            let all = a.frequencies[0].measured.t_s.len();
            assert_eq!(all, 10_800, "report.json keeps every bearing");
        }
    }
}

#[test]
fn large_grids_are_merged_in_blocks_keeping_the_minimum() {
    let lags: Vec<i64> = (0..3).collect();
    let etas: Vec<f64> = (0..1001).map(|j| 1.05 - 0.0002 * j as f64).collect();
    let mut s = DeltaSurface::new(&lags, &etas);
    // n = North, exact bearings at eta = 1: the best cell is at column 250.
    for (x, y) in [(300.0, 400.0), (-200.0, 600.0), (500.0, 100.0)] {
        let xi = y / f64::hypot(x, y);
        s.add(1, x, y, xi, if x > 0.0 { 1.0 } else { -1.0 });
    }
    let (bi, bj) = s.best().unwrap();
    assert_eq!((bi, bj), (1, 250));
    let g = SurfaceGrid::from_surface(444.0, &s, 2.0);
    assert_eq!(g.eta_block, 3);
    assert_eq!(g.etas.len(), 334);
    assert_eq!(g.delta_deg.len(), 3);
    let best = g.best.unwrap();
    assert_eq!((best.lag_index, best.eta_index), (1, 83));
    assert!((best.eta - 1.0).abs() < 1e-9);
    // The block holding the best cell shows its Delta; empty rows have no fit.
    let shown = g.delta_deg[1][83].unwrap();
    assert!((shown - best.delta_deg).abs() < 1e-12);
    assert!(g.delta_deg[0].iter().all(Option::is_none));
    assert!((g.etas[0] - 1.0498).abs() < 1e-9, "block centres");
}

#[test]
fn the_colour_scale_goes_logarithmic_over_wide_ranges() {
    let lin = ColourScale::of([1.0, 2.0, 3.0].into_iter()).unwrap();
    assert!(!lin.log);
    assert_eq!(lin.t(2.0), 0.5);
    let log = ColourScale::of([0.1, 10.0, f64::NAN].into_iter()).unwrap();
    assert!(log.log);
    assert!((log.t(1.0) - 0.5).abs() < 1e-12);
    assert_eq!(log.ticks(), vec![0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0]);
    let flat = ColourScale::of([0.3].into_iter()).unwrap();
    assert_eq!(flat.t(0.3), 0.5);
    assert!(ColourScale::of(std::iter::empty()).is_none());
}

#[test]
fn report_json_carries_the_estimate_and_the_series() {
    let mut data = noiseless(&[444.0, 666.0], 2, "sim");
    data.estimate.ci95_deg = Some([37.5, 42.25]);
    let a = analyse(&data);
    let v: serde_json::Value = serde_json::from_str(&report_json(&data, &a)).unwrap();
    assert_eq!(v["format"], "sonorient-report");
    assert_eq!(v["estimate"], serde_json::to_value(&data.estimate).unwrap());
    assert_eq!(v["estimate"]["ci95_deg"], serde_json::json!([37.5, 42.25]));
    assert_eq!(v["files"]["surface"], "surface.svg");
    assert_eq!(v["track"]["x_m"].as_array().unwrap().len(), 80);
    let f = &v["frequencies"][1];
    assert_eq!(f["frequency_hz"], 666.0);
    assert_eq!(f["measured"]["xi"].as_array().unwrap().len(), 80);
    assert!(f["residual_rms_xi"].as_f64().unwrap() < 1e-6);
    assert_eq!(f["model"]["from"], "frequency");
    assert_eq!(v["surfaces"][0]["etas"].as_array().unwrap().len(), 201);
    assert_eq!(v["surfaces"][0]["delta_deg"].as_array().unwrap().len(), 7);
    assert_eq!(v["start_utc"], "2027-01-15T08:00:00Z");
}

#[test]
fn write_report_names_the_path_it_cannot_use() {
    let data = noiseless(&[444.0], 0, "sim");
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("new/report");
    let written = write_report(&dir, &data).unwrap();
    assert_eq!(written.len(), 5);
    for p in &written {
        assert!(p.exists(), "{}", p.display());
    }
    // A directory under a file.
    let file = tmp.path().join("plain");
    std::fs::write(&file, "x").unwrap();
    let under = file.join("report");
    let e = write_report(&under, &data).unwrap_err();
    assert!(matches!(e, ReportError::CreateDir { .. }));
    assert!(e.to_string().contains(&under.display().to_string()), "{e}");
    // A file that cannot be written (a directory in its place).
    let blocked = tmp.path().join("blocked");
    std::fs::create_dir_all(blocked.join(REPORT_JSON)).unwrap();
    let e = write_report(&blocked, &data).unwrap_err();
    assert!(matches!(e, ReportError::Write { .. }));
    assert!(e.to_string().contains("report.json"), "{e}");
}
