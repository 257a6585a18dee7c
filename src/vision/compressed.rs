//! The size a compressed camera image claims in its header (PNG IHDR, JPEG start-of-frame), read
//! before any decoder allocates for it.
use super::ImageError;

/// The largest image decoded (64 Mpixel: an 8192 x 8192 sensor; cameras here are at most 5 Mpixel).
pub const MAX_PIXELS: usize = 1 << 26;

/// Width and height from a PNG or JPEG header; any other format is unsupported.
pub fn dimensions(data: &[u8]) -> Result<(usize, usize), ImageError> {
    const PNG: &[u8] = b"\x89PNG\r\n\x1a\n";
    if data.starts_with(PNG) {
        // The first chunk is IHDR: length, type, then width and height (big-endian u32).
        let be = |o: usize| data.get(o..o + 4).map(|b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]) as usize);
        return match (data.get(12..16), be(16), be(20)) {
            (Some(b"IHDR"), Some(w), Some(h)) => Ok((w, h)),
            _ => Err(ImageError::Corrupt("a PNG without its IHDR header".into())),
        };
    }
    if data.starts_with(&[0xFF, 0xD8]) {
        return jpeg_dimensions(data).ok_or_else(|| ImageError::Corrupt("a JPEG without a readable frame header".into()));
    }
    Err(ImageError::Unsupported("compressed image that is neither PNG nor JPEG".into()))
}

/// Walks the JPEG markers to the first start-of-frame (SOF0-15 but DHT, JPG and DAC).
fn jpeg_dimensions(data: &[u8]) -> Option<(usize, usize)> {
    let mut i = 2;
    loop {
        // Markers may be padded with 0xFF.
        while *data.get(i)? == 0xFF && *data.get(i + 1)? == 0xFF {
            i += 1;
        }
        if *data.get(i)? != 0xFF {
            return None;
        }
        let marker = *data.get(i + 1)?;
        i += 2;
        // Standalone markers carry no length.
        if marker == 0x01 || (0xD0..=0xD7).contains(&marker) {
            continue;
        }
        let len = u16::from_be_bytes([*data.get(i)?, *data.get(i + 1)?]) as usize;
        if len < 2 {
            return None;
        }
        if (0xC0..=0xCF).contains(&marker) && !matches!(marker, 0xC4 | 0xC8 | 0xCC) {
            // Length, precision, then height and width.
            let h = u16::from_be_bytes([*data.get(i + 3)?, *data.get(i + 4)?]) as usize;
            let w = u16::from_be_bytes([*data.get(i + 5)?, *data.get(i + 6)?]) as usize;
            return Some((w, h));
        }
        if marker == 0xD9 || marker == 0xDA {
            // End of image, or the scan began without a frame header.
            return None;
        }
        i += len;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_give_the_claimed_size_and_other_formats_are_refused() {
        let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR".to_vec();
        png.extend_from_slice(&100_000u32.to_be_bytes());
        png.extend_from_slice(&7u32.to_be_bytes());
        assert_eq!(dimensions(&png).unwrap(), (100_000, 7));
        assert!(matches!(dimensions(&png[..18]), Err(ImageError::Corrupt(_))));
        // SOI, an APP0 of 4 bytes, SOF0: length 11, precision 8, height 480, width 752.
        let jpeg = [0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x04, 0x00, 0x00, 0xFF, 0xC0, 0x00, 0x0B, 0x08, 0x01, 0xE0, 0x02, 0xF0, 0x01];
        assert_eq!(dimensions(&jpeg).unwrap(), (752, 480));
        assert!(matches!(dimensions(&jpeg[..12]), Err(ImageError::Corrupt(_))));
        // JPEG 2000 (which OpenCV would take) and BMP are not camera transports.
        assert!(matches!(dimensions(b"\0\0\0\x0cjP  \r\n\x87\n"), Err(ImageError::Unsupported(_))));
        assert!(matches!(dimensions(b"BM\0\0"), Err(ImageError::Unsupported(_))));
    }
}
