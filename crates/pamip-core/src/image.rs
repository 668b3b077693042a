//! A floating-point image: the working form of every mip level.

/// Interleaved, row-major `f32` samples; row 0 is the first row of the file (`v = 0`).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    pub data: Vec<f32>,
}

impl Image {
    pub fn new(width: usize, height: usize, channels: usize) -> Self {
        Image {
            width,
            height,
            channels,
            data: vec![0.0; width * height * channels],
        }
    }

    pub fn filled(width: usize, height: usize, value: &[f32]) -> Self {
        let mut data = Vec::with_capacity(width * height * value.len());
        for _ in 0..width * height {
            data.extend_from_slice(value);
        }
        Image {
            width,
            height,
            channels: value.len(),
            data,
        }
    }

    /// A `width x height` image of `channels`, texel `(x, y)` set by `f(x, y, texel)` (row by
    /// row).
    pub fn from_fn(
        width: usize,
        height: usize,
        channels: usize,
        mut f: impl FnMut(usize, usize, &mut [f32]),
    ) -> Self {
        let mut img = Image::new(width, height, channels);
        for y in 0..height {
            for x in 0..width {
                f(x, y, img.texel_mut(x, y));
            }
        }
        img
    }

    pub fn texels(&self) -> usize {
        self.width * self.height
    }

    /// The samples of texel `(x, y)`.
    pub fn texel(&self, x: usize, y: usize) -> &[f32] {
        let i = (y * self.width + x) * self.channels;
        &self.data[i..i + self.channels]
    }

    pub fn texel_mut(&mut self, x: usize, y: usize) -> &mut [f32] {
        let i = (y * self.width + x) * self.channels;
        &mut self.data[i..i + self.channels]
    }
}

/// Size of level `l` of a `w x h` chain: `max(1, w >> l) x max(1, h >> l)` (docs/design.md section 2).
pub fn level_size(w: usize, h: usize, l: usize) -> (usize, usize) {
    ((w >> l).max(1), (h >> l).max(1))
}

/// The UV of the centre of texel `(x, y)` of a `w x h` texture, `((x + 1/2) / w, (y + 1/2) / h)`
/// (docs/design.md section 2). Rounded to `f32`, it is the quotient computed in `f32` for every
/// size up to `2^24`.
pub fn texel_centre(x: usize, y: usize, w: usize, h: usize) -> (f64, f64) {
    ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64)
}

/// Number of levels of a full chain, level 0 included; the last one is `1 x 1`.
pub fn level_count(w: usize, h: usize) -> usize {
    let m = w.max(h).max(1);
    (usize::BITS - m.leading_zeros()) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpu_level_rule() {
        assert_eq!(level_count(1, 1), 1);
        assert_eq!(level_count(1024, 1024), 11);
        assert_eq!(level_count(5, 3), 3);
        assert_eq!(level_size(5, 3, 1), (2, 1));
        assert_eq!(level_size(5, 3, 2), (1, 1));
        assert_eq!(level_size(1024, 256, 9), (2, 1));
        assert_eq!(level_size(1024, 256, 10), (1, 1));
    }
}
