//! A self-contained SVG of an evaluation: the top view (x-y) of truth and aligned estimate, and the
//! position error over time.
use std::fmt::Write;

fn polyline(points: &[(f64, f64)], map: &dyn Fn(f64, f64) -> (f64, f64), color: &str) -> String {
    let mut s = String::new();
    for (x, y) in points {
        let (px, py) = map(*x, *y);
        let _ = write!(s, "{px:.1},{py:.1} ");
    }
    format!("<polyline fill=\"none\" stroke=\"{color}\" stroke-width=\"1.2\" points=\"{s}\"/>\n")
}

fn bounds(points: &[(f64, f64)]) -> (f64, f64, f64, f64) {
    let mut b = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in points {
        b = (b.0.min(*x), b.1.max(*x), b.2.min(*y), b.3.max(*y));
    }
    b
}

/// `truth` and `estimate` are x-y points of matched poses; `errors` are (t, error m).
pub fn svg(title: &str, truth: &[(f64, f64)], estimate: &[(f64, f64)], errors: &[(f64, f64)]) -> String {
    let (w, h, pad) = (900.0, 420.0, 40.0);
    let all: Vec<(f64, f64)> = truth.iter().chain(estimate).copied().collect();
    let (x0, x1, y0, y1) = bounds(&all);
    let span = (x1 - x0).max(y1 - y0).max(1e-6);
    let side = h - 2.0 * pad;
    let top = move |x: f64, y: f64| (pad + (x - x0) / span * side, h - pad - (y - y0) / span * side);
    let (t0, t1, _, e1) = bounds(errors);
    let ex = w / 2.0;
    let err = move |t: f64, e: f64| (ex + pad + (t - t0) / (t1 - t0).max(1e-9) * (w / 2.0 - 2.0 * pad), h - pad - e / e1.max(1e-9) * side);
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"{pad}\" y=\"20\">{title}</text>\n");
    s += &polyline(truth, &top, "#222");
    s += &polyline(estimate, &top, "#d33");
    s += &polyline(errors, &err, "#36c");
    let _ = write!(
        s,
        "<text x=\"{pad}\" y=\"{}\">top view, {span:.1} m across (black truth, red estimate)</text>\n<text x=\"{}\" y=\"{}\">position error, max {e1:.3} m, {:.0} s</text>\n</svg>\n",
        h - 10.0,
        ex + pad,
        h - 10.0,
        t1 - t0
    );
    s
}
