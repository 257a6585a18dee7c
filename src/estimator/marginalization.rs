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

fn pseudo_inverse_sym(h: &DMatrix<f64>) -> DMatrix<f64> {
    let d = jacobi_scale(h);
    let scaled = DMatrix::from_diagonal(&d) * h * DMatrix::from_diagonal(&d);
    let eig = SymmetricEigen::new(0.5 * (&scaled + scaled.transpose()));
    let max = eig.eigenvalues.amax().max(1e-300);
    let inv = eig.eigenvalues.map(|l| if l > max * EIG_REL_EPS { 1.0 / l } else { 0.0 });
    let dm = DMatrix::from_diagonal(&d);
    &dm * (&eig.eigenvectors * DMatrix::from_diagonal(&inv) * eig.eigenvectors.transpose()) * &dm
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

/// Eliminates `marg`; None when nothing is left to constrain.
pub fn marginalize(factors: &[LinearizedFactor], marg: &[Key], value: impl Fn(Key) -> Vec<f64>) -> Option<Marginal> {
    let marg_set: BTreeSet<Key> = marg.iter().copied().collect();
    let all: BTreeSet<Key> = factors.iter().flat_map(|f| f.keys.iter().copied()).collect();
    let kept: Vec<Key> = all.iter().copied().filter(|k| !marg_set.contains(k)).collect();
    let marg_present: Vec<Key> = all.iter().copied().filter(|k| marg_set.contains(k)).collect();
    if kept.is_empty() {
        return None;
    }
    let order: Vec<Key> = marg_present.iter().chain(kept.iter()).copied().collect();
    let mut offset = std::collections::BTreeMap::new();
    let mut n = 0;
    for k in &order {
        offset.insert(*k, n);
        n += k.kind().tangent();
    }
    let m: usize = marg_present.iter().map(|k| k.kind().tangent()).sum();
    let mut h = DMatrix::<f64>::zeros(n, n);
    let mut b = DVector::<f64>::zeros(n);
    for f in factors {
        for (i, ki) in f.keys.iter().enumerate() {
            let (oi, ti) = (offset[ki], ki.kind().tangent());
            let ji = &f.lin.jacobians[i];
            let g = ji.transpose() * &f.lin.residuals;
            let mut bv = b.rows_mut(oi, ti);
            bv += g;
            for (j, kj) in f.keys.iter().enumerate() {
                let (oj, tj) = (offset[kj], kj.kind().tangent());
                let mut hv = h.view_mut((oi, oj), (ti, tj));
                hv += ji.transpose() * &f.lin.jacobians[j];
            }
        }
    }
    let r = n - m;
    let hmm = h.view((0, 0), (m, m)).into_owned();
    let hmr = h.view((0, m), (m, r)).into_owned();
    let hrr = h.view((m, m), (r, r)).into_owned();
    let bm = b.rows(0, m).into_owned();
    let br = b.rows(m, r).into_owned();
    let hmm_inv = pseudo_inverse_sym(&(0.5 * (&hmm + hmm.transpose())));
    let hs = &hrr - hmr.transpose() * &hmm_inv * &hmr;
    let bs = &br - hmr.transpose() * &hmm_inv * &bm;
    // H* = D^-1 S D^-1 with S scaled to a unit diagonal; S = V L V^T gives J = L^1/2 V^T D^-1 and
    // r0 = L^-1/2 V^T D b*, so that J^T J = H* and J^T r0 = b*.
    let d = jacobi_scale(&hs);
    let dm = DMatrix::from_diagonal(&d);
    let scaled = &dm * &hs * &dm;
    let eig = SymmetricEigen::new(0.5 * (&scaled + scaled.transpose()));
    let max = eig.eigenvalues.amax();
    if !(max > 0.0) || !max.is_finite() {
        return None;
    }
    let keep: Vec<usize> = (0..r).filter(|&i| eig.eigenvalues[i] > max * EIG_REL_EPS).collect();
    let d_inv = DMatrix::from_diagonal(&d.map(|x| 1.0 / x));
    let bs_scaled = &dm * &bs;
    let mut j = DMatrix::<f64>::zeros(keep.len(), r);
    let mut r0 = DVector::<f64>::zeros(keep.len());
    for (row, &i) in keep.iter().enumerate() {
        let l = eig.eigenvalues[i];
        let v = eig.eigenvectors.column(i);
        j.row_mut(row).copy_from(&(v.transpose() * &d_inv * l.sqrt()));
        r0[row] = v.dot(&bs_scaled) / l.sqrt();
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
