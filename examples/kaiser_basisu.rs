//! Compares pamip's `kaiser` chain with the mips Basis Universal's encoder generates, level by
//! level (`scripts/check-kaiser-basisu` runs it on basisu's output).
//!
//! ```sh
//! cargo run --release --example kaiser_basisu -- IMAGE BASISU_DIR [repeat|clamp]
//! ```
//!
//! `BASISU_DIR` holds `basis_debug_source_image_0_slice_<l>.png`, the levels `basisu -mipmap
//! -debug_images` makes before compressing them (padded to whole 4x4 blocks; cropped here). The
//! image is loaded as pamip loads it (8-bit: sRGB, filtered in linear light) and its `kaiser`
//! and `box` chains are stored as 8 bits, as pamip writes them. Prints, per level, the RMSE in
//! steps of 1/255 over the colour channels against basisu's level of:
//!
//! * `kaiser`: pamip's chain;
//! * `kaiser-8bit`: the same filter with every level rounded to 8 bits before the next is made
//!   from it, as basisu does (what remains is basisu's `f32` arithmetic and sRGB tables);
//! * `box`: pamip's box chain, for scale.
//!
//! The last line is the mean over levels 1..L of each, weighted by the level's texels.

use std::path::PathBuf;

use pamip::method::{Method, MipBuilder};
use pamip::resample;
use pamip::texture::{BitDepth, Texture};
use pamip::{EdgeMode, Edges, Image};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 || args.len() > 3 {
        eprintln!("usage: kaiser_basisu IMAGE BASISU_DIR [repeat|clamp]");
        std::process::exit(2);
    }
    let mode: EdgeMode = args
        .get(2)
        .map(|s| s.parse().expect("repeat or clamp"))
        .unwrap_or(EdgeMode::Repeat);
    let edges = Edges::both(mode);
    let tex = pamip::texture::load::load_texture_file(&PathBuf::from(&args[0]), None)
        .unwrap_or_else(|e| {
            eprintln!("error: {e}");
            std::process::exit(2)
        });
    assert_eq!(tex.format.depth, BitDepth::U8, "8-bit images only");
    let (lo, hi) = tex.storable_range();
    let builder = MipBuilder::new(&tex.image, edges).with_bounds(lo.into(), hi.into());
    let kaiser = stored_u8(&tex, &builder.build(Method::Kaiser).unwrap().levels);
    let boxed = stored_u8(&tex, &builder.build(Method::Box).unwrap().levels);
    let emulated = stored_u8(&tex, &eight_bit_kaiser(&tex, edges));

    let dir = PathBuf::from(&args[1]);
    println!(
        "{}: {}x{}, {} channels, edges {mode}",
        args[0], tex.image.width, tex.image.height, tex.image.channels
    );
    println!(
        "{:>5} {:>11} {:>9} {:>12} {:>9} {:>13}",
        "level", "size", "kaiser", "kaiser-8bit", "box", "kaiser max|d|"
    );
    let mut sums = [0.0f64; 3];
    let mut count = 0.0f64;
    for l in 0..kaiser.len() {
        let theirs = slice(&dir, l, &kaiser[l]);
        let (k, kmax) = rmse(&kaiser[l], &theirs);
        let (e, _) = rmse(&emulated[l], &theirs);
        let (b, _) = rmse(&boxed[l], &theirs);
        let n = (kaiser[l].width * kaiser[l].height) as f64;
        if l > 0 {
            for (s, v) in sums.iter_mut().zip([k, e, b]) {
                *s += v * v * n;
            }
            count += n;
        }
        println!(
            "{l:>5} {:>11} {k:>9.4} {e:>12.4} {b:>9.4} {kmax:>13}",
            format!("{}x{}", kaiser[l].width, kaiser[l].height)
        );
    }
    let m = sums.map(|s| (s / count.max(1.0)).sqrt());
    println!(
        "{:>5} {:>11} {:>9.4} {:>12.4} {:>9.4}",
        "1..L", "", m[0], m[1], m[2]
    );
}

/// A level as 8-bit stored values (0..=255 as `f32`), as pamip writes it.
struct Level {
    width: usize,
    height: usize,
    channels: usize,
    data: Vec<f32>,
}

fn stored_u8(tex: &Texture, levels: &[Image]) -> Vec<Level> {
    levels
        .iter()
        .map(|l| {
            let s = tex.to_stored(l);
            Level {
                width: s.width,
                height: s.height,
                channels: s.channels,
                data: s
                    .data
                    .iter()
                    .map(|&x| f32::from(pamip::write::quantize_u8(x)))
                    .collect(),
            }
        })
        .collect()
}

/// `kaiser` with each level stored as 8 bits and decoded again before the next is made.
fn eight_bit_kaiser(tex: &Texture, edges: Edges) -> Vec<Image> {
    let img = &tex.image;
    let mut out = vec![img.clone()];
    for l in 1..pamip::image::level_count(img.width, img.height) {
        let (w, h) = pamip::image::level_size(img.width, img.height, l);
        let mut next = resample::kaiser_level(out.last().unwrap(), w, h, edges);
        next.data.iter_mut().for_each(|x| *x = x.clamp(0.0, 1.0));
        let mut s = tex.to_stored(&next);
        s.data
            .iter_mut()
            .for_each(|x| *x = f32::from(pamip::write::quantize_u8(*x)) / 255.0);
        out.push(Texture::from_stored(s, tex.format, tex.color).image);
    }
    out
}

/// basisu's level `l`, cropped to `like`'s size, with `like`'s channels (grey input: basisu's
/// red channel).
fn slice(dir: &std::path::Path, l: usize, like: &Level) -> Level {
    let p = dir.join(format!("basis_debug_source_image_0_slice_{l}.png"));
    let img = image::open(&p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .to_rgba8();
    assert!(
        img.width() as usize >= like.width && img.height() as usize >= like.height,
        "{}: smaller than level {l}",
        p.display()
    );
    let mut data = Vec::with_capacity(like.width * like.height * like.channels);
    for y in 0..like.height {
        for x in 0..like.width {
            let px = img.get_pixel(x as u32, y as u32).0;
            for c in 0..like.channels {
                // Grey(-alpha) input is expanded to RGB(A) by basisu.
                let k = match (like.channels, c) {
                    (1 | 2, 0) => 0,
                    (2, 1) => 3,
                    _ => c,
                };
                data.push(f32::from(px[k]));
            }
        }
    }
    Level {
        width: like.width,
        height: like.height,
        channels: like.channels,
        data,
    }
}

/// RMSE and the largest difference, in steps of 1/255, over the colour channels.
fn rmse(a: &Level, b: &Level) -> (f64, u32) {
    let c = a.channels;
    let colour = if c == 2 || c == 4 { c - 1 } else { c };
    let (mut s, mut n, mut max) = (0.0f64, 0usize, 0u32);
    for (i, (x, y)) in a.data.iter().zip(&b.data).enumerate() {
        if i % c < colour {
            let d = f64::from(x - y);
            s += d * d;
            n += 1;
            max = max.max(d.abs() as u32);
        }
    }
    ((s / n.max(1) as f64).sqrt(), max)
}
