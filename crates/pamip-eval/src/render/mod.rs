//! A software renderer that samples textures exactly as a GPU does, and the supersampled truth
//! (docs/design.md section 7).
//!
//! ```text
//! Mesh + Camera --Frame::new--> Frame (pixel centres: triangle, UV, exact Jacobian)
//! Frame + chain  --render-->    Render (one filtered sample per pixel centre: trilinear or
//!                                       anisotropic, as the GPU)
//! Frame + level 0 --truth-->    Render (mean of bilinear level 0 over S x S stratified samples)
//! ```
//!
//! Colours are working values (linear light for sRGB textures); [`Render::display`] encodes
//! them for the metric. Parallel over pixel rows (rayon).

pub mod camera;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod raster;
pub mod sample;
pub mod scene;

pub use camera::Camera;
pub use raster::{Frame, PixelHit, Samples, UvMap};
pub use sample::{bilinear, filtered, lod, probes, trilinear, Jacobian, Probes};
pub use scene::{Orbit, View};

use rayon::prelude::*;

use crate::color::{linear_to_srgb, ColorSpace};
use crate::edge::Edges;
use crate::image::Image;

/// An image rendered from a [`Frame`]: only the pixels whose centre the mesh covers hold values.
#[derive(Clone, Debug, PartialEq)]
pub struct Render {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    /// `width * height * channels` values; zero where `mask` is false.
    pub color: Vec<f32>,
    /// Whether the pixel's centre covers the mesh.
    pub mask: Vec<bool>,
    /// The level of detail the pixel's probes used (clamped to `[0, L]`), NaN where uncovered
    /// or for the truth.
    pub lod: Vec<f32>,
}

impl Render {
    fn empty(frame: &Frame, channels: usize) -> Render {
        let n = frame.width * frame.height;
        Render {
            width: frame.width,
            height: frame.height,
            channels,
            color: vec![0.0; n * channels],
            mask: frame.mask(),
            lod: vec![f32::NAN; n],
        }
    }

    /// Sets `lod` to the exact level of detail of `frame`'s pixel centres for a chain of
    /// `levels` levels over a `w x h` level 0 and `max_aniso` (for renders, such as the GPU's,
    /// that do not report theirs).
    pub fn set_exact_lod(
        &mut self,
        frame: &Frame,
        w: usize,
        h: usize,
        levels: usize,
        max_aniso: u32,
    ) {
        for hit in &frame.hits {
            let (px, py) = hit.jacobian.lengths(w, h);
            self.lod[hit.pixel as usize] = probes(px, py, max_aniso, levels).lambda as f32;
        }
    }

    /// Covered pixels.
    pub fn pixels(&self) -> usize {
        self.mask.iter().filter(|&&m| m).count()
    }

    /// The mean level of detail over covered pixels (NaN when none or for the truth).
    pub fn mean_lod(&self) -> f64 {
        let (s, n) = self
            .lod
            .iter()
            .zip(&self.mask)
            .filter(|(l, &m)| m && l.is_finite())
            .fold((0.0, 0usize), |(s, n), (l, _)| (s + *l as f64, n + 1));
        if n == 0 {
            f64::NAN
        } else {
            s / n as f64
        }
    }

    /// Display values: colour channels sRGB-encoded when `color` is sRGB (alpha, the last of 2 or
    /// 4 channels, as it is), everything clamped to `[0, 1]`.
    pub fn display(&self, color: ColorSpace) -> Vec<f32> {
        let c = self.channels;
        let alpha = c == 2 || c == 4;
        self.color
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let x = x.clamp(0.0, 1.0);
                if color == ColorSpace::Srgb && !(alpha && i % c == c - 1) {
                    linear_to_srgb(x)
                } else {
                    x
                }
            })
            .collect()
    }
}

/// The test render: one GPU-filtered sample of the chain `levels` at every covered pixel centre,
/// with the exact UV Jacobian; trilinear for `max_aniso <= 1`, else anisotropic.
pub fn render(frame: &Frame, levels: &[Image], edges: Edges, max_aniso: u32) -> Render {
    let c = levels[0].channels.min(sample::MAX_CHANNELS);
    let mut out = Render::empty(frame, c);
    let values: Vec<([f32; 4], f32)> = frame
        .hits
        .par_iter()
        .with_min_len(1024)
        .map(|h| {
            let mut acc = [0.0; 4];
            let p = filtered(levels, edges, h.uv, &h.jacobian, max_aniso, &mut acc);
            (acc, p.lambda as f32)
        })
        .collect();
    for (h, (v, l)) in frame.hits.iter().zip(values) {
        let i = h.pixel as usize;
        out.color[i * c..(i + 1) * c].copy_from_slice(&v[..c]);
        out.lod[i] = l;
    }
    out
}

/// The truth: at every pixel whose centre covers the mesh, the mean of the bilinear level 0
/// over the `s x s` stratified samples of the pixel square that hit the mesh (each on the
/// triangle visible there). A covered pixel none of whose samples hits (a sliver) takes the
/// value at its centre.
pub fn truth(frame: &Frame, level0: &Image, edges: Edges, s: usize) -> Render {
    let c = level0.channels.min(sample::MAX_CHANNELS);
    let s = s.max(1);
    let samples = Samples::Stratified(s);
    let mut out = Render::empty(frame, c);
    let w = frame.width;
    // Row starts in the (row-major) hit list.
    let mut starts = vec![0usize; frame.height + 1];
    for h in &frame.hits {
        starts[h.pixel as usize / w + 1] += 1;
    }
    for r in 0..frame.height {
        starts[r + 1] += starts[r];
    }
    let rows: Vec<Vec<[f32; 4]>> = (0..frame.height)
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(ids, depth), row| {
                let hits = &frame.hits[starts[row]..starts[row + 1]];
                if hits.is_empty() {
                    return Vec::new();
                }
                frame.raster_row(row, samples, ids, depth);
                hits.iter()
                    .map(|h| {
                        let x = h.pixel as usize % w;
                        let mut acc = [0.0f32; 4];
                        let mut n = 0usize;
                        for b in 0..s {
                            for a in 0..s {
                                let id = ids[(x * s + b) * s + a];
                                if id == raster::NONE {
                                    continue;
                                }
                                let p = Frame::sample_position(samples, x, row, a, b);
                                let t = frame.map(id).unwrap().uv(p.x, p.y);
                                sample::bilinear_acc(level0, edges, t, 1.0, &mut acc);
                                n += 1;
                            }
                        }
                        if n == 0 {
                            bilinear(level0, edges, h.uv)
                        } else {
                            acc.map(|v| v / n as f32)
                        }
                    })
                    .collect()
            },
        )
        .collect();
    for (row, vals) in rows.into_iter().enumerate() {
        for (h, v) in frame.hits[starts[row]..starts[row + 1]].iter().zip(vals) {
            let i = h.pixel as usize;
            out.color[i * c..(i + 1) * c].copy_from_slice(&v[..c]);
        }
    }
    out
}
