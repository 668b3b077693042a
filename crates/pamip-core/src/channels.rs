//! Channel semantics around any mip method (docs/design.md section 6): normal maps renormalised
//! after filtering, colour weighted by alpha during filtering (premultiplied) and un-weighted
//! after, and alpha scaled so that the alpha-tested coverage of every level equals level 0's.
//!
//! [`Channels::before`] turns a texture's working values into what the method filters;
//! [`Channels::after`] turns each computed level back into straight working values and puts the
//! original level 0 back, so that level 0 of the output is always the input.
//!
//! ```
//! use pamip_core::channels::{AlphaMode, Channels};
//! use pamip_core::method::MipBuilder;
//! use pamip_core::texture::{BitDepth, StoredFormat, Texture};
//! use pamip_core::{ColorSpace, Edges, Image, Method};
//!
//! // Red opaque texels beside transparent green ones.
//! let mut img = Image::new(2, 1, 4);
//! img.data.copy_from_slice(&[1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0]);
//! let format = StoredFormat { depth: BitDepth::U8, channels: 4 };
//! let mut tex = Texture::from_stored(img, format, ColorSpace::Linear);
//! let channels = Channels { alpha: AlphaMode::Premultiplied, ..Channels::default() };
//! let level0 = channels.before(&mut tex).unwrap();
//! let mut chain = MipBuilder::new(&tex.image, Edges::default()).build(Method::Box).unwrap();
//! channels.after(&mut chain, level0.as_ref(), &tex, Edges::default());
//! // Level 1 is half covered and pure red: the transparent green added no colour.
//! assert_eq!(chain.levels[1].data, vec![1.0, 0.0, 0.0, 0.5]);
//! ```

use rayon::prelude::*;

use crate::chain::MipChain;
use crate::color::ColorSpace;
use crate::edge::Edges;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::texture::{BitDepth, Texture};

/// Below this alpha a filtered texel has no colour of its own (premultiplied mode): it is
/// gutter-filled from its neighbours instead.
pub const MIN_ALPHA: f32 = 1e-6;

/// How alpha enters the filtering.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum AlphaMode {
    /// Alpha is a channel like the others.
    #[default]
    Straight,
    /// Colour is weighted by alpha during filtering and divided by the filtered alpha after,
    /// so transparent texels add no colour. Output stays straight (non-premultiplied) alpha.
    Premultiplied,
}

crate::named_values!(
    AlphaMode,
    "alpha mode",
    Or,
    [Straight = "straight", Premultiplied = "premultiplied"]
);

/// What the channels of a texture mean, for filtering.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Channels {
    /// A tangent-space normal map (`c = (n + 1) / 2` in R, G and B): filtered as stored
    /// (linear) and renormalised per texel after. Two-channel input (X, Y) gets Z rebuilt,
    /// `z = sqrt(1 - x^2 - y^2)`, before filtering, and the chain has three channels.
    pub normal_map: bool,
    pub alpha: AlphaMode,
    /// Alpha-test reference (glTF `alphaCutoff`): every level's alpha is scaled so that the
    /// fraction of texels with `alpha >= REF` (stored values) is level 0's, to within one
    /// texel of the level.
    pub alpha_coverage: Option<f32>,
}

impl Channels {
    /// Refuses settings out of range, whatever the texture ([`Error::Usage`] naming the
    /// option): an alpha-coverage reference outside `[0, 1]`.
    pub fn check(&self) -> Result<()> {
        match self.alpha_coverage {
            Some(r) if !(r.is_finite() && (0.0..=1.0).contains(&r)) => Err(Error::Usage(format!(
                "--alpha-coverage {r}: the reference must be in [0, 1]"
            ))),
            _ => Ok(()),
        }
    }

    /// Whether nothing is done (plain filtering).
    pub fn is_plain(&self) -> bool {
        *self == Channels::default()
    }

