//! Side-by-side PNGs: the truth and every method's render in the top row, each render's error
//! heat map below it (the colour bar of the heat maps under the truth).
//!
//! Tiles are cropped to the pixels the mesh covers (plus a 2-pixel margin) and enlarged by an
//! integer factor, nearest neighbour, until the larger side is at least [`MIN_TILE`] pixels, so
//! distant renders show their pixels. Uncovered pixels are grey. The heat maps show the per-pixel
//! RMS over the colour channels of the display-value error, on a scale shared by the strip's
//! methods (a round number above the largest method's 99th percentile), dark purple (0) to
//! yellow (scale and above).

use crate::error::Result;
use crate::render::Render;
use crate::texture::{BitDepth, StoredFormat};

/// The smallest tile side after enlarging.
pub const MIN_TILE: usize = 160;
/// Pixels between tiles.
pub const GAP: usize = 4;

/// What one strip holds, for the HTML page.
#[derive(Clone, Debug, PartialEq)]
pub struct Strip {
    pub view: String,
    pub distance: f64,
    /// Relative to the output directory.
    pub file: String,
    pub tile_width: usize,
    pub tile_height: usize,
    /// Enlargement factor of the tiles.
    pub scale: usize,
    /// `"truth"`, then the methods, left to right.
    pub columns: Vec<String>,
    /// Error at which the heat map saturates.
    pub heat_scale: f64,
}

/// Inferno-like colour map, `x` in `[0, 1]`.
pub fn heat_color(x: f64) -> [f32; 3] {
    const STOPS: [[f64; 3]; 6] = [
        [0.0, 0.0, 0.016],
        [0.258, 0.039, 0.408],
        [0.576, 0.149, 0.404],
        [0.867, 0.317, 0.227],
        [0.988, 0.647, 0.039],
        [0.988, 1.0, 0.643],
    ];
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let f = x * (STOPS.len() - 1) as f64;
    let i = (f.floor() as usize).min(STOPS.len() - 2);
    let t = f - i as f64;
    [0, 1, 2].map(|k| (STOPS[i][k] + (STOPS[i + 1][k] - STOPS[i][k]) * t) as f32)
}

fn nice_ceil(x: f64) -> f64 {
    for s in [0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5] {
        if x <= s {
            return s;
        }
    }
    1.0
}

/// Per-pixel error (RMS over colour channels of display values), NaN where not compared.
fn pixel_errors(test: &Render, dtest: &[f32], truth: &Render, dtruth: &[f32]) -> Vec<f32> {
    let c = truth.channels;
    let colour = if c == 2 || c == 4 { c - 1 } else { c };
    (0..truth.mask.len())
        .map(|p| {
            if !(truth.mask[p] && test.mask[p]) {
                return f32::NAN;
            }
            let s: f32 = (0..colour)
                .map(|k| {
                    let d = dtest[p * c + k] - dtruth[p * c + k];
                    d * d
                })
                .sum();
            (s / colour as f32).sqrt()
        })
        .collect()
}

/// The strip of `view` at `distance`, relative to the output directory:
/// `images/<view>_d<distance>.png` (known before any render, so that it can be planned).
pub fn file_name(view: &str, distance: f64) -> String {
    format!("images/{view}_d{distance}.png")
}

