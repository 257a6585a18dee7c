//! Triangulation from INS prior poses (seed III.C.2): a landmark from two views by the linear (DLT)
//! method on normalized coordinates, accepted only with its depth in range in both views and a small
//! reprojection error.
use crate::geometry::CameraPose;
use crate::geometry::Vec3;
use crate::vision::Vec2;
use nalgebra::{Matrix4, RowVector4};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Triangulated {
    /// World point and its depth in the first view.
    Point { p_w: Vec3, depth: f64 },
    /// Depth outside the range or views inconsistent: an outlier track.
    Rejected,
}

/// Normalized reprojection error (in normalized units) above which a triangulation is rejected.
pub fn triangulate(a: &CameraPose, uv_a: &Vec2, b: &CameraPose, uv_b: &Vec2, depth_range: (f64, f64), max_err: f64) -> Triangulated {
    let row = |pose: &CameraPose, uv: &Vec2| {
        let r = pose.q_wc.inverse().to_rotation_matrix().into_inner();
        let t = -(r * pose.p_wc);
        let p = |i: usize| RowVector4::new(r[(i, 0)], r[(i, 1)], r[(i, 2)], t[i]);
        (uv.x * p(2) - p(0), uv.y * p(2) - p(1))
    };
    let (r0, r1) = row(a, uv_a);
    let (r2, r3) = row(b, uv_b);
    let m = Matrix4::from_rows(&[r0, r1, r2, r3]);
    let svd = m.svd(false, true);
    let Some(vt) = svd.v_t else { return Triangulated::Rejected };
    // Smallest singular value's right vector.
    let k = (0..4).min_by(|&i, &j| svd.singular_values[i].total_cmp(&svd.singular_values[j])).unwrap_or(3);
    let h = vt.row(k);
    if h[3].abs() < 1e-12 {
        return Triangulated::Rejected;
    }
    let p_w = Vec3::new(h[0] / h[3], h[1] / h[3], h[2] / h[3]);
    let (ca, cb) = (a.to_camera(&p_w), b.to_camera(&p_w));
    let ok_depth = |z: f64| z >= depth_range.0 && z <= depth_range.1;
    if !p_w.iter().all(|x| x.is_finite()) || !ok_depth(ca.z) || !ok_depth(cb.z) {
        return Triangulated::Rejected;
    }
    let err = |c: &Vec3, uv: &Vec2| (Vec2::new(c.x / c.z, c.y / c.z) - uv).norm();
    if err(&ca, uv_a) > max_err || err(&cb, uv_b) > max_err {
        return Triangulated::Rejected;
    }
    Triangulated::Point { p_w, depth: ca.z }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{exp_so3, Quat};

    #[test]
    fn recovers_a_point_and_rejects_out_of_range_depths() {
        let a = CameraPose { q_wc: Quat::identity(), p_wc: Vec3::zeros() };
        let b = CameraPose { q_wc: exp_so3(&Vec3::new(0.0, 0.05, 0.01)), p_wc: Vec3::new(0.5, 0.0, 0.1) };
        let p = Vec3::new(1.0, -0.5, 8.0);
        let uv = |c: &CameraPose| {
            let q = c.to_camera(&p);
            Vec2::new(q.x / q.z, q.y / q.z)
        };
        match triangulate(&a, &uv(&a), &b, &uv(&b), (1.0, 100.0), 1e-3) {
            Triangulated::Point { p_w, depth } => {
                assert!((p_w - p).norm() < 1e-9, "{p_w}");
                assert!((depth - 8.0).abs() < 1e-9);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(triangulate(&a, &uv(&a), &b, &uv(&b), (1.0, 5.0), 1e-3), Triangulated::Rejected);
    }
}
