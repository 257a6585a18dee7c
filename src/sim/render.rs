//! The renderer: textured quads rasterized into a virtual pinhole image (perspective-correct texture
//! coordinates, z-buffer), then warped through the camera's distortion, so the image is geometrically
//! exact for the camera model. Exposure changes and sensor noise are applied last.
use super::noise::Noise;
use super::world::World;
use crate::geometry::{CameraPose, Vec3};
use crate::vision::camera::{Camera, Vec2};

pub struct Renderer {
    pub camera: Camera,
    /// Virtual pinhole: focal lengths of the camera, a principal point and size that cover the
    /// undistorted field of the real image.
    vw: usize,
    vh: usize,
    vcx: f64,
    vcy: f64,
    /// For each real pixel, its position in the virtual image (NaN outside).
    map: Vec<(f32, f32)>,
    near: f64,
    far: f64,
}

const SKY: f32 = 205.0;
const NOISE_TABLE: usize = 65_536;

impl Renderer {
    pub fn new(camera: Camera) -> Self {
        let (w, h) = (camera.width as usize, camera.height as usize);
        let mut map = Vec::with_capacity(w * h);
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        let mut norm = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                let n = camera.ray(&Vec2::new(u as f64, v as f64)).map(|r| Vec2::new(r.x / r.z, r.y / r.z));
                if let Some(n) = n {
                    x0 = x0.min(n.x);
                    x1 = x1.max(n.x);
                    y0 = y0.min(n.y);
                    y1 = y1.max(n.y);
                }
                norm.push(n);
            }
        }
        let vcx = -x0 * camera.fx + 2.0;
        let vcy = -y0 * camera.fy + 2.0;
        let vw = ((x1 - x0) * camera.fx + 5.0).ceil() as usize;
        let vh = ((y1 - y0) * camera.fy + 5.0).ceil() as usize;
        for n in norm {
            map.push(match n {
                Some(n) => ((n.x * camera.fx + vcx) as f32, (n.y * camera.fy + vcy) as f32),
                None => (f32::NAN, f32::NAN),
            });
        }
        Self { camera, vw, vh, vcx, vcy, map, near: 0.2, far: 150.0 }
    }

    /// Rasterizes rows `[y0, y1)` of the virtual image into `img`/`zbuf` (those rows only).
    fn rasterize_rows(&self, world: &World, t: f64, pose: &CameraPose, rows: (usize, usize), img: &mut [f32], zbuf: &mut [f32]) {
        let (q_cw, p_wc) = (pose.q_wc.inverse(), &pose.p_wc);
        let (fx, fy) = (self.camera.fx, self.camera.fy);
        for quad in &world.quads {
            let p0 = quad.at(t);
            let corners = [p0, p0 + quad.du, p0 + quad.du + quad.dv, p0 + quad.dv];
            let cam: Vec<Vec3> = corners.iter().map(|c| q_cw * (c - p_wc)).collect();
            if cam.iter().all(|c| c.z < self.near) || cam.iter().all(|c| c.z > self.far) {
                continue;
            }
            let uv = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
            let tex = &world.textures[quad.texture];
            let (lu, lv) = (quad.du.norm() * quad.scale, quad.dv.norm() * quad.scale);
            for tri in [[0usize, 1, 2], [0, 2, 3]] {
                // Clip the triangle against the near plane (Sutherland-Hodgman on one plane).
                let mut poly: Vec<(Vec3, (f64, f64))> = Vec::with_capacity(4);
                for k in 0..3 {
                    let (a, b) = (tri[k], tri[(k + 1) % 3]);
                    let (pa, pb) = (cam[a], cam[b]);
                    let (ina, inb) = (pa.z >= self.near, pb.z >= self.near);
                    if ina {
                        poly.push((pa, uv[a]));
                    }
                    if ina != inb {
                        let s = (self.near - pa.z) / (pb.z - pa.z);
                        let lerp = (uv[a].0 + s * (uv[b].0 - uv[a].0), uv[a].1 + s * (uv[b].1 - uv[a].1));
                        poly.push((pa + (pb - pa) * s, lerp));
                    }
                }
                for k in 1..poly.len().saturating_sub(1) {
                    self.fill(img, zbuf, rows, [poly[0], poly[k], poly[k + 1]], fx, fy, tex, (lu, lv), quad.offset, quad.gain);
                }
            }
        }
    }

    /// The virtual image, rendered in horizontal bands on the machine's cores.
    fn rasterize(&self, world: &World, t: f64, pose: &CameraPose) -> Vec<f32> {
        let (vw, vh) = (self.vw, self.vh);
        let mut img = vec![SKY; vw * vh];
        let mut zbuf = vec![f32::INFINITY; vw * vh];
        let bands = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).clamp(1, 8);
        let rows_per = vh.div_ceil(bands);
        std::thread::scope(|sc| {
            for (k, (ib, zb)) in img.chunks_mut(rows_per * vw).zip(zbuf.chunks_mut(rows_per * vw)).enumerate() {
                let y0 = k * rows_per;
                let y1 = (y0 + rows_per).min(vh);
                sc.spawn(move || self.rasterize_rows(world, t, pose, (y0, y1), ib, zb));
            }
        });
        img
    }

    #[allow(clippy::too_many_arguments)]
    fn fill(
        &self,
        img: &mut [f32],
        zbuf: &mut [f32],
        rows: (usize, usize),
        tri: [(Vec3, (f64, f64)); 3],
        fx: f64,
        fy: f64,
        tex: &super::texture::Texture,
        len: (f64, f64),
        off: (f64, f64),
        gain: f32,
    ) {
        let (vw, vh) = (self.vw as i64, self.vh as i64);
        let s: Vec<(f64, f64, f64, f64, f64)> = tri
            .iter()
            .map(|(p, (a, b))| {
                let iz = 1.0 / p.z;
                (fx * p.x * iz + self.vcx, fy * p.y * iz + self.vcy, iz, a * iz, b * iz)
            })
            .collect();
        let area = (s[1].0 - s[0].0) * (s[2].1 - s[0].1) - (s[2].0 - s[0].0) * (s[1].1 - s[0].1);
        if area.abs() < 1e-12 {
            return;
        }
        let xmin = s.iter().map(|p| p.0).fold(f64::MAX, f64::min).floor().max(0.0) as i64;
        let xmax = s.iter().map(|p| p.0).fold(f64::MIN, f64::max).ceil().min((vw - 1) as f64) as i64;
        let ymin = (s.iter().map(|p| p.1).fold(f64::MAX, f64::min).floor().max(0.0) as i64).max(rows.0 as i64);
        let ymax = (s.iter().map(|p| p.1).fold(f64::MIN, f64::max).ceil().min((vh - 1) as f64) as i64).min(rows.1 as i64 - 1);
        for y in ymin..=ymax {
            let py = y as f64 + 0.5;
            for x in xmin..=xmax {
                let px = x as f64 + 0.5;
                // Barycentrics by edge functions (pixel centres at +0.5).
                let w0 = ((s[1].0 - px) * (s[2].1 - py) - (s[2].0 - px) * (s[1].1 - py)) / area;
                let w1 = ((s[2].0 - px) * (s[0].1 - py) - (s[0].0 - px) * (s[2].1 - py)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let iz = w0 * s[0].2 + w1 * s[1].2 + w2 * s[2].2;
                let z = (1.0 / iz) as f32;
                // Index within this band's rows.
                let i = ((y - rows.0 as i64) * vw + x) as usize;
                if z >= zbuf[i] {
                    continue;
                }
                zbuf[i] = z;
                let a = (w0 * s[0].3 + w1 * s[1].3 + w2 * s[2].3) / iz;
                let b = (w0 * s[0].4 + w1 * s[1].4 + w2 * s[2].4) / iz;
                img[i] = tex.sample(a * len.0 + off.0, b * len.1 + off.1) * gain;
            }
        }
    }

    /// A mono8 image of the world at time `t` seen from the camera pose, with an
    /// exposure gain and sensor noise (std in grey levels).
    pub fn render(&self, world: &World, t: f64, pose: &CameraPose, exposure: f32, noise_std: f64, noise: &mut Noise) -> Vec<u8> {
        let virt = self.rasterize(world, t, pose);
        let (vw, vh) = (self.vw, self.vh);
        let sample = |x: f32, y: f32| -> f32 {
            // Pixel centres of the virtual image are at +0.5.
            let (x, y) = (x - 0.5, y - 0.5);
            if !(x >= 0.0 && y >= 0.0 && (x as usize) + 1 < vw && (y as usize) + 1 < vh) {
                return SKY;
            }
            let (x0, y0) = (x.floor() as usize, y.floor() as usize);
            let (ax, ay) = (x - x0 as f32, y - y0 as f32);
            let p = |xx: usize, yy: usize| virt[yy * vw + xx];
            p(x0, y0) * (1.0 - ax) * (1.0 - ay)
                + p(x0 + 1, y0) * ax * (1.0 - ay)
                + p(x0, y0 + 1) * (1.0 - ax) * ay
                + p(x0 + 1, y0 + 1) * ax * ay
        };
        // Sensor noise from a table of Gaussian draws indexed by a per-frame xorshift stream: a
        // Box-Muller draw per pixel would cost more than the rendering.
        let table: Vec<f32> = (0..NOISE_TABLE).map(|_| (noise.gauss() * noise_std) as f32).collect();
        let seed = (noise.uniform(0.0, 1.0) * u64::MAX as f64) as u64 | 1;
        let mut out = vec![0u8; self.map.len()];
        let w = self.camera.width as usize;
        let bands = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).clamp(1, 8);
        let rows_per = (self.camera.height as usize).div_ceil(bands);
        std::thread::scope(|sc| {
            for (k, (chunk, map)) in out.chunks_mut(rows_per * w).zip(self.map.chunks(rows_per * w)).enumerate() {
                let table = &table;
                let sample = &sample;
                sc.spawn(move || {
                    let mut x = seed ^ ((k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
                    // Real pixel (u, v) has its centre at (u, v) in the camera model's convention
                    // (OpenCV's): the map holds the virtual coordinates of that centre, and `sample`
                    // finds them between the virtual pixel centres, which the rasterizer put at +0.5.
                    for (o, &(mx, my)) in chunk.iter_mut().zip(map) {
                        x ^= x << 13;
                        x ^= x >> 7;
                        x ^= x << 17;
                        let n = table[(x % NOISE_TABLE as u64) as usize];
                        let v = if mx.is_nan() { SKY } else { sample(mx, my) } * exposure + n;
                        *o = v.round().clamp(0.0, 255.0) as u8;
                    }
                });
            }
        });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::texture::Texture;
    use crate::sim::world::Quad;

    /// A smooth blob painted on a plane facing the camera: the intensity centroid of its image lands
    /// where the camera model projects the blob's centre (texture coordinates are perspective
    /// correct and the distortion warp exact), to a few hundredths of a pixel without distortion and
    /// within a tenth with EuRoC's strong radial distortion (where a blob's image is no longer
    /// symmetric).
    #[test]
    fn rendering_is_geometrically_exact() {
        let euroc = Camera::pinhole_radtan(
            [752, 480],
            &[458.654, 457.296, 367.215, 248.375],
            &[-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05],
        )
        .unwrap();
        let pinhole = Camera {
            distortion: crate::vision::camera::Distortion::RadTan { k1: 0.0, k2: 0.0, p1: 0.0, p2: 0.0, k3: 0.0 },
            ..euroc.clone()
        };
        let n = 64;
        let blob = |sigma: f32| Texture {
            w: n,
            h: n,
            data: (0..n * n)
                .map(|i| {
                    let (x, y) = ((i % n) as f32 - 32.0, (i / n) as f32 - 32.0);
                    250.0 * (-(x * x + y * y) / (2.0 * sigma * sigma)).exp()
                })
                .collect(),
        };
        // Under distortion a large blob's image is not symmetric: use a small one (about 4 px).
        for (cam, sigma, tol) in [(pinhole, 6.0, 0.03), (euroc, 1.5, 0.1)] {
            let r = Renderer::new(cam.clone());
            for centre in [Vec3::new(0.0, 0.0, 5.0), Vec3::new(1.5, -1.0, 5.0), Vec3::new(-2.5, 1.2, 6.0)] {
                let sq = Quad {
                    p0: centre - Vec3::new(1.0, 1.0, 0.0),
                    du: Vec3::new(2.0, 0.0, 0.0),
                    dv: Vec3::new(0.0, 2.0, 0.0),
                    texture: 0,
                    scale: 32.0,
                    offset: (0.0, 0.0),
                    gain: 1.0,
                    velocity: Vec3::zeros(),
                    t_ref: 0.0,
                };
                let wall = Quad {
                    p0: Vec3::new(-50.0, -50.0, 9.0),
                    du: Vec3::new(100.0, 0.0, 0.0),
                    dv: Vec3::new(0.0, 100.0, 0.0),
                    texture: 1,
                    scale: 1.0,
                    offset: (0.0, 0.0),
                    gain: 1.0,
                    velocity: Vec3::zeros(),
                    t_ref: 0.0,
                };
                let world = World { quads: vec![sq, wall], textures: vec![blob(sigma), Texture { w: 2, h: 2, data: vec![0.0; 4] }] };
                let img = r.render(
                    &world,
                    0.0,
                    &CameraPose { q_wc: crate::geometry::Quat::identity(), p_wc: Vec3::zeros() },
                    1.0,
                    0.0,
                    &mut Noise::new(1),
                );
                let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
                for (i, &v) in img.iter().enumerate() {
                    let w = v as f64;
                    sx += w * (i % 752) as f64;
                    sy += w * (i / 752) as f64;
                    sw += w;
                }
                let c = Vec2::new(sx / sw, sy / sw);
                let expect = cam.project(&centre).unwrap();
                assert!((c - expect).norm() < tol, "centroid {c} vs projection {expect}");
            }
        }
    }
}
