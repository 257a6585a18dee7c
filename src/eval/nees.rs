//! Consistency against truth: the normalized estimation error squared (NEES) of the newest window
//! node's position, attitude and yaw (`covariance.txt` of `output_covariance`), averaged over
//! Monte-Carlo runs and compared with its chi-square band (Bar-Shalom, Li, Kirubarajan, ch. 5.4: with
//! N runs, N times the averaged NEES of a d-dof error is chi-square with N d dof when the claimed
//! covariance is the real one).
use crate::geometry::{log_so3, Mat3, Vec3};
use crate::io::covariance::Row;
use crate::io::tum::Pose;
use serde::Serialize;
use std::fmt::Write;

/// Rows are compared with the truth pose nearest in time, within this (s).
const MAX_DIFF_S: f64 = 0.01;

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NeesError {
    #[error(
        "run {run}: only {matched} of its {rows} covariance rows match a truth pose within {MAX_DIFF_S} s; are both on the same clock?"
    )]
    TooFewMatches { run: usize, matched: usize, rows: usize },
    #[error("no time bin holds a row of every run (the runs do not overlap in time)")]
    NoCommonBins,
}

/// The three errors of one row, each divided by its claimed covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowNees {
    pub t: f64,
    pub position: f64,
    pub attitude: f64,
    pub yaw: f64,
}

/// One quantity over the runs: the averaged NEES per bin and the share of bins inside the band.
#[derive(Clone, Debug, Serialize)]
pub struct Quantity {
    pub dof: usize,
    /// The 95 % band of the averaged NEES for this many runs.
    pub band: (f64, f64),
    pub mean: f64,
    pub median: f64,
    /// Shares of the bins below, inside and above the band.
    pub below: f64,
    pub inside: f64,
    pub above: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub runs: usize,
    pub bins: usize,
    pub bin_s: f64,
    pub position: Quantity,
    pub attitude: Quantity,
    pub yaw: Quantity,
    /// (t from the truth's start, averaged position, attitude, yaw NEES) per bin, for the plot.
    #[serde(skip)]
    pub series: Vec<(f64, f64, f64, f64)>,
}

/// `e^T P^-1 e`, or None for a covariance that does not invert.
fn normalized(e: &Vec3, p: &Mat3) -> Option<f64> {
    let x = p.cholesky()?.solve(e);
    let v = e.dot(&x);
    v.is_finite().then_some(v)
}

/// Each row of one run against the truth. The attitude error is the world-frame rotation vector
/// `Log(R_true R_est^T)` (the convention of `covariance.txt`); its down component is the yaw error.
pub fn run_nees(truth: &[Pose], rows: &[Row], run: usize) -> Result<Vec<RowNees>, NeesError> {
    let mut out = Vec::new();
    for r in rows {
        let k = truth.partition_point(|p| p.0 < r.t);
        let nearest = [k.wrapping_sub(1), k]
            .into_iter()
            .filter(|&j| j < truth.len())
            .min_by(|&a, &b| (truth[a].0 - r.t).abs().total_cmp(&(truth[b].0 - r.t).abs()));
        let Some(j) = nearest.filter(|&j| (truth[j].0 - r.t).abs() <= MAX_DIFF_S) else { continue };
        let (_, p_true, q_true) = truth[j];
        let e_att = log_so3(&(q_true * r.q_wb.inverse()));
        let (Some(position), Some(attitude)) = (normalized(&(p_true - r.p_wb), &r.cov_p_w), normalized(&e_att, &r.cov_att_w)) else {
            continue;
        };
        let var_yaw = r.cov_att_w[(2, 2)];
        if !(var_yaw > 0.0) {
            continue;
        }
        out.push(RowNees { t: r.t - truth[0].0, position, attitude, yaw: e_att.z * e_att.z / var_yaw });
    }
    // Half the rows at least: a run whose clock is not the truth's is an error, not a short figure.
    if out.len() * 2 < rows.len() || out.is_empty() {
        return Err(NeesError::TooFewMatches { run, matched: out.len(), rows: rows.len() });
    }
    Ok(out)
}

/// The chi-square quantile by Wilson and Hilferty's cube-root normal approximation (within 1 % of
/// the exact quantile from 10 dof on, the smallest band here: 10 runs of a 1-dof error).
pub fn chi2_quantile(p: f64, dof: f64) -> f64 {
    let z = normal_quantile(p);
    let a = 2.0 / (9.0 * dof);
    dof * (1.0 - a + z * a.sqrt()).powi(3).max(0.0)
}

