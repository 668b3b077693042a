//! Texture sampling exactly as the GPU defines it (docs/design.md sections 2 and 7).
//!
//! * **Bilinear** (`GL_LINEAR` within a level): at `x = u W - 1/2`, `y = v H - 1/2` the four
//!   texels `floor(x) + {0, 1}` x `floor(y) + {0, 1}` are blended with the fractional parts as
//!   weights; the *integer indices* are wrapped by the edge mode (OpenGL 4.6, table 8.20), which
//!   for `clamp` equals clamping the position to the outer texel centres.
//! * **Trilinear** (`GL_LINEAR_MIPMAP_LINEAR`): at level of detail `lambda`, clamped to `[0, L]`,
//!   `l = floor(lambda)`, `w = lambda - l`: `(1 - w) g_l + w g_(l+1)`; `lambda <= 0` is the
//!   magnification filter (bilinear on level 0), the same value.
//! * **LOD**: `lambda = log2(max(|dt/dx|, |dt/dy|))`, derivatives in level-0 texels.
//! * **Anisotropic** (EXT_texture_filter_anisotropic): `Px = |dt/dx|`, `Py = |dt/dy|`,
//!   `N = min(ceil(Pmax / Pmin), maxAniso)`, `lambda' = log2(Pmax / N)`, and the mean of `N`
//!   trilinear probes at `t + (-1/2 + i / (N + 1)) dt/d(major)`, `i = 1..N`, along the screen axis
//!   of the larger derivative (the extension's formula with the texture coordinates continued
//!   linearly across the pixel, as hardware does).
//!
//! Values accumulate in `f32` per channel (at most four channels); positions are `f64`.

use glam::DVec2;

use crate::edge::Edges;
use crate::image::Image;

/// The most channels a sampled image may have.
pub const MAX_CHANNELS: usize = 4;

/// Screen-space derivatives of the texture coordinates at a pixel, in UV units per pixel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Jacobian {
    /// `dt/dx`: one pixel to the right.
    pub dx: DVec2,
    /// `dt/dy`: one pixel down.
    pub dy: DVec2,
}

impl Jacobian {
    /// `(|dt/dx|, |dt/dy|)` in texels of a `w x h` level.
    pub fn lengths(&self, w: usize, h: usize) -> (f64, f64) {
        let s = DVec2::new(w as f64, h as f64);
        ((self.dx * s).length(), (self.dy * s).length())
    }
}

/// Adds `weight` times the bilinear sample of `img` at `t` to `acc`.
#[inline]
pub fn bilinear_acc(img: &Image, edges: Edges, t: DVec2, weight: f32, acc: &mut [f32; 4]) {
    let (w, h) = (img.width, img.height);
    let x = t.x * w as f64 - 0.5;
    let y = t.y * h as f64 - 0.5;
    let (x, y) = (
        if x.is_finite() { x } else { 0.0 },
        if y.is_finite() { y } else { 0.0 },
    );
    let (xf, yf) = (x.floor(), y.floor());
    let (fx, fy) = ((x - xf) as f32, (y - yf) as f32);
    let (xi, yi) = (xf as i64, yf as i64);
    let i0 = edges.u.index(xi, w);
    let i1 = edges.u.index(xi + 1, w);
    let j0 = edges.v.index(yi, h);
    let j1 = edges.v.index(yi + 1, h);
    let c = img.channels;
    let d = &img.data;
    let (a, b) = ((j0 * w) * c, (j1 * w) * c);
    let w00 = (1.0 - fx) * (1.0 - fy) * weight;
    let w10 = fx * (1.0 - fy) * weight;
    let w01 = (1.0 - fx) * fy * weight;
    let w11 = fx * fy * weight;
    for k in 0..c.min(MAX_CHANNELS) {
        acc[k] += w00 * d[a + i0 * c + k]
            + w10 * d[a + i1 * c + k]
            + w01 * d[b + i0 * c + k]
            + w11 * d[b + i1 * c + k];
    }
}

/// The bilinear sample of `img` at `t` (first `img.channels` entries are meaningful).
pub fn bilinear(img: &Image, edges: Edges, t: DVec2) -> [f32; 4] {
    let mut acc = [0.0; 4];
    bilinear_acc(img, edges, t, 1.0, &mut acc);
    acc
}

/// Adds `weight` times the trilinear sample of the chain `levels` at `t` and level of detail
/// `lambda` (clamped to `[0, L]`; NaN counts as 0) to `acc`.
#[inline]
pub fn trilinear_acc(
    levels: &[Image],
    edges: Edges,
    t: DVec2,
    lambda: f64,
    weight: f32,
    acc: &mut [f32; 4],
) {
    let last = levels.len() - 1;
    let lam = if lambda.is_nan() {
        0.0
    } else {
        lambda.clamp(0.0, last as f64)
    };
    let l = (lam.floor() as usize).min(last);
    let w = (lam - l as f64) as f32;
    if l == last || w == 0.0 {
        bilinear_acc(&levels[l], edges, t, weight, acc);
    } else {
        bilinear_acc(&levels[l], edges, t, (1.0 - w) * weight, acc);
        bilinear_acc(&levels[l + 1], edges, t, w * weight, acc);
    }
}

