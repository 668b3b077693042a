//! Block compression and UASTC: pamip's levels encoded (BC4, BC5, BC7 through intel_tex_2;
//! UASTC through basis-universal), written as DDS and KTX2, read back, decoded (bcdec_rs in
//! `bc::decompress`, Basis Universal's transcoder) and compared with the levels that went in.

use pamip::encode::uastc::{self, UastcOptions};
use pamip::encode::{bc, to_rgba8, BlockFormat};
use pamip::image::level_size;
use pamip::write::dds::{encode_dds, DdsFormat};
use pamip::write::ktx2_block::{encode_ktx2_blocks, BlockKind};
use pamip::{ColorSpace, Image};

/// A colour field that is smooth at the scale of a block (frequencies in texels), with a
/// phase of its own.
fn smooth(w: usize, h: usize, channels: usize, phase: f32) -> Image {
    let mut img = Image::new(w, h, channels);
    for y in 0..h {
        for x in 0..w {
            let (u, v) = (x as f32 + phase, y as f32 + 2.0 * phase);
            // Channels vary together (one scalar field), as colour mostly does.
            let s = 0.5 + 0.4 * (0.25 * u).sin() * (0.2 * v).cos();
            let all = [0.2 + 0.7 * s, 0.1 + 0.5 * s, 0.6 - 0.4 * s, 0.5 + 0.45 * s];
            img.texel_mut(x, y).copy_from_slice(&all[..channels]);
        }
    }
    img
}

/// A chain of smooth levels, each with its own phase (a level regenerated from level 0 would
/// not match).
fn chain(w: usize, h: usize, channels: usize) -> Vec<Image> {
    (0..pamip::image::level_count(w, h))
        .map(|l| {
            let (lw, lh) = level_size(w, h, l);
            smooth(lw, lh, channels, 3.0 * l as f32)
        })
        .collect()
}

/// RMSE and largest difference over the channels `ch` of RGBA8 texels.
fn error(a: &[u8], b: &[u8], ch: std::ops::Range<usize>) -> (f64, u8) {
    let (mut sq, mut n, mut max) = (0.0, 0, 0);
    for (x, y) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        for k in ch.clone() {
            let d = x[k].abs_diff(y[k]);
            sq += f64::from(d).powi(2);
            n += 1;
            max = max.max(d);
        }
    }
    ((sq / n as f64).sqrt(), max)
}

#[test]
fn bc7_bc5_bc4_decode_back_within_bounds_at_every_level() {
    // Non-power-of-two, non-multiple-of-4 sizes: partial blocks at every level.
    for (f, channels, ch, bound) in [
        (BlockFormat::Bc7 { srgb: true }, 4, 0..4, 1.5),
        (BlockFormat::Bc7 { srgb: false }, 3, 0..3, 1.5),
        (BlockFormat::Bc5, 3, 0..2, 2.0),
        (BlockFormat::Bc4, 1, 0..1, 2.0),
    ] {
        let levels = chain(70, 45, channels);
        let blocks = bc::compress_chain(&levels, f);
        for (l, (b, img)) in blocks.iter().zip(&levels).enumerate() {
            assert_eq!(b.len(), f.level_bytes(img.width, img.height));
            let got = bc::decompress(b, img.width, img.height, f);
            let (rmse, max) = error(&got, &to_rgba8(img), ch.clone());
            eprintln!(
                "{} level {l} ({}x{}): RMSE {rmse:.2}, max {max}",
                f.name(),
                img.width,
                img.height
            );
            assert!(
                rmse <= bound && max <= 8,
                "{} level {l} ({}x{}): RMSE {rmse:.2}, max {max}",
                f.name(),
                img.width,
                img.height
            );
        }
    }
}

#[test]
fn dds_holds_every_level_with_a_dx10_header() {
    let levels = chain(32, 16, 4);
    let f = BlockFormat::Bc7 { srgb: true };
    let blocks = bc::compress_chain(&levels, f);
    let dds = encode_dds(DdsFormat::Block(f), 32, 16, &blocks).unwrap();
    let u32_at = |o: usize| u32::from_le_bytes(dds[o..o + 4].try_into().unwrap());
    assert_eq!(&dds[..4], b"DDS ");
    assert_eq!(u32_at(4), 124);
    assert_eq!((u32_at(16), u32_at(12)), (32, 16)); // width, height
    assert_eq!(u32_at(28), 6); // mip count: 32x16 .. 1x1
    assert_eq!(&dds[84..88], b"DX10");
    assert_eq!(u32_at(128), 99); // DXGI_FORMAT_BC7_UNORM_SRGB
    assert_eq!(u32_at(132), 3); // TEXTURE2D
                                // Level l starts after the header and levels 0..l; it decodes to level l.
    let mut at = 148;
    for (l, img) in levels.iter().enumerate() {
        let n = f.level_bytes(img.width, img.height);
        let got = bc::decompress(&dds[at..at + n], img.width, img.height, f);
        let (rmse, max) = error(&got, &to_rgba8(img), 0..4);
        assert!(rmse < 1.5, "level {l}: RMSE {rmse:.2}, max {max}");
        at += n;
    }
    assert_eq!(at, dds.len());
}

