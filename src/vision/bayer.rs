//! Bayer mosaics (KAIST's stereo PNGs, `bayer_*8` ROS images) to grey. A 3x3 binomial kernel
//! [1 2 1; 2 4 2; 1 2 1] / 16 covers one red, two green and one blue share at every pixel whatever the
//! pattern, so the grey is (R + 2G + B) / 4 without knowing the pattern's phase and without the half-pixel
//! shift a 2x2 average would put into the principal point. Borders reflect about the edge pixel, which
//! keeps the mosaic's colour parity.

/// Grey from an 8-bit mosaic of `width` x `height` (row-major, `step` bytes per row).
pub fn bayer_to_gray(width: usize, height: usize, step: usize, data: &[u8]) -> Vec<u8> {
    let reflect = |i: isize, n: usize| -> usize {
        if n == 1 {
            0
        } else if i < 0 {
            (-i) as usize
        } else if i as usize >= n {
            2 * (n - 1) - i as usize
        } else {
            i as usize
        }
    };
    let at = |x: isize, y: isize| data[reflect(y, height) * step + reflect(x, width)] as u32;
    let mut out = Vec::with_capacity(width * height);
    for y in 0..height as isize {
        for x in 0..width as isize {
            let corners = at(x - 1, y - 1) + at(x + 1, y - 1) + at(x - 1, y + 1) + at(x + 1, y + 1);
            let edges = at(x, y - 1) + at(x - 1, y) + at(x + 1, y) + at(x, y + 1);
            let sum = corners + 2 * edges + 4 * at(x, y);
            out.push(((sum + 8) / 16) as u8);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A mosaic of a uniform colour in the given 2x2 pattern (e.g. "BGGR").
    fn mosaic(w: usize, h: usize, pattern: &str, r: u8, g: u8, b: u8) -> Vec<u8> {
        let p: Vec<char> = pattern.chars().collect();
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| match p[(y % 2) * 2 + x % 2] {
                'R' => r,
                'G' => g,
                _ => b,
            })
            .collect()
    }

    #[test]
    fn uniform_colour_gives_its_luminance_in_every_pattern_and_at_the_borders() {
        for pattern in ["BGGR", "RGGB", "GBRG", "GRBG"] {
            let img = mosaic(7, 5, pattern, 200, 100, 40);
            let grey = bayer_to_gray(7, 5, 7, &img);
            assert!(grey.iter().all(|&v| v == 110), "{pattern}: {grey:?}");
        }
    }

    #[test]
    fn an_edge_stays_where_it_is() {
        // A grey step at x = 4 (a mosaic of grey is grey): the half-way value lands on the step's pixels.
        let (w, h) = (8, 4);
        let img: Vec<u8> = (0..w * h).map(|i| if i % w < 4 { 0 } else { 160 }).collect();
        let grey = bayer_to_gray(w, h, w, &img);
        assert_eq!(&grey[..w], &[0, 0, 0, 40, 120, 160, 160, 160]);
    }
}