/// The trilinear sample of `levels` at `t` and level of detail `lambda`.
pub fn trilinear(levels: &[Image], edges: Edges, t: DVec2, lambda: f64) -> [f32; 4] {
    let mut acc = [0.0; 4];
    trilinear_acc(levels, edges, t, lambda, 1.0, &mut acc);
    acc
}

/// The unclamped level of detail of docs/design.md section 7 for a `w x h` level 0:
/// `log2(max(|dt/dx|, |dt/dy|))` in texels (`-inf` for a zero footprint).
pub fn lod(j: &Jacobian, w: usize, h: usize) -> f64 {
    let (px, py) = j.lengths(w, h);
    px.max(py).log2()
}

/// What one filtered sample used: the number of probes and the level of detail (clamped to
/// `[0, L]`) at which they were taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Probes {
    pub n: u32,
    pub lambda: f64,
}

/// Probe count and level of detail of EXT_texture_filter_anisotropic for a footprint with axis
/// lengths `px`, `py` (level-0 texels), `max_aniso >= 1` (1 is plain trilinear filtering), and a
/// chain of `levels` levels.
pub fn probes(px: f64, py: f64, max_aniso: u32, levels: usize) -> Probes {
    let (pmax, pmin) = (px.max(py), px.min(py));
    let max_aniso = max_aniso.max(1);
    let n = if max_aniso == 1 || pmax.is_nan() || pmax <= 0.0 {
        1
    } else if pmin > 0.0 {
        let r = (pmax / pmin).ceil();
        if r >= max_aniso as f64 {
            max_aniso
        } else {
            (r as u32).max(1)
        }
    } else {
        max_aniso
    };
    let lambda = (pmax / n as f64).log2();
    let last = (levels - 1) as f64;
    let lambda = if lambda.is_nan() {
        0.0
    } else {
        lambda.clamp(0.0, last)
    };
    Probes { n, lambda }
}

/// The GPU's filtered sample of the chain `levels` at `t` with screen derivatives `j`:
/// trilinear when `max_aniso <= 1`, else anisotropic with at most `max_aniso` probes. Adds it to
/// `acc` (which it clears first) and returns the probes used.
pub fn filtered(
    levels: &[Image],
    edges: Edges,
    t: DVec2,
    j: &Jacobian,
    max_aniso: u32,
    acc: &mut [f32; 4],
) -> Probes {
    *acc = [0.0; 4];
    let (px, py) = j.lengths(levels[0].width, levels[0].height);
    let p = probes(px, py, max_aniso, levels.len());
    if p.n == 1 {
        trilinear_acc(levels, edges, t, p.lambda, 1.0, acc);
    } else {
        let major = if px > py { j.dx } else { j.dy };
        let wt = 1.0 / p.n as f32;
        for i in 1..=p.n {
            let off = -0.5 + i as f64 / (p.n + 1) as f64;
            trilinear_acc(levels, edges, t + off * major, p.lambda, wt, acc);
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edge::EdgeMode;

    fn ramp(w: usize, h: usize) -> Image {
        Image::from_fn(w, h, 1, |x, y, t| t[0] = (x + 10 * y) as f32)
    }

    #[test]
    fn bilinear_midpoint_and_wrap() {
        let img = ramp(4, 2);
        let e = Edges::both(EdgeMode::Repeat);
        // Halfway between texels (0,0) and (1,0).
        let v = bilinear(&img, e, DVec2::new(1.0 / 4.0, 0.25))[0];
        assert!((v - 0.5).abs() < 1e-6);
        // At u = 0 the repeat mode blends the last and the first column.
        let v = bilinear(&img, e, DVec2::new(0.0, 0.25))[0];
        assert!((v - 1.5).abs() < 1e-6, "{v}");
    }

    #[test]
    fn probes_follow_the_extension() {
        // 4:1 footprint, 16x allowed: 4 probes at log2(8 / 4) = 1.
        let p = probes(8.0, 2.0, 16, 11);
        assert_eq!(p, Probes { n: 4, lambda: 1.0 });
        // Capped at maxAniso.
        let p = probes(64.0, 1.0, 16, 11);
        assert_eq!(p, Probes { n: 16, lambda: 2.0 });
        // Plain trilinear.
        let p = probes(8.0, 2.0, 1, 11);
        assert_eq!(p, Probes { n: 1, lambda: 3.0 });
        // Magnification clamps to 0, far minification to L.
        assert_eq!(probes(0.25, 0.25, 1, 11).lambda, 0.0);
        assert_eq!(probes(1e9, 1e9, 1, 11).lambda, 10.0);
    }
}
