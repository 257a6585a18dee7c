//! Textures for the rendered world: the real EuRoC photographs (tiled, rescaled by the quads' texture
//! scale) mixed with procedural detail, so surfaces carry real image statistics without repeating.
use super::noise::Noise;
use std::path::Path;

#[derive(Clone, Debug)]
pub struct Texture {
    pub w: usize,
    pub h: usize,
    pub data: Vec<f32>,
}

impl Texture {
    /// A grayscale PNG (8-bit gray or RGB(A), converted to gray).
    pub fn from_png(path: &Path) -> Result<Self, crate::io::IoError> {
        let img = crate::io::png_image::read_gray_png(path)?;
        Ok(Self { w: img.width, h: img.height, data: img.data.iter().map(|&v| v as f32).collect() })
    }

    /// Band-limited value noise (octaves of bilinear random grids), mean 128.
    pub fn procedural(size: usize, seed: u64) -> Self {
        let mut noise = Noise::new(seed);
        let mut data = vec![128.0f32; size * size];
        for (octave, amp) in [(4usize, 50.0f32), (16, 30.0), (64, 18.0), (size / 2, 10.0)] {
            let g: Vec<f32> = (0..octave * octave).map(|_| noise.gauss() as f32).collect();
            for y in 0..size {
                for x in 0..size {
                    let (fx, fy) = (x as f32 * octave as f32 / size as f32, y as f32 * octave as f32 / size as f32);
                    let (x0, y0) = (fx.floor() as usize % octave, fy.floor() as usize % octave);
                    let (x1, y1) = ((x0 + 1) % octave, (y0 + 1) % octave);
                    let (ax, ay) = (fx.fract(), fy.fract());
                    let v = g[y0 * octave + x0] * (1.0 - ax) * (1.0 - ay)
                        + g[y0 * octave + x1] * ax * (1.0 - ay)
                        + g[y1 * octave + x0] * (1.0 - ax) * ay
                        + g[y1 * octave + x1] * ax * ay;
                    data[y * size + x] += amp * v;
                }
            }
        }
        Self { w: size, h: size, data }
    }

    /// Mixes another texture in (tiled), weight `w` of `other`.
    pub fn mix(&self, other: &Texture, w: f32) -> Self {
        let data = (0..self.w * self.h)
            .map(|i| (1.0 - w) * self.data[i] + w * other.data[(i / self.w % other.h) * other.w + (i % self.w) % other.w])
            .collect();
        Self { w: self.w, h: self.h, data }
    }

    /// Bilinear sample at texel coordinates, wrapping (tiling).
    pub fn sample(&self, u: f64, v: f64) -> f32 {
        let (w, h) = (self.w as f64, self.h as f64);
        let (u, v) = (u.rem_euclid(w), v.rem_euclid(h));
        let (x0, y0) = (u.floor() as usize % self.w, v.floor() as usize % self.h);
        let (x1, y1) = ((x0 + 1) % self.w, (y0 + 1) % self.h);
        let (ax, ay) = ((u - u.floor()) as f32, (v - v.floor()) as f32);
        let p = |x: usize, y: usize| self.data[y * self.w + x];
        p(x0, y0) * (1.0 - ax) * (1.0 - ay) + p(x1, y0) * ax * (1.0 - ay) + p(x0, y1) * (1.0 - ax) * ay + p(x1, y1) * ax * ay
    }
}
