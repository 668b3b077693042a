//! Test support for `.ci/run`: writes sample KTX2 mip chains into the directory given as the
//! first argument, so that an independent reader (`.ci/ktx-check`, using `ktx-parse`) can check
//! them. Covers every vkFormat pamip writes, 1 to 4 input channels, non-power-of-two sizes,
//! a 1x1 chain and chains with even and odd level counts.
//!
//! Usage: `cargo run --release --example write_ktx2_samples -- DIR`

use std::path::PathBuf;
use std::process::ExitCode;

use pamip::image::{level_count, level_size};
use pamip::texture::{BitDepth, StoredFormat};
use pamip::write::ktx2::write_ktx2;
use pamip::{ColorSpace, Image};

/// A smooth pattern that differs per level; values span `[lo, hi]`.
fn level(w: usize, h: usize, c: usize, l: usize, lo: f32, hi: f32) -> Image {
    let mut img = Image::new(w, h, c);
    for y in 0..h {
        for x in 0..w {
            let u = (x as f32 + 0.5) / w as f32;
            let v = (y as f32 + 0.5) / h as f32;
            for (k, s) in img.texel_mut(x, y).iter_mut().enumerate() {
                let t = match k {
                    0 => u,
                    1 => v,
                    2 => 0.5 + 0.5 * ((u + v) * 6.0 + l as f32).sin(),
                    _ => 1.0 - 0.5 * u * v,
                };
                *s = lo + (hi - lo) * t;
            }
        }
    }
    img
}

/// One sample file: level-0 size and input channels, format, colour space, value range.
type Sample = ([usize; 3], BitDepth, ColorSpace, [f32; 2]);

/// A sample's file name: `[npot_]<depth>_<colour space>_<channels>_<w>x<h>`.
fn name(&([w, h, channels], depth, color, _): &Sample) -> String {
    let depth = match depth {
        BitDepth::U8 => "u8",
        BitDepth::U16 => "u16",
        BitDepth::F32 => "f32",
    };
    let channels = ["grey", "grey_alpha", "rgb", "rgba"][channels - 1];
    let npot = if w.is_power_of_two() && h.is_power_of_two() {
        ""
    } else {
        "npot_"
    };
    format!("{npot}{depth}_{color}_{channels}_{w}x{h}")
}

fn main() -> ExitCode {
    let Some(dir) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: write_ktx2_samples DIR");
        return ExitCode::from(2);
    };
    use BitDepth::*;
    use ColorSpace::*;
    let samples: &[Sample] = &[
        ([16, 16, 4], U8, Srgb, [0.0, 1.0]),
        ([8, 4, 3], U8, Linear, [0.0, 1.0]),
        ([4, 8, 2], U8, Srgb, [0.0, 1.0]),
        ([64, 2, 1], U8, Linear, [0.0, 1.0]),
        ([1, 1, 4], U8, Srgb, [0.0, 1.0]),
        ([32, 8, 4], U16, Linear, [0.0, 1.0]),
        ([8, 8, 3], U16, Srgb, [0.0, 1.0]),
        ([16, 16, 3], F32, Linear, [-0.5, 8.0]),
        ([8, 4, 4], F32, Linear, [0.0, 1.0]),
        ([5, 3, 4], U8, Srgb, [0.0, 1.0]),
        ([7, 5, 1], U16, Linear, [0.0, 1.0]),
        ([5, 3, 4], F32, Linear, [0.0, 2.0]),
        ([3, 17, 3], U8, Linear, [0.0, 1.0]),
    ];
    for sample in samples {
        let &([w, h, channels], depth, color, [lo, hi]) = sample;
        let levels: Vec<Image> = (0..level_count(w, h))
            .map(|l| {
                let (wl, hl) = level_size(w, h, l);
                level(wl, hl, channels, l, lo, hi)
            })
            .collect();
        let path = dir.join(format!("{}.ktx2", name(sample)));
        let format = StoredFormat { depth, channels };
        if let Err(e) = write_ktx2(&path, &levels, format, color) {
            eprintln!("write_ktx2_samples: {e}");
            return ExitCode::FAILURE;
        }
    }
    println!("wrote {} KTX2 files to {}", samples.len(), dir.display());
    ExitCode::SUCCESS
}