    /// Prepares `tex` for filtering: a normal map becomes linear (and gets Z when it has two
    /// channels), colour is premultiplied by alpha. Returns the level 0 the output must have
    /// when the filtered image differs from it (premultiplied), for [`Channels::after`].
    pub fn before(&self, tex: &mut Texture) -> Result<Option<Image>> {
        self.check()?;
        if self.alpha_coverage.is_some() && !tex.format.has_alpha() {
            return Err(Error::Usage(
                "--alpha-coverage needs a texture with alpha (grey-alpha or RGBA)".into(),
            ));
        }
        if self.normal_map {
            if tex.format.channels < 2 {
                return Err(Error::Usage(
                    "a normal map needs two (X, Y) or more channels; this texture has one".into(),
                ));
            }
            if tex.color == ColorSpace::Srgb {
                // Normal maps are data: filter the stored values.
                tex.image = tex.to_stored(&tex.image);
                tex.color = ColorSpace::Linear;
                tex.stored_level0 = None;
            }
            if tex.format.channels == 2 {
                tex.image = rebuild_z(&tex.image);
                tex.format.channels = 3;
            }
        }
        if self.alpha == AlphaMode::Premultiplied && has_alpha(tex) {
            let original = tex.image.clone();
            let ch = tex.image.channels;
            tex.image.data.par_chunks_mut(ch).for_each(|t| {
                let a = t[ch - 1];
                t[..ch - 1].iter_mut().for_each(|c| *c *= a);
            });
            return Ok(Some(original));
        }
        Ok(None)
    }

    /// Finishes a chain built from the texture [`Channels::before`] prepared: level 0 back to
    /// `level0` (when given), then for every level `l >= 1` colour un-premultiplied (texels
    /// whose alpha filtered to zero are filled from their neighbours by push-pull), normals
    /// renormalised, alpha coverage matched.
    pub fn after(&self, chain: &mut MipChain, level0: Option<&Image>, tex: &Texture, edges: Edges) {
        if let Some(l0) = level0 {
            chain.levels[0] = l0.clone();
        }
        let premultiplied = self.alpha == AlphaMode::Premultiplied && has_alpha(tex);
        let (lo, hi) = tex.storable_range();
        let q = quantizer(tex.format.depth);
        let coverage0 = self
            .alpha_coverage
            .filter(|_| has_alpha(tex))
            .map(|r| (r, coverage(&chain.levels[0], r, q)));
        for level in chain.levels.iter_mut().skip(1) {
            if premultiplied {
                unpremultiply(level, lo, hi, edges);
            }
            if self.normal_map {
                renormalize(level);
            }
            if let Some((r, c0)) = coverage0 {
                match_coverage(level, r, c0, q);
            }
        }
    }
}

fn has_alpha(tex: &Texture) -> bool {
    tex.format.has_alpha() && tex.image.channels == tex.format.channels
}

/// The stored value a working alpha becomes (alpha is never sRGB-encoded).
pub fn quantizer(depth: BitDepth) -> fn(f32) -> f32 {
    match depth {
        BitDepth::U8 => |x| (x.clamp(0.0, 1.0) * 255.0).round() / 255.0,
        BitDepth::U16 => |x| (x.clamp(0.0, 1.0) * 65535.0).round() / 65535.0,
        BitDepth::F32 => |x| x,
    }
}

/// Fraction of texels whose stored alpha is at least `reference` (what an alpha test with
/// glTF's `alphaCutoff = reference` keeps).
pub fn coverage(level: &Image, reference: f32, q: fn(f32) -> f32) -> f64 {
    let ch = level.channels;
    let n = level
        .data
        .chunks_exact(ch)
        .filter(|t| q(t[ch - 1]) >= reference)
        .count();
    n as f64 / level.texels().max(1) as f64
}

/// `(x, y)` to `(x, y, sqrt(1 - x^2 - y^2))`, all as `(n + 1) / 2`.
fn rebuild_z(img: &Image) -> Image {
    let mut out = Image::new(img.width, img.height, 3);
    for (o, t) in out.data.chunks_exact_mut(3).zip(img.data.chunks_exact(2)) {
        let (x, y) = (2.0 * t[0] - 1.0, 2.0 * t[1] - 1.0);
        let z = (1.0 - x * x - y * y).max(0.0).sqrt();
        o.copy_from_slice(&[t[0], t[1], 0.5 * (z + 1.0)]);
    }
    out
}