/// The standard normal quantile (Acklam's rational approximation, relative error below 1.2e-9).
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e+01,
        2.209460984245205e+02,
        -2.759285104469687e+02,
        1.38357751867269e+02,
        -3.066479806614716e+01,
        2.506628277459239e+00,
    ];
    const B: [f64; 5] =
        [-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02, 6.680131188771972e+01, -1.328068155288572e+01];
    const C: [f64; 6] = [
        -7.784894002430293e-03,
        -3.223964580411365e-01,
        -2.400758277161838e+00,
        -2.549732539343734e+00,
        4.374664141464968e+00,
        2.938163982698783e+00,
    ];
    const D: [f64; 4] = [7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00, 3.754408661907416e+00];
    let p = p.clamp(1e-12, 1.0 - 1e-12);
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5]) / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

fn quantity(values: &[f64], dof: usize, runs: usize) -> Quantity {
    let n = (dof * runs) as f64;
    let band = (chi2_quantile(0.025, n) / runs as f64, chi2_quantile(0.975, n) / runs as f64);
    let count = values.len().max(1) as f64;
    let share = |f: &dyn Fn(f64) -> bool| values.iter().filter(|v| f(**v)).count() as f64 / count;
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    Quantity {
        dof,
        band,
        mean: values.iter().sum::<f64>() / count,
        median: sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN),
        below: share(&|v| v < band.0),
        inside: share(&|v| v >= band.0 && v <= band.1),
        above: share(&|v| v > band.1),
    }
}

/// Averages the runs' NEES in time bins of `bin_s` (each run's last row in a bin; only the bins
/// every run has a row in, so that each average is over all N runs as the band assumes).
pub fn average(runs: &[Vec<RowNees>], bin_s: f64) -> Result<Report, NeesError> {
    let bin_of = |t: f64| (t / bin_s).floor() as i64;
    let mut per_run: Vec<std::collections::BTreeMap<i64, RowNees>> = Vec::new();
    for r in runs {
        let mut m = std::collections::BTreeMap::new();
        for x in r {
            m.insert(bin_of(x.t), *x);
        }
        per_run.push(m);
    }
    let Some(first) = per_run.first() else { return Err(NeesError::NoCommonBins) };
    let n = runs.len() as f64;
    let mut series = Vec::new();
    for b in first.keys() {
        let rows: Vec<&RowNees> = per_run.iter().filter_map(|m| m.get(b)).collect();
        if rows.len() == runs.len() {
            let mean = |f: &dyn Fn(&RowNees) -> f64| rows.iter().map(|r| f(r)).sum::<f64>() / n;
            series.push(((*b as f64 + 0.5) * bin_s, mean(&|r| r.position), mean(&|r| r.attitude), mean(&|r| r.yaw)));
        }
    }
    if series.is_empty() {
        return Err(NeesError::NoCommonBins);
    }
    let col = |k: usize| series.iter().map(|s| [s.1, s.2, s.3][k]).collect::<Vec<f64>>();
    Ok(Report {
        runs: runs.len(),
        bins: series.len(),
        bin_s,
        position: quantity(&col(0), 3, runs.len()),
        attitude: quantity(&col(1), 3, runs.len()),
        yaw: quantity(&col(2), 1, runs.len()),
        series,
    })
}

