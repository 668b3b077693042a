//! Channels done right around every method: premultiplied alpha leaves no fringe, alpha
//! coverage is held at every level, normal maps come out unit length (Z rebuilt from X, Y).

use crate::common;

use glam::DVec2;
use pamip::channels::{coverage, quantizer, AlphaMode, Channels};
use pamip::method::MipBuilder;
use pamip::texture::{BitDepth, StoredFormat, Texture};
use pamip::{ColorSpace, Edges, Image, Mesh, Method, SurfaceMeasure};

const N: usize = 64;

/// One square covering the whole texture (every texel carries surface), two triangles.
fn square() -> Mesh {
    Mesh {
        triangles: common::chart(DVec2::ZERO, DVec2::ONE, 1.0, 1.0, 1, 0.0, 0.0),
    }
}

/// Builds `method`'s chain of `tex` with `channels` applied, as the pipeline does.
fn chain(mut tex: Texture, channels: Channels, method: Method) -> (Texture, Vec<Image>) {
    let edges = Edges::default();
    let level0 = channels.before(&mut tex).unwrap();
    let measure = SurfaceMeasure::new(&square(), N, N, edges);
    let mut c = MipBuilder::new(&tex.image, edges)
        .with_measure(&measure)
        .build(method)
        .unwrap();
    channels.after(&mut c, level0.as_ref(), &tex, edges);
    let stored = c.levels.iter().map(|l| tex.to_stored(l)).collect();
    (tex, stored)
}

/// An opaque red disc on transparent green (8-bit sRGB RGBA), with an antialiased rim.
fn red_disc() -> Texture {
    let mut img = Image::new(N, N, 4);
    for y in 0..N {
        for x in 0..N {
            let d = ((x as f32 + 0.5 - 29.3).powi(2) + (y as f32 + 0.5 - 33.1).powi(2)).sqrt();
            let a = (21.0 - d).clamp(0.0, 1.0);
            let t = if a > 0.0 {
                [1.0, 0.0, 0.0, a]
            } else {
                [0.0, 1.0, 0.0, 0.0]
            };
            img.texel_mut(x, y).copy_from_slice(&t);
        }
    }
    let format = StoredFormat {
        depth: BitDepth::U8,
        channels: 4,
    };
    Texture::from_stored(img, format, ColorSpace::Srgb)
}

#[test]
fn premultiplied_red_disc_on_transparent_green_has_no_fringe() {
    for method in [
        Method::Box,
        Method::Lanczos3,
        Method::PamBox,
        Method::PamTent,
    ] {
        let premultiplied = Channels {
            alpha: AlphaMode::Premultiplied,
            ..Channels::default()
        };
        let (_, levels) = chain(red_disc(), premultiplied, method);
        assert_eq!(
            levels[0],
            red_disc().image.clone().tap_stored(),
            "{method}: level 0 changed"
        );
        for (l, level) in levels.iter().enumerate().skip(1) {
            for t in level.data.chunks_exact(4) {
                // Every texel, covered or not: red, neither darker nor tinted green.
                assert!(
                    t[0] > 0.99 && t[1] < 0.01 && t[2] < 0.01,
                    "{method} level {l}: texel {t:?} has a fringe"
                );
            }
        }
        // Straight alpha lets the transparent green in (so the test can tell).
        let (_, straight) = chain(red_disc(), Channels::default(), method);
        let greenest = straight[2]
            .data
            .chunks_exact(4)
            .filter(|t| t[3] > 0.05)
            .map(|t| t[1])
            .fold(0.0f32, f32::max);
        assert!(
            greenest > 0.3,
            "{method}: straight filtering shows no fringe ({greenest})"
        );
    }
}

trait TapStored {
    fn tap_stored(self) -> Image;
}
impl TapStored for Image {
    /// The stored values of level 0 (sRGB-encoded again).
    fn tap_stored(self) -> Image {
        let t = red_disc();
        t.to_stored(&self)
    }
}