/// Each texel's `n = 2c - 1` (R, G, B) scaled to unit length; a vector that filtered to
/// (almost) nothing becomes `+Z`.
pub fn renormalize(level: &mut Image) {
    let ch = level.channels;
    if ch < 3 {
        return;
    }
    level.data.par_chunks_mut(ch).for_each(|t| {
        let n = [2.0 * t[0] - 1.0, 2.0 * t[1] - 1.0, 2.0 * t[2] - 1.0];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let n = if len > 1e-6 {
            n.map(|x| x / len)
        } else {
            [0.0, 0.0, 1.0]
        };
        for k in 0..3 {
            t[k] = 0.5 * (n[k] + 1.0);
        }
    });
}

/// Colour divided by alpha; texels with alpha below [`MIN_ALPHA`] take the colour of their
/// neighbours by push-pull (their alpha stays as filtered).
fn unpremultiply(level: &mut Image, lo: f32, hi: f32, edges: Edges) {
    let ch = level.channels;
    let used: Vec<bool> = level
        .data
        .chunks_exact(ch)
        .map(|t| t[ch - 1] >= MIN_ALPHA)
        .collect();
    // In f64 and within f32's range: a wild float alpha (tiny beside huge colours) never
    // turns a finite texel into an infinite one.
    let (lo, hi) = (lo.max(-f32::MAX), hi.min(f32::MAX));
    level.data.par_chunks_mut(ch).for_each(|t| {
        let a = t[ch - 1];
        if a >= MIN_ALPHA {
            t[..ch - 1].iter_mut().for_each(|c| {
                *c = (f64::from(*c) / f64::from(a)).clamp(f64::from(lo), f64::from(hi)) as f32
            });
        }
    });
    if used.iter().all(|&u| u) || !used.iter().any(|&u| u) {
        return;
    }
    let mut colour = Image::new(level.width, level.height, ch - 1);
    for (c, t) in colour
        .data
        .chunks_exact_mut(ch - 1)
        .zip(level.data.chunks_exact(ch))
    {
        c.copy_from_slice(&t[..ch - 1]);
    }
    crate::fill::push_pull(&mut colour, &used, edges);
    for (c, t) in colour
        .data
        .chunks_exact(ch - 1)
        .zip(level.data.chunks_exact_mut(ch))
    {
        t[..ch - 1].copy_from_slice(c);
    }
}

/// Scales the level's alpha by the factor that makes its coverage (see [`coverage`]) closest
/// to `target` (a fraction), so that the count of texels at or above `reference` becomes
/// `round(target * texels)`; where texels of equal alpha make that count unreachable by a
/// scale, the few texels nearest the reference are moved across it.
fn match_coverage(level: &mut Image, reference: f32, target: f64, q: fn(f32) -> f32) {
    let ch = level.channels;
    let n = level.texels();
    let want = (target * n as f64).round() as usize;
    // The least working value that is stored at or above the reference.
    let t = threshold(reference, q);
    let Some(t) = t else { return };
    // Texel i counts once s * alpha_i >= t: s_i = t / alpha_i.
    let mut s: Vec<f32> = level
        .data
        .chunks_exact(ch)
        .map(|x| x[ch - 1])
        .filter(|&a| a > 0.0)
        .map(|a| t / a)
        .collect();
    s.sort_by(f32::total_cmp);
    let count_in = |level: &Image, scale: f32| {
        level
            .data
            .chunks_exact(ch)
            .filter(|x| q((x[ch - 1] * scale).min(1.0)) >= reference)
            .count()
    };
    let count = |scale: f32| count_in(level, scale);
    let up = |x: f32| x * (1.0 + 4.0 * f32::EPSILON);
    let down = |x: f32| x * (1.0 - 4.0 * f32::EPSILON);
    let scale = if s.is_empty() {
        return;
    } else if want == 0 {
        down(s[0]) * 0.5
    } else if want >= s.len() {
        up(s[s.len() - 1])
    } else {
        let (a, b) = (s[want - 1], s[want]);
        if a < b {
            let mid = 0.5 * (a + b);
            if count(mid) == want {
                mid
            } else {
                up(a)
            }
        } else {
            // A tie at the boundary: the closer of just below and just above the group.
            let below = down(a);
            let above = up(a);
            let (cb, ca) = (count(below), count(above));
            if want.abs_diff(cb) <= ca.abs_diff(want) {
                below
            } else {
                above
            }
        }
    };
    // Only positive alphas move (a negative or zero one stays below the reference whatever
    // the scale), so that a huge scale (a tiny alpha's `t / a`) never turns one infinite.
    level.data.par_chunks_mut(ch).for_each(|x| {
        if x[ch - 1] > 0.0 {
            x[ch - 1] = (x[ch - 1] * scale).min(1.0);
        }
    });
    // Texels of equal alpha at the boundary can make `want` unreachable by scaling alone:
    // move the texels nearest the reference across it, one quantisation step each.
    let now = count_in(level, 1.0);
    if now == want {
        return;
    }
    let below = last_below(t, q);
    let mut alphas: Vec<(f32, usize)> = level
        .data
        .chunks_exact(ch)
        .enumerate()
        .map(|(i, x)| (x[ch - 1], i))
        .collect();
    if now < want {
        // Raise the highest texels below the reference (never a fully transparent one).
        alphas.retain(|&(a, _)| a > 0.0 && q(a) < reference);
        alphas.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        for &(_, i) in alphas.iter().take(want - now) {
            level.data[i * ch + ch - 1] = t;
        }
    } else {
        // Lower the lowest texels at or above it.
        alphas.retain(|&(a, _)| q(a) >= reference);
        alphas.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        for &(_, i) in alphas.iter().take(now - want) {
            level.data[i * ch + ch - 1] = below;
        }
    }
}

