//! Colour spaces (docs/design.md section 6): sRGB data is filtered in linear light, as the GPU does.

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ColorSpace {
    /// Stored values are sRGB-encoded: decode to linear before filtering, encode after.
    Srgb,
    /// Stored values are filtered as they are (data textures, float images).
    Linear,
}

crate::named_values!(
    ColorSpace,
    "colour space",
    Or,
    [Srgb = "srgb", Linear = "linear"]
);

/// The sRGB electro-optical transfer function (IEC 61966-2-1), encoded -> linear.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear -> sRGB-encoded, the inverse of [`srgb_to_linear`].
pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_every_8bit_value() {
        for i in 0..=255u32 {
            let v = i as f32 / 255.0;
            let back = (linear_to_srgb(srgb_to_linear(v)) * 255.0).round() as u32;
            assert_eq!(back, i);
        }
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
    }
}
