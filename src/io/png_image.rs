//! PNG files to grey images (EuRoC frames, texture photographs); colour is converted with the
//! ITU-R 601 weights.
use crate::io::IoError;
use crate::vision::GrayImage;
use std::path::Path;

pub fn read_gray_png(path: &Path) -> Result<GrayImage, IoError> {
    let file = std::fs::File::open(path).map_err(|e| IoError::open(path, e))?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info().map_err(|e| IoError::content(path, e))?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(|e| IoError::content(path, e))?;
    let ch = info.color_type.samples();
    let (w, h) = (info.width as usize, info.height as usize);
    let data = (0..w * h)
        .map(|i| {
            let px = &buf[i * ch..i * ch + ch.min(3)];
            if px.len() >= 3 {
                (0.299 * px[0] as f32 + 0.587 * px[1] as f32 + 0.114 * px[2] as f32).round() as u8
            } else {
                px[0]
            }
        })
        .collect();
    GrayImage::new(w, h, data).map_err(|e| IoError::content(path, e))
}