/// The averaged NEES over time on a log scale, each quantity with its 95 % band.
pub fn svg(report: &Report, title: &str) -> String {
    let (w, h, pad) = (900.0, 300.0, 40.0);
    let panels = [("position", 1, &report.position, "#36c"), ("attitude", 2, &report.attitude, "#393"), ("yaw", 3, &report.yaw, "#d33")];
    let all = report.series.iter().flat_map(|s| [s.1, s.2, s.3]).chain(panels.iter().flat_map(|p| [p.2.band.0, p.2.band.1]));
    let (lo, hi) = all.filter(|v| *v > 0.0).fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    let (l0, l1) = (lo.max(1e-6).log10().floor(), hi.max(1e-6).log10().ceil().max(lo.max(1e-6).log10().floor() + 1.0));
    let t0 = report.series.first().map(|s| s.0).unwrap_or(0.0);
    let t1 = report.series.last().map(|s| s.0).unwrap_or(1.0).max(t0 + 1e-9);
    let pw = (w - 4.0 * pad) / 3.0;
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"{pad}\" y=\"16\">{title}: averaged NEES over {} runs (log scale 1e{l0} to 1e{l1}), 95 % chi-square band dashed</text>\n", report.runs);
    for (i, (name, k, q, color)) in panels.iter().enumerate() {
        let x0 = pad + i as f64 * (pw + pad);
        let map =
            |t: f64, v: f64| (x0 + (t - t0) / (t1 - t0) * pw, h - pad - (v.max(1e-6).log10() - l0) / (l1 - l0) * (h - 2.0 * pad - 10.0));
        let mut pts = String::new();
        for r in &report.series {
            let v = [r.1, r.2, r.3][k - 1];
            let (x, y) = map(r.0, v);
            let _ = write!(pts, "{x:.1},{y:.1} ");
        }
        let _ = writeln!(s, "<polyline fill=\"none\" stroke=\"{color}\" stroke-width=\"1.2\" points=\"{pts}\"/>");
        for b in [q.band.0, q.band.1] {
            let (xa, y) = map(t0, b);
            let (xb, _) = map(t1, b);
            let _ =
                writeln!(s, "<line x1=\"{xa:.1}\" y1=\"{y:.1}\" x2=\"{xb:.1}\" y2=\"{y:.1}\" stroke=\"#555\" stroke-dasharray=\"4 3\"/>");
        }
        let _ = writeln!(
            s,
            "<text x=\"{x0:.1}\" y=\"{:.1}\">{name} ({} dof): {:.0} % inside, {:.0} % above; {t0:.0}-{t1:.0} s</text>",
            h - 12.0,
            q.dof,
            q.inside * 100.0,
            q.above * 100.0
        );
    }
    s + "</svg>\n"
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{exp_so3, Quat};

    #[test]
    fn chi_square_quantiles_match_the_tables() {
        // Exact values (scipy.stats.chi2.ppf): dof 10: 3.247, 20.483; dof 30: 16.791, 46.979.
        for (p, dof, exact) in [(0.025, 10.0, 3.247), (0.975, 10.0, 20.483), (0.025, 30.0, 16.791), (0.975, 30.0, 46.979)] {
            let got = chi2_quantile(p, dof);
            assert!((got - exact).abs() / exact < 0.01, "{p} {dof}: {got} vs {exact}");
        }
        assert!((normal_quantile(0.975) - 1.959964).abs() < 1e-6);
    }

    /// Errors drawn from the claimed covariance give an averaged NEES near its dof and inside the
    /// band nearly always; the same errors against a covariance 10x too small are above it.
    #[test]
    fn errors_drawn_from_the_claim_are_consistent_and_an_overconfident_claim_is_not() {
        let mut rng = crate::sim::noise::Noise::new(7);
        let sigma = Vec3::new(0.2, 0.1, 0.05);
        let cov = Mat3::from_diagonal(&sigma.component_mul(&sigma));
        let truth: Vec<Pose> = (0..2000).map(|i| (i as f64 * 0.05, Vec3::zeros(), Quat::identity())).collect();
        let mut runs = Vec::new();
        let mut small = Vec::new();
        for run in 0..10 {
            let rows: Vec<Row> = (0..400)
                .map(|i| {
                    let ep = Vec3::new(rng.gauss(), rng.gauss(), rng.gauss()).component_mul(&sigma);
                    let ea = Vec3::new(rng.gauss(), rng.gauss(), rng.gauss()).component_mul(&sigma) * 0.1;
                    // The estimate is the truth less the error: R_true = Exp(e) R_est.
                    Row {
                        t: i as f64 * 0.25,
                        p_wb: -ep,
                        q_wb: exp_so3(&-ea),
                        v_wb: Vec3::zeros(),
                        cov_p_w: cov,
                        cov_v_w: None,
                        cov_att_w: cov * 0.01,
                    }
                })
                .collect();
            runs.push(run_nees(&truth, &rows, run).unwrap());
            let tight: Vec<Row> =
                rows.iter().map(|r| Row { cov_p_w: r.cov_p_w * 0.1, cov_att_w: r.cov_att_w * 0.1, ..r.clone() }).collect();
            small.push(run_nees(&truth, &tight, run).unwrap());
        }
        let rep = average(&runs, 1.0).unwrap();
        assert_eq!(rep.bins, 100);
        for q in [&rep.position, &rep.attitude, &rep.yaw] {
            assert!((q.mean - q.dof as f64).abs() < 0.15 * q.dof as f64, "{q:?}");
            assert!(q.inside >= 0.9, "{q:?}");
        }
        let bad = average(&small, 1.0).unwrap();
        for q in [&bad.position, &bad.attitude, &bad.yaw] {
            assert!(q.above >= 0.95, "{q:?}");
        }
        assert!(svg(&rep, "test").contains("polyline"));
    }

    #[test]
    fn a_run_on_another_clock_is_an_error() {
        let truth: Vec<Pose> = (0..100).map(|i| (i as f64, Vec3::zeros(), Quat::identity())).collect();
        let cov = Mat3::identity();
        let rows: Vec<Row> = (0..10)
            .map(|i| Row {
                t: 1000.5 + i as f64,
                p_wb: Vec3::zeros(),
                q_wb: Quat::identity(),
                v_wb: Vec3::zeros(),
                cov_p_w: cov,
                cov_v_w: None,
                cov_att_w: cov,
            })
            .collect();
        assert!(matches!(run_nees(&truth, &rows, 0), Err(NeesError::TooFewMatches { matched: 0, .. })));
    }
}
