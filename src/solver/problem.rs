//! A safe Ceres problem: it owns the parameter values (boxed, so their addresses stay fixed while Ceres
//! holds them), takes Rust factors and solves.
use super::bridge::ffi;
use super::factor::{BlockKind, Factor, RustCost};
use cxx::UniquePtr;

pub use super::bridge::ffi::SolveSummary;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BlockId(pub usize);
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ResidualId(pub usize);

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Loss {
    None,
    Huber(f64),
    Cauchy(f64),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinearSolver {
    DenseQr = 0,
    DenseNormalCholesky = 1,
    DenseSchur = 2,
    SparseNormalCholesky = 3,
    SparseSchur = 4,
}

/// Levenberg-Marquardt's first trust region (Ceres' default is 1e4). Its damping is diag(J^T J) over
/// the radius, and a window's Jacobi-scaled Hessian spans about 12 orders of magnitude: from 1e4 the
/// weakly observed directions (heading, biases) stay damped until the radius has grown x3 per
/// iteration to ~1e12, so the 10-iteration budget ended before convergence in every solve (a 0.4 deg
/// heading error stayed put for seconds with exact data). From 1e12 a window converges in 2-3
/// iterations; a step that fails still shrinks the region.
const INITIAL_TRUST_REGION_RADIUS: f64 = 1e12;

#[derive(Clone, Copy, Debug)]
pub struct SolverOptions {
    pub max_iterations: usize,
    pub max_time_s: f64,
    pub linear_solver: LinearSolver,
    pub num_threads: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self { max_iterations: 10, max_time_s: 1e3, linear_solver: LinearSolver::SparseNormalCholesky, num_threads: 1 }
    }
}

pub struct Problem {
    inner: UniquePtr<ffi::Problem>,
    values: Vec<Box<[f64]>>,
    kinds: Vec<BlockKind>,
}

impl Default for Problem {
    fn default() -> Self {
        Self::new()
    }
}

impl Problem {
    pub fn new() -> Self {
        Self { inner: ffi::new_problem(), values: Vec::new(), kinds: Vec::new() }
    }

    pub fn add_block(&mut self, kind: BlockKind, init: &[f64]) -> BlockId {
        assert_eq!(init.len(), kind.ambient(), "parameter block size");
        let mut values: Box<[f64]> = init.to_vec().into_boxed_slice();
        let manifold = if kind == BlockKind::Pose { 1 } else { 0 };
        // SAFETY: the boxed slice is kept in `self.values` for the problem's lifetime and never
        // reallocated; Ceres only touches it during `solve` and `evaluate_residual`, which borrow self.
        let id = unsafe { self.inner.pin_mut().add_parameter_block(values.as_mut_ptr(), kind.ambient() as i32, manifold) };
        debug_assert_eq!(id as usize, self.values.len());
        self.values.push(values);
        self.kinds.push(kind);
        BlockId(self.values.len() - 1)
    }

    pub fn set_constant(&mut self, b: BlockId) {
        self.inner.pin_mut().set_constant(b.0 as i32);
    }

    pub fn add_residual(&mut self, factor: Box<dyn Factor>, blocks: &[BlockId], loss: Loss) -> ResidualId {
        assert_eq!(factor.blocks().len(), blocks.len(), "factor block count");
        for (k, b) in factor.blocks().iter().zip(blocks) {
            assert_eq!(*k, self.kinds[b.0], "factor block kind");
        }
        let n = factor.num_residuals() as i32;
        let ids: Vec<i32> = blocks.iter().map(|b| b.0 as i32).collect();
        let (kind, scale) = match loss {
            Loss::None => (0, 0.0),
            Loss::Huber(s) => (1, s),
            Loss::Cauchy(s) => (2, s),
        };
        let id = self.inner.pin_mut().add_residual_block(Box::new(RustCost { factor }), n, &ids, kind, scale);
        ResidualId(id as usize)
    }

    pub fn solve(&mut self, o: &SolverOptions) -> SolveSummary {
        let opts = ffi::SolverOptions {
            max_iterations: o.max_iterations as i32,
            max_time_s: o.max_time_s,
            linear_solver: o.linear_solver as i32,
            num_threads: o.num_threads as i32,
            function_tolerance: 1e-6,
            gradient_tolerance: 1e-10,
            parameter_tolerance: 1e-8,
            initial_trust_region_radius: INITIAL_TRUST_REGION_RADIUS,
        };
        self.inner.pin_mut().solve(&opts)
    }

