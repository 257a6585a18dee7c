//! What a factor is to the solver: residuals and their Jacobians with respect to each parameter block's
//! tangent space, row-major. One trait serves Ceres (through `RustCost`), the marginalization and the
//! Jacobian tests.
use super::manifold::pose_plus;
use nalgebra::{DMatrix, DVector};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlockKind {
    /// `[p, q]`, ambient 7, tangent 6.
    Pose,
    /// Euclidean of the given size.
    Vector(usize),
}

impl BlockKind {
    pub fn ambient(&self) -> usize {
        match self {
            BlockKind::Pose => 7,
            BlockKind::Vector(n) => *n,
        }
    }
    pub fn tangent(&self) -> usize {
        match self {
            BlockKind::Pose => 6,
            BlockKind::Vector(n) => *n,
        }
    }
    /// `x [+] delta`.
    pub fn plus(&self, x: &[f64], delta: &[f64]) -> Vec<f64> {
        match self {
            BlockKind::Pose => {
                let mut out = vec![0.0; 7];
                pose_plus(x, delta, &mut out);
                out
            }
            BlockKind::Vector(_) => x.iter().zip(delta).map(|(a, b)| a + b).collect(),
        }
    }
}

pub trait Factor: Send + Sync {
    fn num_residuals(&self) -> usize;
    fn blocks(&self) -> &[BlockKind];
    /// Writes the residuals and, for each `Some` entry, the Jacobian (num_residuals x tangent, row-major)
    /// of block i. Returns false when the residual cannot be evaluated (Ceres then shortens its step).
    fn evaluate(&self, params: &[&[f64]], residuals: &mut [f64], jacobians: &mut [Option<&mut [f64]>]) -> bool;
}

/// Residuals and dense tangent Jacobians of a factor at given parameter values.
pub struct Linearization {
    pub residuals: DVector<f64>,
    pub jacobians: Vec<DMatrix<f64>>,
}

pub fn linearize(f: &dyn Factor, params: &[&[f64]]) -> Option<Linearization> {
    let n = f.num_residuals();
    let mut r = vec![0.0; n];
    let mut bufs: Vec<Vec<f64>> = f.blocks().iter().map(|b| vec![0.0; n * b.tangent()]).collect();
    let ok = {
        let mut js: Vec<Option<&mut [f64]>> = bufs.iter_mut().map(|b| Some(b.as_mut_slice())).collect();
        f.evaluate(params, &mut r, &mut js)
    };
    if !ok {
        return None;
    }
    let jacobians = f.blocks().iter().zip(&bufs).map(|(b, buf)| DMatrix::from_row_slice(n, b.tangent(), buf)).collect();
    Some(Linearization { residuals: DVector::from_vec(r), jacobians })
}

/// Writes a fixed-size block into a row-major Jacobian with `cols` columns.
pub fn put<const R: usize, const C: usize>(jac: &mut [f64], cols: usize, row: usize, col: usize, m: &nalgebra::SMatrix<f64, R, C>) {
    for r in 0..R {
        for c in 0..C {
            jac[(row + r) * cols + col + c] = m[(r, c)];
        }
    }
}

/// Left-multiplies a row-major Jacobian (`rows` x `cols`) by a square matrix in place (whitening).
pub fn whiten(jac: &mut [f64], rows: usize, cols: usize, w: &DMatrix<f64>) {
    let m = DMatrix::from_row_slice(rows, cols, jac);
    let out = w * m;
    for r in 0..rows {
        for c in 0..cols {
            jac[r * cols + c] = out[(r, c)];
        }
    }
}

/// The boxed factor Ceres holds: splits the flat buffers the C++ side passes into per-block slices.
pub struct RustCost {
    pub(crate) factor: Box<dyn Factor>,
}

impl RustCost {
    pub(crate) fn evaluate(&self, params: &[f64], residuals: &mut [f64], jacobians: &mut [f64], wanted: &[u8]) -> bool {
        let blocks = self.factor.blocks();
        let n = self.factor.num_residuals();
        let mut ps: Vec<&[f64]> = Vec::with_capacity(blocks.len());
        let mut off = 0;
        for b in blocks {
            ps.push(&params[off..off + b.ambient()]);
            off += b.ambient();
        }
        let mut js: Vec<Option<&mut [f64]>> = Vec::with_capacity(blocks.len());
        let mut rest = jacobians;
        for (i, b) in blocks.iter().enumerate() {
            if rest.len() < n * b.tangent() {
                js.push(None);
                continue;
            }
            let (head, tail) = rest.split_at_mut(n * b.tangent());
            rest = tail;
            js.push(if wanted.get(i).copied().unwrap_or(0) != 0 { Some(head) } else { None });
        }
        self.factor.evaluate(&ps, residuals, &mut js)
    }
}

/// Central differences of a factor through each block's manifold plus, for Jacobian tests.
pub fn numeric_jacobians(f: &dyn Factor, params: &[&[f64]], eps: f64) -> Vec<DMatrix<f64>> {
    let n = f.num_residuals();
    let eval = |ps: &[&[f64]]| {
        let mut r = vec![0.0; n];
        let mut none: Vec<Option<&mut [f64]>> = ps.iter().map(|_| None).collect();
        f.evaluate(ps, &mut r, &mut none);
        DVector::from_vec(r)
    };
    f.blocks()
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let mut j = DMatrix::zeros(n, b.tangent());
            for k in 0..b.tangent() {
                let mut d = vec![0.0; b.tangent()];
                d[k] = eps;
                let xp = b.plus(params[i], &d);
                d[k] = -eps;
                let xm = b.plus(params[i], &d);
                let mut pp: Vec<&[f64]> = params.to_vec();
                pp[i] = &xp;
                let rp = eval(&pp);
                pp[i] = &xm;
                let rm = eval(&pp);
                j.set_column(k, &((rp - rm) / (2.0 * eps)));
            }
            j
        })
        .collect()
}

/// The check every factor test makes: analytic against central differences, relative to the
/// Jacobian's size (entries near zero are compared against the largest entry of the block).
pub fn max_relative_jacobian_error(f: &dyn Factor, params: &[&[f64]], eps: f64) -> f64 {
    let lin = linearize(f, params).expect("factor evaluates at the test state");
    let num = numeric_jacobians(f, params, eps);
    lin.jacobians
        .iter()
        .zip(&num)
        .map(|(a, n)| {
            let scale = n.amax().max(a.amax()).max(1e-12);
            (a - n).amax() / scale
        })
        .fold(0.0, f64::max)
}