/// Foliage-like alpha: soft-edged leaves of several sizes on an empty background.
fn foliage(depth: BitDepth) -> Texture {
    let mut img = Image::new(N, N, 4);
    let leaves = [
        (10.0, 12.0, 6.0),
        (40.0, 20.0, 9.0),
        (25.0, 45.0, 4.0),
        (52.0, 50.0, 7.0),
        (8.0, 55.0, 3.0),
    ];
    for y in 0..N {
        for x in 0..N {
            let mut a: f32 = 0.0;
            for (cx, cy, r) in leaves {
                let d = ((x as f32 - cx).powi(2) + (y as f32 - cy).powi(2)).sqrt();
                a = a.max(((r - d) / 3.0 + 0.5).clamp(0.0, 1.0));
            }
            img.texel_mut(x, y).copy_from_slice(&[0.1, 0.6, 0.1, a]);
        }
    }
    let format = StoredFormat { depth, channels: 4 };
    let q = quantizer(depth);
    img.data.iter_mut().for_each(|v| *v = q(*v));
    Texture::from_stored(img, format, ColorSpace::Srgb)
}

#[test]
fn alpha_coverage_is_held_to_one_texel_at_every_level() {
    for depth in [BitDepth::U8, BitDepth::F32] {
        for reference in [0.3f32, 0.5, 0.8] {
            let q = quantizer(depth);
            let held = Channels {
                alpha_coverage: Some(reference),
                ..Channels::default()
            };
            let (_, levels) = chain(foliage(depth), held, Method::PamBox);
            let c0 = coverage(&levels[0], reference, q);
            assert!(c0 > 0.05, "test texture too empty");
            for (l, level) in levels.iter().enumerate().skip(1) {
                let c = coverage(level, reference, q);
                let share = 1.0 / level.texels() as f64;
                assert!(
                    (c - c0).abs() <= share + 1e-12,
                    "{depth:?} ref {reference} level {l}: coverage {c}, level 0 {c0} (one texel: {share})"
                );
            }
            // Without it, coverage drifts by more than a texel at some level.
            let (_, plain) = chain(foliage(depth), Channels::default(), Method::PamBox);
            let drift = plain[1..5]
                .iter()
                .map(|lv| (coverage(lv, reference, q) - c0).abs() * lv.texels() as f64)
                .fold(0.0, f64::max);
            assert!(
                drift > 1.0,
                "{depth:?} ref {reference}: plain filtering keeps coverage anyway"
            );
        }
    }
}

#[test]
fn two_channel_normal_maps_get_z_and_unit_length() {
    // X, Y of a bumpy field, as stored by two-channel (BC5-style) normal maps.
    let mut img = Image::new(N, N, 2);
    for y in 0..N {
        for x in 0..N {
            let (u, v) = (x as f32 / N as f32, y as f32 / N as f32);
            let n = [0.6 * (20.0 * u).sin(), 0.6 * (17.0 * v).cos()];
            img.texel_mut(x, y)
                .copy_from_slice(&[0.5 * (n[0] + 1.0), 0.5 * (n[1] + 1.0)]);
        }
    }
    let format = StoredFormat {
        depth: BitDepth::U8,
        channels: 2,
    };
    // Loaded as 8-bit data would be by default (sRGB): a normal map is filtered as stored.
    let tex = Texture::from_stored(img.clone(), format, ColorSpace::Srgb);
    let normal = Channels {
        normal_map: true,
        ..Channels::default()
    };
    let (tex, levels) = chain(tex, normal, Method::PamTent);
    assert_eq!(tex.format.channels, 3);
    assert_eq!(tex.color, ColorSpace::Linear);
    for (l, level) in levels.iter().enumerate() {
        assert_eq!(level.channels, 3);
        for (i, t) in level.data.chunks_exact(3).enumerate() {
            let n: Vec<f32> = t.iter().map(|c| 2.0 * c - 1.0).collect();
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-3, "level {l} texel {i}: |n| = {len}");
            assert!(n[2] >= 0.0, "level {l}: Z points inwards");
            if l == 0 {
                // X and Y of level 0 are the input's.
                assert!((t[0] - img.data[2 * i]).abs() < 1e-4);
            }
        }
    }
}