    pub fn value(&self, b: BlockId) -> &[f64] {
        &self.values[b.0]
    }

    /// The residuals of one block at the current values (no loss function), e.g. for chi-square tests.
    pub fn evaluate_residual(&self, r: ResidualId, num_residuals: usize) -> Option<Vec<f64>> {
        let mut out = vec![0.0; num_residuals];
        self.inner.evaluate_residual_block(r.0 as i32, &mut out).then_some(out)
    }

    pub fn num_residual_blocks(&self) -> usize {
        self.inner.num_residual_blocks() as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::factor::put;
    use nalgebra::SMatrix;

    /// r = p - target on the position part of a pose.
    struct PointTo([f64; 3]);
    impl Factor for PointTo {
        fn num_residuals(&self) -> usize {
            3
        }
        fn blocks(&self) -> &[BlockKind] {
            &[BlockKind::Pose]
        }
        fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: &mut [Option<&mut [f64]>]) -> bool {
            for i in 0..3 {
                r[i] = p[0][i] - self.0[i];
            }
            if let Some(j0) = j[0].as_deref_mut() {
                j0.fill(0.0);
                put(j0, 6, 0, 0, &SMatrix::<f64, 3, 3>::identity());
            }
            true
        }
    }

    #[test]
    fn solves_through_ceres_and_keeps_constant_blocks() {
        let mut pb = Problem::new();
        let a = pb.add_block(BlockKind::Pose, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        let b = pb.add_block(BlockKind::Pose, &[5.0, 5.0, 5.0, 0.0, 0.0, 0.0, 1.0]);
        pb.add_residual(Box::new(PointTo([1.0, 2.0, 3.0])), &[a], Loss::None);
        let rb = pb.add_residual(Box::new(PointTo([1.0, 2.0, 3.0])), &[b], Loss::Huber(1.0));
        pb.set_constant(b);
        let s = pb.solve(&SolverOptions::default());
        assert!(s.usable, "{}", s.report);
        assert!((pb.value(a)[0] - 1.0).abs() < 1e-6 && (pb.value(a)[2] - 3.0).abs() < 1e-6);
        assert_eq!(pb.value(b)[0], 5.0);
        let r = pb.evaluate_residual(rb, 3).unwrap();
        assert_eq!(r, vec![4.0, 3.0, 2.0]);
        assert_eq!(pb.num_residual_blocks(), 2);
    }

    /// r = [1e6 (x0 + x1 - 2), x0 - x1 - 1]: one direction 12 orders of magnitude weaker than the
    /// Hessian's diagonal, as a window's heading and biases are.
    struct Stiff;
    impl Factor for Stiff {
        fn num_residuals(&self) -> usize {
            2
        }
        fn blocks(&self) -> &[BlockKind] {
            &[BlockKind::Vector(2)]
        }
        fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: &mut [Option<&mut [f64]>]) -> bool {
            let (x0, x1) = (p[0][0], p[0][1]);
            r[0] = 1e6 * (x0 + x1 - 2.0);
            r[1] = x0 - x1 - 1.0;
            if let Some(j0) = j[0].as_deref_mut() {
                j0.copy_from_slice(&[1e6, 1e6, 1.0, -1.0]);
            }
            true
        }
    }

    #[test]
    fn a_weak_direction_converges_within_the_iteration_budget() {
        // From Ceres' default first trust region (1e4) the damped first step changes the cost by less
        // than the function tolerance: Ceres reports CONVERGENCE after one iteration at x = (1, 1).
        let mut pb = Problem::new();
        let x = pb.add_block(BlockKind::Vector(2), &[1.0, 1.0]);
        pb.add_residual(Box::new(Stiff), &[x], Loss::None);
        let s = pb.solve(&SolverOptions::default());
        assert!(s.usable, "{}", s.report);
        let v = pb.value(x);
        assert!((v[0] - 1.5).abs() < 1e-6 && (v[1] - 0.5).abs() < 1e-6, "x = {v:?}: {}", s.report);
    }
}