#[test]
fn ktx2_with_bc7_blocks_reads_back_with_the_ktx2_crate() {
    let levels = chain(16, 16, 4);
    for (f, vk) in [
        (
            BlockFormat::Bc7 { srgb: true },
            ktx2::Format::BC7_SRGB_BLOCK,
        ),
        (
            BlockFormat::Bc7 { srgb: false },
            ktx2::Format::BC7_UNORM_BLOCK,
        ),
        (BlockFormat::Bc5, ktx2::Format::BC5_UNORM_BLOCK),
        (BlockFormat::Bc4, ktx2::Format::BC4_UNORM_BLOCK),
    ] {
        let blocks = bc::compress_chain(&levels, f);
        let file = encode_ktx2_blocks(BlockKind::Bc(f), 16, 16, &blocks, None).unwrap();
        let r = ktx2::Reader::new(&file[..]).unwrap();
        assert_eq!(r.header().format, Some(vk));
        assert_eq!(r.header().level_count, 5);
        for (l, (level, b)) in r.levels().zip(&blocks).enumerate() {
            assert_eq!(level.data, &b[..], "{} level {l}", f.name());
        }
    }
}

#[test]
fn uastc_keeps_our_levels_and_transcodes_back() {
    // Every level a pattern of its own: a level regenerated from level 0 would not match.
    let levels = chain(64, 64, 4);
    let enc = uastc::encode(&levels, ColorSpace::Srgb, &UastcOptions::default()).unwrap();
    assert_eq!(enc.len(), levels.len());
    let blocks: Vec<Vec<u8>> = enc.iter().map(|l| l.blocks.clone()).collect();
    let kind = BlockKind::Uastc {
        color: ColorSpace::Srgb,
        alpha: true,
    };
    let file = encode_ktx2_blocks(kind, 64, 64, &blocks, Some(18)).unwrap();
    let (decoded, srgb) = pamip::asset::verify::decode_uastc_ktx2(&file).unwrap();
    assert!(srgb);
    assert_eq!(decoded.len(), levels.len());
    for (l, (d, img)) in decoded.iter().zip(&levels).enumerate() {
        let (rmse, max) = error(&d.rgba, &to_rgba8(img), 0..4);
        eprintln!(
            "UASTC level {l} ({}x{}): RMSE {rmse:.2}, max {max}",
            d.width, d.height
        );
        assert!(
            rmse < 2.0 && max < 12,
            "level {l}: RMSE {rmse:.2}, max {max}"
        );
    }
    let r = ktx2::Reader::new(&file[..]).unwrap();
    assert_eq!(r.header().format, None);
    assert_eq!(
        r.header().supercompression_scheme,
        Some(ktx2::SupercompressionScheme::Zstandard)
    );
    assert_eq!(r.color_model(), Some(ktx2::ColorModel::UASTC));
}

