//! Overshoot (issue 19, part 2): how far a chain's levels leave what level 0 holds under each
//! texel's hat ([`crate::measure::local_range`]), on the texels the surface reaches, in
//! 8-bit steps of the stored values.
//!
//! For every level `l >= 1` of a chain as shipped (stored values, after gutter compaction and
//! quantisation), each texel the surface touches (its own square holds a level-0 texel with
//! surface) is compared with the minimum and maximum of the level-0 texels with surface under
//! its hat (stored values; both are the same texels in linear light, since the sRGB encoding
//! is monotone) in every channel; its excess is the largest distance beyond that range, times
//! 255. (Texels whose hat meets the surface but whose square does not hold gutter colours in
//! the methods that fill gutters by push-pull; they are not counted.) A filter with non-negative weights over the
//! surface under the hat has none; least-squares fits ring past it where the hat meets the
//! surface in a sliver.

use serde::Serialize;

use crate::edge::Edges;
use crate::image::Image;
use crate::measure::local_range;
use crate::texture::Texture;

/// Excess thresholds counted, 8-bit steps.
pub const STEPS: [f64; 3] = [4.0, 16.0, 64.0];

/// The target: no surface texel beyond its range by more than 16 steps, at most
/// 0.1% of them by more than 4.
pub const TARGET_MAX_STEPS: f64 = 16.0;
pub const TARGET_FRACTION_ABOVE_4: f64 = 0.001;

/// One level's overshoot.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct LevelOvershoot {
    pub level: usize,
    /// Texels whose square holds level-0 texels with surface.
    pub texels: usize,
    /// Of those, how many are beyond their range by more than 4, 16 and 64 steps.
    pub above_4: usize,
    pub above_16: usize,
    pub above_64: usize,
    /// The largest excess, steps.
    pub max_steps: f64,
}

/// One chain's overshoot, per level `1..L`.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Overshoot {
    pub method: String,
    pub levels: Vec<LevelOvershoot>,
}

impl Overshoot {
    /// The largest excess over every level.
    pub fn max_steps(&self) -> f64 {
        self.levels.iter().map(|l| l.max_steps).fold(0.0, f64::max)
    }

    /// The largest fraction of a level's texels beyond their range by more than `STEPS[k]`.
    pub fn worst_fraction(&self, k: usize) -> f64 {
        self.levels
            .iter()
            .map(|l| {
                let n = [l.above_4, l.above_16, l.above_64][k];
                n as f64 / l.texels.max(1) as f64
            })
            .fold(0.0, f64::max)
    }

    /// Whether every level meets the target.
    pub fn meets_target(&self) -> bool {
        self.max_steps() <= TARGET_MAX_STEPS && self.worst_fraction(0) <= TARGET_FRACTION_ABOVE_4
    }
}

/// The overshoot of a chain `levels` (working values, as shipped: [`super::as_stored`]) of
/// `texture` over the surface `areas` (per level-0 texel).
pub fn overshoot(
    method: &str,
    texture: &Texture,
    levels: &[Image],
    areas: &[f64],
    edges: Edges,
) -> Overshoot {
    let stored0 = texture.to_stored(&levels[0]);
    let (w, h) = (stored0.width, stored0.height);
    let out = (1..levels.len())
        .map(|l| {
            let r = local_range(&stored0, areas, edges, l);
            let covered = covered(areas, w, h, r.width, r.height);
            let s = texture.to_stored(&levels[l]);
            let ch = s.channels;
            let mut lo = LevelOvershoot {
                level: l,
                texels: 0,
                above_4: 0,
                above_16: 0,
                above_64: 0,
                max_steps: 0.0,
            };
            for (j, &used) in r.used.iter().enumerate() {
                if !(used && covered[j]) {
                    continue;
                }
                lo.texels += 1;
                let mut e: f64 = 0.0;
                for k in 0..ch {
                    let v = f64::from(s.data[j * ch + k]);
                    let (a, b) = (f64::from(r.lo[j * ch + k]), f64::from(r.hi[j * ch + k]));
                    e = e.max((a - v) * 255.0).max((v - b) * 255.0);
                }
                // Stored values are whole steps: a rounding residue is no excess.
                let e = (e - 1e-3).max(0.0);
                lo.above_4 += usize::from(e > STEPS[0]);
                lo.above_16 += usize::from(e > STEPS[1]);
                lo.above_64 += usize::from(e > STEPS[2]);
                lo.max_steps = lo.max_steps.max(e.round());
            }
            lo
        })
        .collect();
    Overshoot {
        method: method.to_string(),
        levels: out,
    }
}

/// Per texel of a `lw x lh` level: whether its square holds a level-0 texel with surface (the
/// level-0 texels `[floor(i s), ceil((i + 1) s))` along each axis, `s = w / lw`).
fn covered(areas: &[f64], w: usize, h: usize, lw: usize, lh: usize) -> Vec<bool> {
    let span = |n0: usize, nl: usize, j: usize| {
        let s = n0 as f64 / nl as f64;
        let a = (j as f64 * s).floor() as usize;
        let b = (((j + 1) as f64 * s).ceil() as usize).min(n0);
        a..b.max(a + 1).min(n0)
    };
    let mut out = vec![false; lw * lh];
    for j in 0..lh {
        for i in 0..lw {
            out[j * lw + i] =
                span(h, lh, j).any(|y| span(w, lw, i).any(|x| areas[y * w + x] > 0.0));
        }
    }
    out
}
