//! Camera models: pinhole with radial-tangential (k1 k2 p1 p2 [k3], as Kalibr/OpenCV/IC-GVINS) or
//! equidistant (fisheye k1..k4) distortion. Points in the camera frame (z forward) project to pixels;
//! pixels undistort to normalized coordinates and unit rays.
use crate::geometry::Vec3;

pub use crate::geometry::Vec2;

#[derive(Clone, Debug, PartialEq)]
pub enum Distortion {
    RadTan { k1: f64, k2: f64, p1: f64, p2: f64, k3: f64 },
    Equidistant { k1: f64, k2: f64, k3: f64, k4: f64 },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub distortion: Distortion,
}

/// A camera model needs 4 intrinsics and 4 or 5 distortion coefficients.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("camera needs 4 intrinsics and 4 or 5 distortion coefficients, got {intrinsics} and {distortion}")]
pub struct CameraModelError {
    pub intrinsics: usize,
    pub distortion: usize,
}

impl Camera {
    /// From IC-GVINS `cam0` fields: intrinsic [fx fy cx cy], distortion [k1 k2 p1 p2 (k3)].
    pub fn pinhole_radtan(resolution: [u32; 2], intrinsic: &[f64], distortion: &[f64]) -> Result<Self, CameraModelError> {
        if intrinsic.len() < 4 || !(4..=5).contains(&distortion.len()) {
            return Err(CameraModelError { intrinsics: intrinsic.len(), distortion: distortion.len() });
        }
        let k3 = distortion.get(4).copied().unwrap_or(0.0);
        Ok(Self {
            width: resolution[0],
            height: resolution[1],
            fx: intrinsic[0],
            fy: intrinsic[1],
            cx: intrinsic[2],
            cy: intrinsic[3],
            distortion: Distortion::RadTan { k1: distortion[0], k2: distortion[1], p1: distortion[2], p2: distortion[3], k3 },
        })
    }

    /// Distorts normalized coordinates.
    pub fn distort(&self, x: &Vec2) -> Vec2 {
        match self.distortion {
            Distortion::RadTan { k1, k2, p1, p2, k3 } => {
                let r2 = x.norm_squared();
                let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
                Vec2::new(
                    x.x * radial + 2.0 * p1 * x.x * x.y + p2 * (r2 + 2.0 * x.x * x.x),
                    x.y * radial + p1 * (r2 + 2.0 * x.y * x.y) + 2.0 * p2 * x.x * x.y,
                )
            }
            Distortion::Equidistant { k1, k2, k3, k4 } => {
                let r = x.norm();
                if r < 1e-12 {
                    return *x;
                }
                let th = r.atan();
                let t2 = th * th;
                let thd = th * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))));
                x * (thd / r)
            }
        }
    }

    /// Undistorts (distorted normalized coordinates to normalized) by Gauss-Newton on `distort`,
    /// converged to 1e-12; None where it does not converge (far outside the image).
    pub fn undistort(&self, xd: &Vec2) -> Option<Vec2> {
        let mut x = *xd;
        for _ in 0..30 {
            let e = self.distort(&x) - xd;
            if e.norm() < 1e-12 {
                return Some(x);
            }
            let h = 1e-7;
            let jx = (self.distort(&(x + Vec2::new(h, 0.0))) - self.distort(&(x - Vec2::new(h, 0.0)))) / (2.0 * h);
            let jy = (self.distort(&(x + Vec2::new(0.0, h))) - self.distort(&(x - Vec2::new(0.0, h)))) / (2.0 * h);
            let j = nalgebra::Matrix2::from_columns(&[jx, jy]);
            x -= j.try_inverse()? * e;
        }
        ((self.distort(&x) - xd).norm() < 1e-9).then_some(x)
    }

    /// Pixel of a point in the camera frame; None behind the camera.
    pub fn project(&self, p_c: &Vec3) -> Option<Vec2> {
        if p_c.z <= 1e-9 {
            return None;
        }
        let d = self.distort(&Vec2::new(p_c.x / p_c.z, p_c.y / p_c.z));
        Some(Vec2::new(self.fx * d.x + self.cx, self.fy * d.y + self.cy))
    }

    /// Pixel of a point in the camera frame and its 2x3 Jacobian with respect to the point; None behind
    /// the camera. The distortion's own 2x2 Jacobian is taken by central differences (exact to
    /// ~1e-9 relative: it is a smooth polynomial).
    pub fn project_with_jacobian(&self, p_c: &Vec3) -> Option<(Vec2, nalgebra::Matrix2x3<f64>)> {
        let px = self.project(p_c)?;
        let x = Vec2::new(p_c.x / p_c.z, p_c.y / p_c.z);
        let h = 1e-6;
        let dx = (self.distort(&(x + Vec2::new(h, 0.0))) - self.distort(&(x - Vec2::new(h, 0.0)))) / (2.0 * h);
        let dy = (self.distort(&(x + Vec2::new(0.0, h))) - self.distort(&(x - Vec2::new(0.0, h)))) / (2.0 * h);
        let d = nalgebra::Matrix2::from_columns(&[dx, dy]);
        let iz = 1.0 / p_c.z;
        let dn = nalgebra::Matrix2x3::new(iz, 0.0, -p_c.x * iz * iz, 0.0, iz, -p_c.y * iz * iz);
        let f = nalgebra::Matrix2::new(self.fx, 0.0, 0.0, self.fy);
        Some((px, f * d * dn))
    }

    /// Unit ray in the camera frame through a pixel.
    pub fn ray(&self, px: &Vec2) -> Option<Vec3> {
        let xd = Vec2::new((px.x - self.cx) / self.fx, (px.y - self.cy) / self.fy);
        let x = self.undistort(&xd)?;
        Some(Vec3::new(x.x, x.y, 1.0).normalize())
    }

    pub fn contains(&self, px: &Vec2, border: f64) -> bool {
        px.x >= border && px.y >= border && px.x < self.width as f64 - border && px.y < self.height as f64 - border
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn euroc() -> Camera {
        Camera::pinhole_radtan([752, 480], &[458.654, 457.296, 367.215, 248.375], &[-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05])
            .unwrap()
    }

    #[test]
    fn project_and_ray_are_inverse_over_the_image() {
        for cam in [euroc(), Camera { distortion: Distortion::Equidistant { k1: -0.01, k2: 0.02, k3: -0.01, k4: 0.002 }, ..euroc() }] {
            for (u, v) in [(10.0, 10.0), (376.0, 240.0), (740.0, 470.0), (100.0, 400.0)] {
                let px = Vec2::new(u, v);
                let r = cam.ray(&px).expect("undistorts inside the image");
                let back = cam.project(&(r * 7.3)).unwrap();
                assert!((back - px).norm() < 1e-6, "{px} -> {back}");
            }
        }
        assert!(euroc().project(&Vec3::new(0.0, 0.0, -1.0)).is_none());
    }

    #[test]
    fn projection_jacobian_matches_differences() {
        let cam = euroc();
        let p = Vec3::new(0.7, -0.4, 3.0);
        let (_, j) = cam.project_with_jacobian(&p).unwrap();
        for k in 0..3 {
            let mut e = Vec3::zeros();
            e[k] = 1e-5;
            let num = (cam.project(&(p + e)).unwrap() - cam.project(&(p - e)).unwrap()) / 2e-5;
            assert!((num - j.column(k)).norm() < 1e-4 * num.norm().max(1.0), "column {k}: {num} vs {}", j.column(k));
        }
    }
}
