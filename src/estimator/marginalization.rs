//! Marginalization by the Schur complement (eq. 3's prior): the factors touching the marginalized
//! blocks are linearised, the blocks are eliminated from `H dx = -b`, and what is left is written as a
//! `LinearPrior` on the blocks they shared with the rest of the window.
use super::factors::LinearPrior;
use super::state::Key;
use crate::solver::Linearization;
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use std::collections::BTreeSet;

/// A factor linearised at the current estimate (whitened, robust weight applied).
pub struct LinearizedFactor {
    pub keys: Vec<Key>,
    pub lin: Linearization,
}

/// Eigenvalues below this fraction of the largest are treated as zero (unobservable directions).
/// Taken after Jacobi scaling: the raw Hessian spans over 12 orders of magnitude (bias random walks
/// against a weakly observed yaw), and a relative threshold on it would throw the yaw information away.
const EIG_REL_EPS: f64 = 1e-10;

/// `D^-1/2` of a symmetric positive semi-definite matrix's diagonal (1 where the diagonal is zero).
pub(super) fn jacobi_scale(h: &DMatrix<f64>) -> DVector<f64> {
    h.diagonal().map(|d| if d > 0.0 { 1.0 / d.sqrt() } else { 1.0 })
}

/// The inverse of an information matrix, Jacobi-scaled; None when a direction of it is unobserved
/// (an eigenvalue below `EIG_REL_EPS` of the largest after scaling, the marginalization's own
/// cut): a Cholesky factorization of such a matrix can succeed on rounding and return garbage.
pub(super) fn covariance(h: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let d = jacobi_scale(h);
    let dm = DMatrix::from_diagonal(&d);
    let scaled = &dm * h * &dm;
    let eig = SymmetricEigen::new(0.5 * (&scaled + scaled.transpose()));
    let max = eig.eigenvalues.amax();
    if !(max > 0.0 && max.is_finite()) || eig.eigenvalues.iter().any(|&l| !(l > max * EIG_REL_EPS)) {
        return None;
    }
    let inv = eig.eigenvalues.map(|l| 1.0 / l);
    Some(&dm * (&eig.eigenvectors * DMatrix::from_diagonal(&inv) * eig.eigenvectors.transpose()) * &dm)
}

/// The prior left by a marginalization, on the remaining keys (sorted).
pub struct Marginal {
    pub prior: LinearPrior,
    pub keys: Vec<Key>,
}

/// A column whose part left in the unused rows is below this fraction of its norm is not
/// eliminated: the direction is unobserved (the square root of `EIG_REL_EPS`, the same cut on the
/// Jacobi-scaled information). The norm is the whole column's for a marginalized block, and what
/// the marginalized blocks left of it for a kept one.
const COL_REL_EPS: f64 = 1e-5;

/// The whitened rows of the factors, stacked densely with the residual as the last column.
struct Rows {
    rows: Vec<Vec<f64>>,
    used: Vec<bool>,
}

impl Rows {
    /// Householder-eliminates column `c` from the unused rows: one of them (returned) takes the
    /// column's whole norm and leaves the pool, the others get zero in it. Only the rows with an
    /// entry in the column are touched (a reflection on them alone is orthogonal too), so a
    /// landmark's elimination costs its own few rows. None (nothing done) when the column's part in
    /// the pool is below `tol`.
    fn eliminate(&mut self, c: usize, tol: f64) -> Option<usize> {
        let s: Vec<usize> = (0..self.rows.len()).filter(|&i| !self.used[i] && self.rows[i][c] != 0.0).collect();
        let norm = s.iter().map(|&i| self.rows[i][c].powi(2)).sum::<f64>().sqrt();
        if s.is_empty() || !(norm > tol) {
            return None;
        }
        // The pivot: the row with the largest entry, so the reflection vector is well scaled.
        let p = *s.iter().max_by(|&&a, &&b| self.rows[a][c].abs().total_cmp(&self.rows[b][c].abs()))?;
        let alpha = -self.rows[p][c].signum() * norm;
        let v: Vec<f64> = s.iter().map(|&i| if i == p { self.rows[i][c] - alpha } else { self.rows[i][c] }).collect();
        let beta = v.iter().map(|x| x * x).sum::<f64>();
        let width = self.rows[p].len();
        for k in c + 1..width {
            let dot: f64 = s.iter().zip(&v).map(|(&i, vi)| vi * self.rows[i][k]).sum();
            if dot != 0.0 {
                let f = 2.0 * dot / beta;
                for (&i, vi) in s.iter().zip(&v) {
                    self.rows[i][k] -= f * vi;
                }
            }
        }
        for &i in &s {
            self.rows[i][c] = 0.0;
        }
        self.rows[p][c] = alpha;
        self.used[p] = true;
        Some(p)
    }
}

