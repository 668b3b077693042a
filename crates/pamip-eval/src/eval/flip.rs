//! FLIP (Andersson, Nilsson, Akenine-Möller, Oskarsson, Åström and Fairchild, "FLIP: A
//! Difference Evaluator for Alternating Images", HPG 2020): NVIDIA's perceptual difference of
//! two LDR images, per pixel in `[0, 1]`, computed by NVIDIA's own C++ implementation through
//! the `nv-flip` crate (its bindings build the reference source, `FLIP.h` of
//! `NVlabs/flip`). Speckles and ringing that RMSE averages away stand out in it: its colour
//! pipeline is a CSF-filtered perceptual colour difference, its feature pipeline detects edges
//! and points that one image has and the other lacks.
//!
//! A render is compared on its display values (sRGB-encoded, as FLIP's LDR mode expects),
//! quantised to 8 bits (half a step, `0.002`, below anything FLIP reports). Pixels that the
//! truth does not cover are black in both images, so that the silhouette is the same edge in
//! both; the mean runs over the pixels the metric of section 7 compares (covered by both). The
//! images are cropped to those pixels' bounding box plus [`MARGIN`] pixels of the black
//! surround: FLIP's filters are narrower than that at [`PIXELS_PER_DEGREE`], so the crop
//! changes no value inside (test `cropping_changes_nothing`) and a distant view costs what
//! its few pixels cost. Grey renders are compared as grey RGB; alpha is left out.

use crate::render::Render;

/// The viewing condition: NVIDIA's default, a 0.7 m wide 4K monitor seen from 0.7 m.
pub const PIXELS_PER_DEGREE: f32 = nv_flip::DEFAULT_PIXELS_PER_DEGREE;

/// Black surround kept around the compared pixels (FLIP's widest filter at 67 pixels per
/// degree has a radius of 15 pixels).
pub const MARGIN: usize = 32;

/// The sum of FLIP over the pixels both renders cover, and their count (`display_*`: the
/// [`Render::display`] values).
pub fn flip_sum(
    test: &Render,
    truth: &Render,
    display_test: &[f32],
    display_truth: &[f32],
) -> (f64, usize) {
    let (w, h) = (truth.width, truth.height);
    let both = |p: usize| truth.mask[p] && test.mask[p];
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for y in 0..h {
        for x in 0..w {
            if both(y * w + x) {
                (x0, y0) = (x0.min(x), y0.min(y));
                (x1, y1) = (x1.max(x + 1), y1.max(y + 1));
            }
        }
    }
    if x0 == usize::MAX {
        return (0.0, 0);
    }
    let (x0, y0) = (x0.saturating_sub(MARGIN), y0.saturating_sub(MARGIN));
    let (x1, y1) = ((x1 + MARGIN).min(w), (y1 + MARGIN).min(h));
    let (cw, chh) = (x1 - x0, y1 - y0);
    let c = truth.channels;
    let colour = if c == 2 || c == 4 { c - 1 } else { c };
    let rgb = |display: &[f32], p: usize, covered: bool| -> [u8; 3] {
        if !covered {
            return [0; 3];
        }
        let q = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        if colour >= 3 {
            [
                q(display[p * c]),
                q(display[p * c + 1]),
                q(display[p * c + 2]),
            ]
        } else {
            [q(display[p * c]); 3]
        }
    };
    let mut a = Vec::with_capacity(cw * chh * 3);
    let mut b = Vec::with_capacity(cw * chh * 3);
    for y in y0..y1 {
        for x in x0..x1 {
            let p = y * w + x;
            // Where only one render covers the pixel, both show the truth there (it is not
            // compared, but its neighbours' filters see it).
            let t = rgb(display_truth, p, truth.mask[p]);
            let s = if test.mask[p] {
                rgb(display_test, p, truth.mask[p])
            } else {
                t
            };
            a.extend_from_slice(&t);
            b.extend_from_slice(&s);
        }
    }
    let reference = nv_flip::FlipImageRgb8::with_data(cw as u32, chh as u32, &a);
    let image = nv_flip::FlipImageRgb8::with_data(cw as u32, chh as u32, &b);
    let map = nv_flip::flip(reference, image, PIXELS_PER_DEGREE).to_vec();
    let (mut sum, mut n) = (0.0f64, 0usize);
    for y in y0..y1 {
        for x in x0..x1 {
            if both(y * w + x) {
                sum += f64::from(map[(y - y0) * cw + (x - x0)]);
                n += 1;
            }
        }
    }
    (sum, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn render(w: usize, h: usize, f: impl Fn(usize, usize) -> Option<[f32; 3]>) -> Render {
        let mut r = Render {
            width: w,
            height: h,
            channels: 3,
            color: vec![0.0; w * h * 3],
            mask: vec![false; w * h],
            lod: vec![0.0; w * h],
        };
        for y in 0..h {
            for x in 0..w {
                if let Some(v) = f(x, y) {
                    r.mask[y * w + x] = true;
                    r.color[(y * w + x) * 3..(y * w + x + 1) * 3].copy_from_slice(&v);
                }
            }
        }
        r
    }

    /// A small object in a large frame: the crop gives the same FLIP as the whole frame (the
    /// whole-frame value computed with no crop), and identical images give 0.
    #[test]
    fn cropping_changes_nothing() {
        let (w, h) = (200, 160);
        let disk = |x: usize, y: usize, dx: f32| {
            let (fx, fy) = (x as f32 - 90.0, y as f32 - 70.0);
            (fx * fx + fy * fy < 400.0).then(|| {
                let s = ((x * 7 + y * 3) % 11) as f32 / 10.0;
                [s, (0.5 + dx * (x % 3) as f32).min(1.0), 1.0 - s]
            })
        };
        let truth = render(w, h, |x, y| disk(x, y, 0.0));
        let test = render(w, h, |x, y| disk(x, y, 0.1));
        let (dt, ds) = (truth.color.clone(), test.color.clone());
        let (sum, n) = flip_sum(&test, &truth, &ds, &dt);
        assert!(n > 1000 && sum > 0.0);
        // Without a crop.
        let q = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        let a: Vec<u8> = dt.iter().map(|&v| q(v)).collect();
        let b: Vec<u8> = ds.iter().map(|&v| q(v)).collect();
        let map = nv_flip::flip(
            nv_flip::FlipImageRgb8::with_data(w as u32, h as u32, &a),
            nv_flip::FlipImageRgb8::with_data(w as u32, h as u32, &b),
            PIXELS_PER_DEGREE,
        )
        .to_vec();
        let full: f64 = (0..w * h)
            .filter(|&p| truth.mask[p])
            .map(|p| f64::from(map[p]))
            .sum();
        assert!((sum - full).abs() <= 1e-6 * full, "{sum} vs {full}");
        let (same, _) = flip_sum(&truth, &truth, &dt, &dt);
        assert_eq!(same, 0.0);
    }
}