/// The strip of one view at one distance, as PNG bytes (for [`file_name`]), and what it holds.
pub fn strip(
    view: &str,
    distance: f64,
    truth: &Render,
    dtruth: &[f32],
    renders: &[(String, Render, Vec<f32>)],
) -> Result<(Strip, Vec<u8>)> {
    let (w, h) = (truth.width, truth.height);
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for (p, _) in truth.mask.iter().enumerate().filter(|(_, &m)| m) {
        let (x, y) = (p % w, p / w);
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x + 1);
        y1 = y1.max(y + 1);
    }
    if x1 <= x0 {
        (x0, y0, x1, y1) = (0, 0, w, h);
    }
    let (x0, y0) = (x0.saturating_sub(2), y0.saturating_sub(2));
    let (x1, y1) = ((x1 + 2).min(w), (y1 + 2).min(h));
    let (cw, ch) = (x1 - x0, y1 - y0);
    let scale = MIN_TILE.div_ceil(cw.max(ch)).clamp(1, 32);
    let (tw, th) = (cw * scale, ch * scale);
    let cols = 1 + renders.len();
    let (iw, ih) = (cols * tw + (cols - 1) * GAP, 2 * th + GAP);
    let mut img = crate::image::Image::filled(iw, ih, &[1.0, 1.0, 1.0]);

    let errs: Vec<Vec<f32>> = renders
        .iter()
        .map(|(_, r, d)| pixel_errors(r, d, truth, dtruth))
        .collect();
    let p99 = errs
        .iter()
        .map(|e| {
            let mut v: Vec<f32> = e.iter().cloned().filter(|x| x.is_finite()).collect();
            if v.is_empty() {
                return 0.0;
            }
            let k = ((v.len() - 1) as f64 * 0.99) as usize;
            let (_, x, _) = v.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
            *x as f64
        })
        .fold(0.0, f64::max);
    let heat_scale = nice_ceil(p99);

    let c = truth.channels;
    let rgb = |d: &[f32], p: usize| -> [f32; 3] {
        if c >= 3 {
            [d[p * c], d[p * c + 1], d[p * c + 2]]
        } else {
            [d[p * c]; 3]
        }
    };
    let mut tile = |col: usize, row: usize, f: &dyn Fn(usize, usize) -> [f32; 3]| {
        let ox = col * (tw + GAP);
        let oy = row * (th + GAP);
        for ty in 0..th {
            for tx in 0..tw {
                let v = f(tx, ty);
                img.texel_mut(ox + tx, oy + ty).copy_from_slice(&v);
            }
        }
    };
    let at = |tx: usize, ty: usize| (y0 + ty / scale) * w + (x0 + tx / scale);
    const BACK: [f32; 3] = [0.5, 0.5, 0.5];
    tile(0, 0, &|tx, ty| {
        let p = at(tx, ty);
        if truth.mask[p] {
            rgb(dtruth, p)
        } else {
            BACK
        }
    });
    // The colour bar: left to right 0 .. heat_scale, with tick rows at quarters.
    tile(0, 1, &|tx, ty| {
        let x = tx as f64 / (tw.max(2) - 1) as f64;
        let band = ty > th / 3 && ty < 2 * th / 3;
        let tick = ((x * 4.0).fract() < 4.0 / tw as f64) && ty > 2 * th / 3 && ty < 3 * th / 4;
        if band {
            heat_color(x)
        } else if tick {
            [0.0; 3]
        } else {
            [1.0; 3]
        }
    });
    for (k, (_, r, d)) in renders.iter().enumerate() {
        tile(1 + k, 0, &|tx, ty| {
            let p = at(tx, ty);
            if r.mask[p] {
                rgb(d, p)
            } else {
                BACK
            }
        });
        let e = &errs[k];
        tile(1 + k, 1, &|tx, ty| {
            let v = e[at(tx, ty)];
            if v.is_finite() {
                heat_color(v as f64 / heat_scale)
            } else {
                [0.12; 3]
            }
        });
    }
    let png = crate::write::encode_png(
        &img,
        StoredFormat {
            depth: BitDepth::U8,
            channels: 3,
        },
    )?;
    let mut columns = vec!["truth".to_string()];
    columns.extend(renders.iter().map(|r| r.0.clone()));
    let strip = Strip {
        view: view.to_string(),
        distance,
        file: file_name(view, distance),
        tile_width: tw,
        tile_height: th,
        scale,
        columns,
        heat_scale,
    };
    Ok((strip, png))
}