/// Eliminates `marg`; None when nothing is left to constrain.
///
/// In square-root form (Householder QR of the stacked whitened Jacobians, marginalized columns
/// first), never forming `J^T J`: the Schur complement of the information squares its condition
/// number, and an IMU factor over 1.4 ms (a frame's node just after a fix's: `urban`, every fix)
/// carries 1e14 times the information of a float fix, so `H_rr - H_rm H_mm^-1 H_mr` cancelled the
/// prior's weak directions to rounding. One such marginalization moved the window's solution 0.91 m
/// (`urban` seed 1 at 195.5 s: the same window solved before and after it).
pub fn marginalize(factors: &[LinearizedFactor], marg: &[Key], value: impl Fn(Key) -> Vec<f64>) -> Option<Marginal> {
    let marg_set: BTreeSet<Key> = marg.iter().copied().collect();
    let all: BTreeSet<Key> = factors.iter().flat_map(|f| f.keys.iter().copied()).collect();
    let kept: Vec<Key> = all.iter().copied().filter(|k| !marg_set.contains(k)).collect();
    if kept.is_empty() {
        return None;
    }
    // The marginalized blocks in the fewest rows go first (the landmarks), so that their
    // reflections stay within their own rows and fill nothing in.
    let mut rows_of: std::collections::BTreeMap<Key, usize> = std::collections::BTreeMap::new();
    for f in factors {
        for k in &f.keys {
            *rows_of.entry(*k).or_default() += f.lin.residuals.len();
        }
    }
    let mut marg_present: Vec<Key> = all.iter().copied().filter(|k| marg_set.contains(k)).collect();
    marg_present.sort_by_key(|k| rows_of[k]);
    let order: Vec<Key> = marg_present.iter().chain(kept.iter()).copied().collect();
    let mut offset = std::collections::BTreeMap::new();
    let mut n = 0;
    for k in &order {
        offset.insert(*k, n);
        n += k.kind().tangent();
    }
    let m: usize = marg_present.iter().map(|k| k.kind().tangent()).sum();
    let mut rows = Vec::new();
    for f in factors {
        for i in 0..f.lin.residuals.len() {
            let mut row = vec![0.0; n + 1];
            for (kj, key) in f.keys.iter().enumerate() {
                let (o, t) = (offset[key], key.kind().tangent());
                for c in 0..t {
                    row[o + c] += f.lin.jacobians[kj][(i, c)];
                }
            }
            row[n] = f.lin.residuals[i];
            rows.push(row);
        }
    }
    let col_norm: Vec<f64> = (0..m).map(|c| rows.iter().map(|r| r[c] * r[c]).sum::<f64>().sqrt()).collect();
    let mut a = Rows { used: vec![false; rows.len()], rows };
    for (c, norm) in col_norm.iter().enumerate() {
        a.eliminate(c, COL_REL_EPS * norm);
    }
    // The rows left hold the marginal; their QR over the kept columns gives it as square as its
    // rank (J^T J = H*, J^T r0 = b*, as the Schur complement has it). A kept column's cut is
    // against what is left of it: its whole norm may be the 1.4 ms link's, gone with the node.
    let pool: Vec<&Vec<f64>> = a.rows.iter().zip(&a.used).filter(|(_, &u)| !u).map(|(r, _)| r).collect();
    let left_norm: Vec<f64> = (m..n).map(|c| pool.iter().map(|r| r[c] * r[c]).sum::<f64>().sqrt()).collect();
    let prior_rows: Vec<usize> = (m..n).filter_map(|c| a.eliminate(c, COL_REL_EPS * left_norm[c - m])).collect();
    if prior_rows.is_empty() {
        return None;
    }
    let r = n - m;
    let j = DMatrix::from_fn(prior_rows.len(), r, |i, c| a.rows[prior_rows[i]][m + c]);
    let r0 = DVector::from_iterator(prior_rows.len(), prior_rows.iter().map(|&i| a.rows[i][n]));
    // A factor that linearized to NaN or Inf would carry into every later solve: no prior instead
    // (what the eigen-decomposition of a non-finite Schur complement gave before).
    if !(j.iter().all(|x| x.is_finite()) && r0.iter().all(|x| x.is_finite())) {
        log::warn!("marginalization: a factor linearized to a non-finite value; the prior is dropped");
        return None;
    }
    let kinds = kept.iter().map(|k| k.kind()).collect();
    let x0 = kept.iter().map(|k| value(*k)).collect();
    Some(Marginal { prior: LinearPrior::new(kinds, x0, r0, j), keys: kept })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::factor::{BlockKind, Factor};

    /// Marginalizing x0 out of a linear Gaussian chain gives the same information on x1 as the
    /// full problem does.
    #[test]
    fn schur_complement_of_a_linear_chain() {
        // Factors on 9-vectors: prior on a (std 2), a - b = 1 (std 0.5), b measured 3 (std 1).
        let a = Key::SpeedBias(0);
        let bk = Key::SpeedBias(1);
        let xa = vec![0.0; 9];
        let xb = vec![0.0; 9];
        let prior_a = LinearPrior::diagonal(BlockKind::Vector(9), &[1.0; 9], &[2.0; 9]);
        let lin_prior = crate::solver::linearize(&prior_a, &[&xa]).unwrap();
        // a - b - 1 over 0.5
        let jd_a = DMatrix::identity(9, 9) * 2.0;
        let jd_b = DMatrix::identity(9, 9) * -2.0;
        let rd = DVector::from_element(9, -2.0);
        let facs = vec![
            LinearizedFactor { keys: vec![a], lin: lin_prior },
            LinearizedFactor { keys: vec![a, bk], lin: Linearization { residuals: rd, jacobians: vec![jd_a, jd_b] } },
        ];
        let m = marginalize(&facs, &[a], |k| if k == a { xa.clone() } else { xb.clone() }).unwrap();
        let (prior, kept) = (m.prior, m.keys);
        assert_eq!(kept, vec![bk]);
        // Information on b: 1 / (4 + 0.25) per axis; mean of b: 1 - 1 = 0.
        let h = prior.j.transpose() * &prior.j;
        assert!((h[(0, 0)] - 1.0 / 4.25).abs() < 1e-9);
        let mut r = vec![0.0; prior.num_residuals()];
        prior.evaluate(&[&xb], &mut r, &mut [None]);
        // At b = 0 (the mean) the prior's gradient vanishes.
        let g = prior.j.transpose() * DVector::from_vec(r);
        assert!(g.amax() < 1e-9, "{g}");
    }

    /// A node tied to its neighbour 1e16 times more strongly than anything else measures it (an
    /// IMU factor over a millisecond): marginalized, its own weak measurement reaches the
    /// neighbour whole. The Schur complement of the information (`1e16 - 1e32 / (1e16 + 1)`)
    /// rounds it to nothing; the square-root elimination keeps it.
    #[test]
    fn a_weak_measurement_survives_a_stiff_link_to_the_kept_block() {
        let (a, b) = (Key::SpeedBias(0), Key::SpeedBias(1));
        let (xa, xb) = (vec![0.0; 9], vec![0.0; 9]);
        // a measured at 1 with std 1; a - b = 0 with std 1e-8.
        let weak = Linearization { residuals: DVector::from_element(9, -1.0), jacobians: vec![DMatrix::identity(9, 9)] };
        let tie =
            Linearization { residuals: DVector::zeros(9), jacobians: vec![DMatrix::identity(9, 9) * 1e8, DMatrix::identity(9, 9) * -1e8] };
        let facs = vec![LinearizedFactor { keys: vec![a], lin: weak }, LinearizedFactor { keys: vec![a, b], lin: tie }];
        let m = marginalize(&facs, &[a], |k| if k == a { xa.clone() } else { xb.clone() }).unwrap();
        let h = m.prior.j.transpose() * &m.prior.j;
        let g = m.prior.j.transpose() * &m.prior.r0;
        for i in 0..9 {
            // Information 1 / (1 + 1e-16) on b, and its mean at 1: gradient -1 at b = 0.
            assert!((h[(i, i)] - 1.0).abs() < 1e-9, "information {}", h[(i, i)]);
            assert!((g[i] + 1.0).abs() < 1e-9, "gradient {}", g[i]);
        }
    }

    /// A non-finite factor leaves no prior rather than a NaN one.
    #[test]
    fn a_non_finite_factor_gives_no_prior() {
        let (a, b) = (Key::SpeedBias(0), Key::SpeedBias(1));
        let mut r = DVector::from_element(9, -1.0);
        r[4] = f64::NAN;
        let tie = Linearization { residuals: r, jacobians: vec![DMatrix::identity(9, 9), DMatrix::identity(9, 9) * -1.0] };
        let facs = vec![LinearizedFactor { keys: vec![a, b], lin: tie }];
        assert!(marginalize(&facs, &[a], |_| vec![0.0; 9]).is_none());
    }

    /// A block's covariance with a second block that has a direction nothing observes: inverted
    /// whole the information is singular (`covariance` says so rather than return what a
    /// factorization makes of rounding); the second block marginalized first, the first block's
    /// covariance is the one its own factors give.
    #[test]
    fn a_node_beside_an_unobserved_calibration_direction_has_its_own_covariance() {
        let (node, calib) = (Key::SpeedBias(0), Key::Extrinsic);
        // The node measured directly (std 0.5 per axis) and tied to the calibration's first three
        // axes (std 0.1); the calibration's other three axes appear in no factor but with zero
        // Jacobians (their rows were cut by an earlier marginalization).
        let mut jn = DMatrix::zeros(12, 9);
        let mut jc = DMatrix::zeros(12, 6);
        for i in 0..9 {
            jn[(i, i)] = 2.0;
        }
        for i in 0..3 {
            jn[(9 + i, i)] = 10.0;
            jc[(9 + i, i)] = -10.0;
        }
        let lin = Linearization { residuals: DVector::zeros(12), jacobians: vec![jn, jc] };
        let facs = vec![LinearizedFactor { keys: vec![node, calib], lin }];
        let whole = facs[0].lin.jacobians.iter().fold(DMatrix::zeros(12, 0), |acc: DMatrix<f64>, j| {
            let mut m = DMatrix::zeros(12, acc.ncols() + j.ncols());
            m.columns_mut(0, acc.ncols()).copy_from(&acc);
            m.columns_mut(acc.ncols(), j.ncols()).copy_from(j);
            m
        });
        assert!(covariance(&(whole.transpose() * &whole)).is_none(), "singular: no covariance");
        let m = marginalize(&facs, &[calib], |k| vec![0.0; if k == node { 9 } else { 7 }]).unwrap();
        let cov = covariance(&(m.prior.j.transpose() * &m.prior.j)).unwrap();
        // The calibration free on its observed axes too: the tie carries nothing; 0.25 per axis.
        assert!((0..9).all(|i| (cov[(i, i)] - 0.25).abs() < 1e-9), "{cov}");
    }
}