/// The one codec dispatch: the block format follows how the chain is sampled and the settings
/// reach the encoder.
#[test]
fn one_dispatch_chooses_blocks_by_sampling_and_takes_the_settings() {
    use pamip::encode::{Codec, CodecOptions, Sampling};
    use pamip::texture::{BitDepth, StoredFormat};
    use pamip::write::{encode_chain, FileFormat};
    let u8s = |channels| StoredFormat {
        depth: BitDepth::U8,
        channels,
    };
    let codec = |codec| CodecOptions {
        codec,
        ..Default::default()
    };
    let normal = Sampling::Stored { normal_map: true };
    let stored = Sampling::Stored { normal_map: false };
    let gltf = |red_only| Sampling::Gltf { red_only };
    for (channels, color, file, c, sampling, format) in [
        (
            3,
            ColorSpace::Linear,
            FileFormat::Dds,
            None,
            normal,
            "BC5_UNORM",
        ),
        (
            1,
            ColorSpace::Linear,
            FileFormat::Dds,
            Some(Codec::Bc7),
            stored,
            "BC4_UNORM",
        ),
        (
            3,
            ColorSpace::Srgb,
            FileFormat::Ktx2,
            Some(Codec::Bc7),
            stored,
            "BC7_SRGB",
        ),
        // glTF samples normal maps as RGB, and one-channel images as grey unless only red is read.
        (
            3,
            ColorSpace::Linear,
            FileFormat::Dds,
            Some(Codec::Bc7),
            gltf(false),
            "BC7_UNORM",
        ),
        (
            1,
            ColorSpace::Srgb,
            FileFormat::Dds,
            Some(Codec::Bc7),
            gltf(false),
            "BC7_SRGB",
        ),
        (
            1,
            ColorSpace::Linear,
            FileFormat::Dds,
            Some(Codec::Bc7),
            gltf(true),
            "BC4_UNORM",
        ),
        (
            4,
            ColorSpace::Linear,
            FileFormat::Dds,
            Some(Codec::None),
            gltf(false),
            "R8G8B8A8_UNORM",
        ),
        (
            3,
            ColorSpace::Srgb,
            FileFormat::Ktx2,
            None,
            stored,
            "R8G8B8A8_SRGB",
        ),
        (
            4,
            ColorSpace::Srgb,
            FileFormat::Ktx2,
            Some(Codec::Uastc),
            gltf(false),
            "UASTC",
        ),
    ] {
        let levels = chain(8, 8, channels);
        let e = encode_chain(&levels, u8s(channels), color, file, &codec(c), sampling).unwrap();
        assert_eq!(e.format, format, "{file:?} {c:?} {sampling:?}");
    }
    // DDS holds no UASTC, a PNG holds one level; settings out of range are refused.
    let levels = chain(64, 64, 4);
    let uastc = |zstd_level, quality| {
        let mut o = codec(Some(Codec::Uastc));
        o.settings.zstd_level = zstd_level;
        o.settings.uastc.quality = quality;
        encode_chain(
            &levels,
            u8s(4),
            ColorSpace::Srgb,
            FileFormat::Ktx2,
            &o,
            stored,
        )
    };
    for file in [FileFormat::Dds, FileFormat::Png] {
        let o = codec(Some(Codec::Uastc));
        assert!(encode_chain(&levels, u8s(4), ColorSpace::Srgb, file, &o, stored).is_err());
    }
    for (z, q) in [(0, 2), (23, 2), (18, 5)] {
        let e = uastc(z, q).unwrap_err().to_string();
        assert!(e.contains("out of range"), "{e}");
    }
    // The zstd level changes the file, not the blocks.
    let (a, b) = (uastc(18, 2).unwrap().bytes, uastc(1, 2).unwrap().bytes);
    assert_ne!(a, b);
    let da = pamip::asset::verify::decode_uastc_ktx2(&a).unwrap();
    let db = pamip::asset::verify::decode_uastc_ktx2(&b).unwrap();
    assert_eq!(
        da.0.iter().map(|l| &l.rgba).collect::<Vec<_>>(),
        db.0.iter().map(|l| &l.rgba).collect::<Vec<_>>()
    );
}

fn pamip_cmd(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_pamip"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

/// `--uastc-quality` and `--zstd-level`: one definition, the same in generate, demo, gltf and
/// batch, and generate's outputs with the defaults are those without the options.
#[test]
fn codec_options_are_shared_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let help = |cmd: &str| {
        let o = pamip_cmd(d, &[cmd, "--help"]);
        let text = String::from_utf8(o.stdout).unwrap();
        let lines: Vec<String> = text
            .lines()
            .filter(|l| l.contains("--uastc-quality") || l.contains("--zstd-level"))
            .map(|l| l.trim().to_string())
            .collect();
        assert_eq!(lines.len(), 2, "{cmd}: {text}");
        lines
    };
    let generate = help("generate");
    for cmd in ["demo", "gltf", "batch"] {
        assert_eq!(help(cmd), generate, "{cmd}");
    }
    let demo = pamip_cmd(
        d,
        &[
            "demo",
            "-o",
            "demo",
            "--size",
            "32",
            "-m",
            "box",
            "--zstd-level",
            "5",
        ],
    );
    assert!(
        demo.status.success(),
        "{}",
        String::from_utf8_lossy(&demo.stderr)
    );
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec![
            "generate",
            "demo/demo.obj",
            "-m",
            "box",
            "-f",
            "ktx2",
            "--codec",
            "uastc",
            "-o",
            out,
        ];
        args.extend(extra);
        let o = pamip_cmd(d, &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(d.join(out).join("demo_texture.box.ktx2")).unwrap()
    };
    let default = run("a", &[]);
    assert_eq!(
        run("b", &["--zstd-level", "18", "--uastc-quality", "2"]),
        default
    );
    assert_ne!(run("c", &["--zstd-level", "3"]), default);
    assert_ne!(run("e", &["--uastc-quality", "0"]), default);
    for bad in [["--zstd-level", "0"], ["--uastc-quality", "5"]] {
        let mut args = vec!["generate", "demo/demo.obj", "-o", "x"];
        args.extend(bad);
        let o = pamip_cmd(d, &args);
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains(bad[0]));
        assert!(!d.join("x").exists());
    }
}