/// The greatest value below `t` that is stored below the reference (`t` from [`threshold`]).
fn last_below(t: f32, q: fn(f32) -> f32) -> f32 {
    let (lo, _) = bisect(t, q(t), q);
    q(lo).min(lo)
}

/// The least value `x` in `[0, 1]` with `q(x) >= reference`, if any.
fn threshold(reference: f32, q: fn(f32) -> f32) -> Option<f32> {
    if q(1.0) < reference {
        return None;
    }
    if q(0.0) >= reference {
        return Some(0.0);
    }
    Some(bisect(1.0, reference, q).1)
}

/// `[lo, hi]` inside `[0, top]` after 60 halvings, with `q(lo) < reference <= q(hi)` where the
/// ends of `[0, top]` are on those sides.
fn bisect(top: f32, reference: f32, q: fn(f32) -> f32) -> (f32, f32) {
    let (mut lo, mut hi) = (0.0f32, top);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if q(mid) >= reference {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renormalised_to_unit_length() {
        let mut img = Image::filled(1, 1, &[0.75, 0.5, 0.5]);
        renormalize(&mut img);
        assert!((img.data[0] - 1.0).abs() < 1e-6 && (img.data[2] - 0.5).abs() < 1e-6);
        let mut zero = Image::filled(1, 1, &[0.5, 0.5, 0.5, 0.3]);
        renormalize(&mut zero);
        assert_eq!(zero.data, vec![0.5, 0.5, 1.0, 0.3]);
    }

    #[test]
    fn z_rebuilt_from_x_and_y() {
        let img = Image::filled(1, 1, &[0.5, 0.5]);
        assert_eq!(rebuild_z(&img).data, vec![0.5, 0.5, 1.0]);
        let tilted = Image::filled(1, 1, &[1.0, 0.5]);
        assert!((rebuild_z(&tilted).data[2] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn threshold_of_8_bit_storage() {
        let q = quantizer(BitDepth::U8);
        let t = threshold(0.5, q).unwrap();
        assert!(q(t) >= 0.5 && q(t - 1e-4) < 0.5);
        assert_eq!(threshold(0.5, quantizer(BitDepth::F32)), Some(0.5));
    }

    #[test]
    fn coverage_matched_exactly_without_ties() {
        let mut img = Image::new(16, 1, 2);
        for i in 0..16 {
            img.data[2 * i + 1] = i as f32 / 20.0;
        }
        let q = quantizer(BitDepth::F32);
        match_coverage(&mut img, 0.5, 0.25, q);
        assert_eq!(coverage(&img, 0.5, q), 0.25);
    }
}
