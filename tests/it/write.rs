//! Output writers through the public API: PNG decoded back with `image`, KTX2 read back with
//! the `ktx2` crate (an independent reader, whose DFD generator also gives the reference
//! descriptors), and atomic writes.

use std::fs;
use std::path::Path;

use ktx2::dfd::{Basic, ChannelTypeQualifiers};
use ktx2::{ColorModel, ColorPrimaries, Format, Reader, TransferFunction};
use pamip::texture::{BitDepth, StoredFormat};
use pamip::write::{atomic_write, ktx2 as wktx2, png as wpng};
use pamip::{ColorSpace, Error, Image};

use crate::common;
use common::inputs::{make_special, snapshot, Entry};

const DEPTHS: [BitDepth; 3] = [BitDepth::U8, BitDepth::U16, BitDepth::F32];

fn fmt(depth: BitDepth, channels: usize) -> StoredFormat {
    StoredFormat { depth, channels }
}

/// Deterministic values in `[0, 1]` that hit many quantisation steps, with exact 0 and 1.
fn pattern(w: usize, h: usize, c: usize, seed: u32) -> Image {
    let mut img = Image::new(w, h, c);
    let mut s = seed.wrapping_mul(2_654_435_761).wrapping_add(12345);
    for (i, x) in img.data.iter_mut().enumerate() {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        *x = match i % 11 {
            0 => 0.0,
            1 => 1.0,
            _ => (s % 100_000) as f32 / 99_999.0,
        };
    }
    img
}

/// A full (or `count`-level) chain of patterned levels following `max(1, w >> l)`.
fn chain(w: usize, h: usize, c: usize, count: Option<usize>) -> Vec<Image> {
    let full = pamip::image::level_count(w, h);
    (0..count.unwrap_or(full))
        .map(|l| {
            let (wl, hl) = pamip::image::level_size(w, h, l);
            pattern(wl, hl, c, l as u32 + 1)
        })
        .collect()
}

fn q8(x: f32) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0).round() as u8
}

fn q16(x: f32) -> u16 {
    (x.clamp(0.0, 1.0) * 65535.0).round() as u16
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

// ---------------------------------------------------------------------------------------------
// PNG

#[test]
fn png_round_trip_every_depth_and_channel_count() {
    for depth in DEPTHS {
        for c in 1..=4 {
            let img = pattern(7, 5, c, c as u32 * 31);
            let bytes = wpng::encode_png(&img, fmt(depth, c)).unwrap();
            let dec = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).unwrap();
            assert_eq!((dec.width(), dec.height()), (7, 5));
            let color = dec.color();
            assert_eq!(color.channel_count() as usize, c, "{depth:?} {c}");
            assert_eq!(color.has_alpha(), c == 2 || c == 4);
            if depth == BitDepth::U8 {
                assert_eq!(color.bytes_per_pixel() as usize, c, "8-bit for U8");
                let want: Vec<u8> = img.data.iter().map(|&x| q8(x)).collect();
                assert_eq!(dec.as_bytes(), &want[..], "{depth:?} {c}");
            } else {
                assert_eq!(
                    color.bytes_per_pixel() as usize,
                    2 * c,
                    "16-bit for {depth:?}"
                );
                let got: Vec<u16> = dec
                    .as_bytes()
                    .chunks_exact(2)
                    .map(|b| u16::from_ne_bytes([b[0], b[1]]))
                    .collect();
                let want: Vec<u16> = img.data.iter().map(|&x| q16(x)).collect();
                assert_eq!(got, want, "{depth:?} {c}");
            }
        }
    }
}

#[test]
fn png_rounds_instead_of_truncating() {
    // Every 8-bit step: exactly half way rounds up, just below half way rounds down.
    let mut img = Image::new(256, 3, 1);
    for k in 0..256 {
        let kf = k as f32;
        img.data[k] = (kf.min(254.0) + 0.5) / 255.0;
        img.data[256 + k] = (kf + 0.45) / 255.0;
        img.data[512 + k] = (kf + 0.55).min(255.0) / 255.0;
    }
    let dec = image::load_from_memory(&wpng::encode_png(&img, fmt(BitDepth::U8, 1)).unwrap())
        .unwrap()
        .into_luma8();
    for k in 0..256u32 {
        assert_eq!(dec.get_pixel(k, 0)[0] as u32, k.min(254) + 1, "tie at {k}");
        assert_eq!(dec.get_pixel(k, 1)[0] as u32, k, "below half at {k}");
        assert_eq!(
            dec.get_pixel(k, 2)[0] as u32,
            (k + 1).min(255),
            "above half at {k}"
        );
    }
    assert_eq!(dec.get_pixel(0, 0)[0], 1, "0.5/255 -> 1, not 0");

    // 16-bit ties and the clamping of out-of-range and NaN values.
    let vals = [
        0.5 / 65535.0,
        1.5 / 65535.0,
        0.45 / 65535.0,
        -0.25,
        1.75,
        f32::NAN,
    ];
    let img = Image {
        width: vals.len(),
        height: 1,
        channels: 1,
        data: vals.to_vec(),
    };
    for depth in [BitDepth::U16, BitDepth::F32] {
        let dec = image::load_from_memory(&wpng::encode_png(&img, fmt(depth, 1)).unwrap())
            .unwrap()
            .into_luma16();
        let got: Vec<u16> = dec.pixels().map(|p| p[0]).collect();
        assert_eq!(got, [1, 2, 0, 0, 65535, 0], "{depth:?}");
    }
    assert_eq!(pamip::write::quantize_u8(0.5 / 255.0), 1);
    assert_eq!(pamip::write::quantize_u8(-1.0), 0);
    assert_eq!(pamip::write::quantize_u8(2.0), 255);
}

#[test]
fn write_png_writes_a_decodable_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sub/dir/level1.png");
    let img = pattern(5, 3, 4, 9);
    wpng::write_png(&path, &img, fmt(BitDepth::U8, 4)).unwrap();
    let dec = image::open(&path).unwrap().into_rgba8();
    let want: Vec<u8> = img.data.iter().map(|&x| q8(x)).collect();
    assert_eq!(dec.as_raw(), &want);
    assert_eq!(entries(path.parent().unwrap()), ["level1.png"]);
}

#[test]
fn png_rejects_bad_images() {
    let img = pattern(4, 4, 3, 1);
    assert!(matches!(
        wpng::encode_png(&img, fmt(BitDepth::U8, 4)),
        Err(Error::Usage(_))
    ));
    let mut short = img.clone();
    short.data.pop();
    assert!(matches!(
        wpng::encode_png(&short, fmt(BitDepth::U8, 3)),
        Err(Error::Usage(_))
    ));
    let empty = Image::new(0, 4, 3);
    assert!(matches!(
        wpng::encode_png(&empty, fmt(BitDepth::U8, 3)),
        Err(Error::Usage(_))
    ));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.png");
    assert!(wpng::write_png(&path, &short, fmt(BitDepth::U8, 3)).is_err());
    assert!(entries(dir.path()).is_empty());
}

// ---------------------------------------------------------------------------------------------
// KTX2

/// The RGBA bytes a level should hold, computed here independently of the writer.
fn expected_level_bytes(img: &Image, depth: BitDepth) -> Vec<u8> {
    let mut out = Vec::new();
    for t in img.data.chunks_exact(img.channels) {
        let rgba = match img.channels {
            1 => [t[0], t[0], t[0], 1.0],
            2 => [t[0], t[0], t[0], t[1]],
            3 => [t[0], t[1], t[2], 1.0],
            _ => [t[0], t[1], t[2], t[3]],
        };
        for x in rgba {
            match depth {
                BitDepth::U8 => out.push(q8(x)),
                BitDepth::U16 => out.extend_from_slice(&q16(x).to_le_bytes()),
                BitDepth::F32 => out.extend_from_slice(&x.to_le_bytes()),
            }
        }
    }
    out
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

/// Reads `bytes` back with the `ktx2` crate and checks everything against the input chain.
fn check_ktx2(bytes: &[u8], levels: &[Image], depth: BitDepth, color: ColorSpace) {
    let case = format!(
        "{depth:?} {color:?} {}x{}x{} ({} levels)",
        levels[0].width,
        levels[0].height,
        levels[0].channels,
        levels.len()
    );
    let reader = Reader::new(bytes).unwrap_or_else(|e| panic!("{case}: {e:?}"));
    let h = reader.header();
    let (format, type_size) = match (depth, color) {
        (BitDepth::U8, ColorSpace::Srgb) => (Format::R8G8B8A8_SRGB, 1),
        (BitDepth::U8, ColorSpace::Linear) => (Format::R8G8B8A8_UNORM, 1),
        (BitDepth::U16, _) => (Format::R16G16B16A16_UNORM, 2),
        (BitDepth::F32, _) => (Format::R32G32B32A32_SFLOAT, 4),
    };
    assert_eq!(h.format, Some(format), "{case}");
    assert_eq!(
        u32_at(bytes, 12),
        wktx2::vk_format(depth, color),
        "{case}: vkFormat"
    );
    assert_eq!(h.type_size, type_size, "{case}");
    assert_eq!(h.pixel_width as usize, levels[0].width, "{case}");
    assert_eq!(h.pixel_height as usize, levels[0].height, "{case}");
    assert_eq!(h.pixel_depth, 0, "{case}");
    assert_eq!(h.layer_count, 0, "{case}");
    assert_eq!(h.face_count, 1, "{case}");
    assert_eq!(h.level_count as usize, levels.len(), "{case}");
    assert_eq!(h.supercompression_scheme, None, "{case}");
    assert_eq!(h.index.sgd_byte_offset, 0, "{case}");
    assert_eq!(h.index.sgd_byte_length, 0, "{case}");
    let n = levels.len();
    assert_eq!(
        h.index.dfd_byte_offset as usize,
        80 + 24 * n,
        "{case}: DFD follows the index"
    );
    assert_eq!(
        u32_at(bytes, h.index.dfd_byte_offset as usize),
        h.index.dfd_byte_length,
        "{case}: dfdTotalSize"
    );
    assert_eq!(
        h.index.kvd_byte_offset,
        h.index.dfd_byte_offset + h.index.dfd_byte_length,
        "{case}: KVD follows the DFD"
    );
    assert_eq!(h.index.kvd_byte_length % 4, 0, "{case}");

    // Level data, level 0 first in the index.
    let got: Vec<_> = reader.levels().collect();
    assert_eq!(got.len(), n, "{case}");
    for (l, (level, img)) in got.iter().zip(levels).enumerate() {
        let want = expected_level_bytes(img, depth);
        assert_eq!(level.data.len(), img.texels() * 4 * type_size as usize);
        assert_eq!(
            level.uncompressed_byte_length as usize,
            want.len(),
            "{case}"
        );
        assert!(level.data == &want[..], "{case}: level {l} data");
    }

    // Level index: aligned offsets, smallest level stored first, no gaps beyond padding.
    let align = [4u64, 8, 16][type_size.trailing_zeros() as usize];
    let mut end = (h.index.kvd_byte_offset + h.index.kvd_byte_length) as u64;
    for l in (0..n).rev() {
        let off = u64_at(bytes, 80 + 24 * l);
        let len = u64_at(bytes, 80 + 24 * l + 8);
        assert_eq!(
            off % align,
            0,
            "{case}: level {l} offset {off} not {align}-aligned"
        );
        assert!(
            off >= end && off - end < align,
            "{case}: level {l} at {off}, end {end}"
        );
        assert!(bytes[end as usize..off as usize].iter().all(|&b| b == 0));
        end = off + len;
    }
    assert_eq!(end as usize, bytes.len(), "{case}: level 0 ends the file");

    // Data format descriptor: one basic block equal to the reference built by ktx2 itself.
    assert_eq!(reader.dfd_blocks().len(), 1, "{case}");
    let dfd = reader.basic_dfd().expect("basic DFD");
    let srgb = color == ColorSpace::Srgb;
    let (mut reference, ref_type_size) = if srgb && depth != BitDepth::U8 {
        Basic::from_format_with(format, false, Some(TransferFunction::SRGB), None, None).unwrap()
    } else {
        Basic::from_format(format).unwrap()
    };
    if srgb {
        // Alpha is linear in sRGB data (ktx2 marks it only for the _SRGB formats).
        reference.sample_information[3].channel_type_qualifiers |= ChannelTypeQualifiers::LINEAR;
    }
    assert_eq!(ref_type_size, type_size, "{case}");
    assert_eq!(dfd, &reference, "{case}: DFD");
    assert_eq!(dfd.color_model, Some(ColorModel::RGBSDA));
    assert_eq!(dfd.color_primaries, Some(ColorPrimaries::BT709));
    let tf = if srgb {
        TransferFunction::SRGB
    } else {
        TransferFunction::Linear
    };
    assert_eq!(reader.transfer_function(), Some(tf), "{case}");
    assert_eq!(reader.is_alpha_premultiplied(), Some(false));
    assert_eq!(dfd.bytes_planes[0] as u32, 4 * type_size);
    let samples = &dfd.sample_information;
    assert_eq!(samples.len(), 4);
    for (i, s) in samples.iter().enumerate() {
        assert_eq!(s.channel_type, [0, 1, 2, 15][i]);
        assert_eq!(s.bit_offset as u32, i as u32 * 8 * type_size);
        assert_eq!(s.bit_length.get() as u32, 8 * type_size);
        let float = depth == BitDepth::F32;
        assert_eq!(
            s.channel_type_qualifiers
                .contains(ChannelTypeQualifiers::FLOAT | ChannelTypeQualifiers::SIGNED),
            float
        );
        if float {
            assert_eq!((s.lower, s.upper), ((-1.0f32).to_bits(), 1.0f32.to_bits()));
        } else {
            assert_eq!((s.lower, s.upper), (0, (1u32 << (8 * type_size)) - 1));
        }
    }

    // Key/value data.
    let kv: Vec<_> = reader.key_value_data().collect();
    assert_eq!(kv.len(), 1, "{case}");
    let want = format!("pamip {}\0", env!("CARGO_PKG_VERSION"));
    assert_eq!(reader.writer(), Some(want.as_str()), "{case}: KTXwriter");
}

#[test]
fn ktx2_chains_read_back_with_the_ktx2_crate() {
    let cases: Vec<(usize, usize, usize, BitDepth, ColorSpace, Option<usize>)> = vec![
        (16, 16, 4, BitDepth::U8, ColorSpace::Srgb, None),
        (8, 4, 3, BitDepth::U8, ColorSpace::Linear, None),
        (5, 3, 4, BitDepth::U8, ColorSpace::Srgb, None),
        (5, 3, 2, BitDepth::U8, ColorSpace::Linear, None),
        (1, 1, 1, BitDepth::U8, ColorSpace::Srgb, None),
        (32, 8, 4, BitDepth::U16, ColorSpace::Linear, None),
        (5, 3, 1, BitDepth::U16, ColorSpace::Linear, None),
        (6, 6, 4, BitDepth::U16, ColorSpace::Srgb, None),
        (1, 1, 3, BitDepth::U16, ColorSpace::Linear, None),
        (16, 16, 3, BitDepth::F32, ColorSpace::Linear, None),
        (5, 3, 4, BitDepth::F32, ColorSpace::Linear, None),
        (8, 4, 4, BitDepth::F32, ColorSpace::Linear, None), // even level count: 16-byte padding
        (3, 7, 2, BitDepth::F32, ColorSpace::Srgb, None),
        (1, 1, 4, BitDepth::F32, ColorSpace::Linear, None),
        (64, 16, 4, BitDepth::U8, ColorSpace::Srgb, Some(3)), // partial chain
    ];
    for (w, h, c, depth, color, count) in cases {
        let levels = chain(w, h, c, count);
        let bytes = wktx2::encode_ktx2(&levels, fmt(depth, c), color).unwrap();
        check_ktx2(&bytes, &levels, depth, color);
    }
}

#[test]
fn ktx2_npot_chain_sizes() {
    let levels = chain(5, 3, 4, None);
    let sizes: Vec<_> = levels.iter().map(|l| (l.width, l.height)).collect();
    assert_eq!(sizes, [(5, 3), (2, 1), (1, 1)]);
    let bytes = wktx2::encode_ktx2(&levels, fmt(BitDepth::U8, 4), ColorSpace::Srgb).unwrap();
    let reader = Reader::new(&bytes[..]).unwrap();
    let lens: Vec<_> = reader.levels().map(|l| l.data.len()).collect();
    assert_eq!(lens, [5 * 3 * 4, 2 * 4, 4]);
}

#[test]
fn ktx2_float_keeps_values_outside_unit_range() {
    let img = Image {
        width: 2,
        height: 1,
        channels: 3,
        data: vec![-2.5, 7.0, 1.0e-8, 65504.5, 0.25, f32::MIN_POSITIVE],
    };
    let one = Image::filled(1, 1, &[3.0, -1.0, 0.5]);
    let levels = [img.clone(), one];
    let bytes = wktx2::encode_ktx2(&levels, fmt(BitDepth::F32, 3), ColorSpace::Linear).unwrap();
    check_ktx2(&bytes, &levels, BitDepth::F32, ColorSpace::Linear);
    let reader = Reader::new(&bytes[..]).unwrap();
    let l0 = reader.levels().next().unwrap().data;
    let vals: Vec<f32> = l0
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
        .collect();
    assert_eq!(
        vals,
        [
            -2.5,
            7.0,
            1.0e-8,
            1.0,
            65504.5,
            0.25,
            f32::MIN_POSITIVE,
            1.0
        ]
    );
}

#[test]
fn ktx2_rejects_bad_chains() {
    let f = fmt(BitDepth::U8, 4);
    let usage = |r: pamip::Result<Vec<u8>>| matches!(r, Err(Error::Usage(_)));
    // A chain no method makes is the caller's bug.
    let internal = |r: pamip::Result<Vec<u8>>| matches!(r, Err(Error::Internal(_)));
    assert!(internal(wktx2::encode_ktx2(&[], f, ColorSpace::Srgb)));
    // Level 1 of 5x3 is 2x1, not 3x2 (rounding up) or 2x2.
    let mut bad = chain(5, 3, 4, None);
    bad[1] = pattern(3, 2, 4, 0);
    assert!(internal(wktx2::encode_ktx2(&bad, f, ColorSpace::Srgb)));
    let mut bad = chain(8, 8, 4, None);
    bad[2] = pattern(2, 1, 4, 0);
    assert!(internal(wktx2::encode_ktx2(&bad, f, ColorSpace::Srgb)));
    // One level past 1x1.
    let mut long = chain(4, 4, 4, None);
    long.push(pattern(1, 1, 4, 0));
    assert!(internal(wktx2::encode_ktx2(&long, f, ColorSpace::Srgb)));
    // Channels that disagree with the format, within a level or across levels.
    let mut mixed = chain(4, 4, 4, None);
    mixed[1] = pattern(2, 2, 3, 0);
    assert!(usage(wktx2::encode_ktx2(&mixed, f, ColorSpace::Srgb)));
    assert!(usage(wktx2::encode_ktx2(
        &chain(4, 4, 3, None),
        f,
        ColorSpace::Srgb
    )));
    assert!(usage(wktx2::encode_ktx2(
        &chain(4, 4, 3, None),
        fmt(BitDepth::U8, 5),
        ColorSpace::Srgb
    )));

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.ktx2");
    assert!(wktx2::write_ktx2(&path, &bad, f, ColorSpace::Srgb).is_err());
    assert!(entries(dir.path()).is_empty(), "nothing written");
}

#[test]
fn write_ktx2_writes_the_encoded_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out/chain.ktx2");
    let levels = chain(5, 3, 3, None);
    let f = fmt(BitDepth::U16, 3);
    wktx2::write_ktx2(&path, &levels, f, ColorSpace::Linear).unwrap();
    let bytes = fs::read(&path).unwrap();
    assert_eq!(
        bytes,
        wktx2::encode_ktx2(&levels, f, ColorSpace::Linear).unwrap()
    );
    check_ktx2(&bytes, &levels, BitDepth::U16, ColorSpace::Linear);
    assert_eq!(entries(path.parent().unwrap()), ["chain.ktx2"]);
}

// ---------------------------------------------------------------------------------------------
// Atomic writes

#[test]
fn atomic_write_creates_and_replaces_whole() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a/b/file.bin");
    atomic_write(&path, &[7u8; 10_000]).unwrap();
    assert_eq!(fs::read(&path).unwrap(), vec![7u8; 10_000]);
    // Shorter content replaces the file whole: no tail of the old one survives.
    atomic_write(&path, b"short").unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"short");
    atomic_write(&path, b"").unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"");
    assert_eq!(
        entries(path.parent().unwrap()),
        ["file.bin"],
        "no temp files"
    );
}

#[cfg(unix)]
#[test]
fn atomic_write_replaces_the_inode_and_keeps_permissions() {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.txt");
    fs::write(&path, b"old contents").unwrap();
    fs::set_permissions(&path, fs::Permissions::from_mode(0o640)).unwrap();
    // A reader that opened the old file keeps seeing the old contents whole.
    let held = fs::File::open(&path).unwrap();
    let before = fs::metadata(&path).unwrap().ino();
    atomic_write(&path, b"new").unwrap();
    assert_ne!(
        fs::metadata(&path).unwrap().ino(),
        before,
        "renamed, not rewritten"
    );
    assert_eq!(fs::read(&path).unwrap(), b"new");
    let mut old = String::new();
    std::io::Read::read_to_string(&mut &held, &mut old).unwrap();
    assert_eq!(old, "old contents");
    assert_eq!(
        fs::metadata(&path).unwrap().permissions().mode() & 0o777,
        0o640
    );
    assert_eq!(entries(dir.path()), ["f.txt"]);
}

#[test]
fn atomic_write_from_many_threads_leaves_one_whole_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("race.bin");
    std::thread::scope(|s| {
        for t in 0..8u8 {
            let path = &path;
            s.spawn(move || {
                for _ in 0..20 {
                    atomic_write(path, &vec![t; 4096 + t as usize]).unwrap();
                }
            });
        }
    });
    let bytes = fs::read(&path).unwrap();
    let t = bytes[0];
    assert_eq!(bytes, vec![t; 4096 + t as usize]);
    assert_eq!(entries(dir.path()), ["race.bin"]);
}

#[test]
fn atomic_write_into_an_unwritable_location_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();

    // The parent "directory" is a regular file: nothing can be created below it.
    let blocker = dir.path().join("blocker");
    fs::write(&blocker, b"x").unwrap();
    let path = blocker.join("out.png");
    match atomic_write(&path, b"data") {
        Err(Error::Output { path: p, .. }) => assert_eq!(p, path),
        other => panic!("expected an output error, got {other:?}"),
    }
    assert_eq!(fs::read(&blocker).unwrap(), b"x");
    let err = wpng::write_png(&path, &pattern(2, 2, 3, 0), fmt(BitDepth::U8, 3)).unwrap_err();
    assert!(err.to_string().contains("out.png"), "{err}");

    // The target is a directory: the rename fails and the temporary file is removed.
    let target = dir.path().join("target.ktx2");
    fs::create_dir(&target).unwrap();
    fs::write(target.join("inside"), b"keep").unwrap();
    assert!(matches!(
        atomic_write(&target, b"data"),
        Err(Error::Output { .. })
    ));
    assert_eq!(entries(dir.path()), ["blocker", "target.ktx2"]);
    assert_eq!(entries(&target), ["inside"]);

    // No file name at all.
    assert!(matches!(
        atomic_write(Path::new("/"), b"data"),
        Err(Error::Output { .. })
    ));
}

#[cfg(unix)]
#[test]
fn atomic_write_into_a_read_only_directory_fails_cleanly() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let ro = dir.path().join("ro");
    fs::create_dir(&ro).unwrap();
    fs::set_permissions(&ro, fs::Permissions::from_mode(0o555)).unwrap();
    // Root (and some CI containers) ignore directory permissions: nothing to test there.
    let probe = ro.join("probe");
    if fs::write(&probe, b"").is_ok() {
        fs::remove_file(&probe).unwrap();
        fs::set_permissions(&ro, fs::Permissions::from_mode(0o755)).unwrap();
        eprintln!("skipped: directory permissions are not enforced for this user");
        return;
    }
    let path = ro.join("level.png");
    let r = atomic_write(&path, b"data");
    fs::set_permissions(&ro, fs::Permissions::from_mode(0o755)).unwrap();
    assert!(matches!(r, Err(Error::Output { .. })), "{r:?}");
    assert!(entries(&ro).is_empty());
}

/// `atomic_write`, a `Batch` and an `OutputPlan` never replace a file that is not a regular one:
/// a FIFO, a socket, a block device (nodes of the test's own) or a link to one is refused with
/// one line naming it, and stays as it was; a character device (a node with the null device's
/// numbers) is written through and stays the device. A file that becomes a FIFO between the
/// staging and the commit fails the commit, and nothing is replaced. Device nodes need root:
/// those kinds are skipped with a message elsewhere.
#[test]
fn special_files_are_never_replaced() {
    use pamip::write::{Batch, OutputPlan};
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let mut made: Vec<(String, &str)> = Vec::new();
    for (name, kind, what) in [
        ("fifo", "fifo", "a FIFO"),
        ("sock", "socket", "a socket"),
        ("blk", "block", "a block device"),
    ] {
        match make_special(&d.join(name), kind) {
            Ok(()) => {
                let link = format!("link-{name}");
                std::os::unix::fs::symlink(name, d.join(&link)).unwrap();
                made.push((name.to_string(), what));
                made.push((link, what));
            }
            Err(why) => println!("skipped {kind}: {why}"),
        }
    }
    let before = snapshot(d);
    for (name, what) in &made {
        let p = d.join(name);
        let link = name.starts_with("link-");
        let e = atomic_write(&p, b"x").unwrap_err().to_string();
        let is = if link {
            format!("a symbolic link to {what} (")
        } else {
            what.to_string()
        };
        assert!(
            e.starts_with(&format!("{}: cannot write: it is {is}", p.display())),
            "{e}"
        );
        let e = Batch::new().stage(&p, b"x").unwrap_err().to_string();
        assert!(e.contains(&format!("it is {is}")), "{e}");
        let e = OutputPlan::new().output(&p).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("{}: output is {is}", p.display())),
            "{e}"
        );
        assert!(!e.contains('\n'));
    }
    assert_eq!(snapshot(d), before, "a special file changed");
    // Became a FIFO after staging: the commit refuses it, replacing nothing.
    let late = d.join("late.bin");
    fs::write(&late, b"old").unwrap();
    let batch = Batch::new();
    batch.stage(&d.join("other.bin"), b"new").unwrap();
    batch.stage(&late, b"new").unwrap();
    fs::remove_file(&late).unwrap();
    if make_special(&late, "fifo").is_ok() {
        let e = batch.commit().unwrap_err().to_string();
        assert!(e.contains("late.bin: cannot write: it is a FIFO"), "{e}");
        assert!(
            !d.join("other.bin").exists(),
            "a file was replaced before the refusal"
        );
        assert!(!fs::read_dir(d).unwrap().any(|e| e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains(".tmp-")));
    }
    // A character device: written through by all three, never replaced.
    let null = d.join("null");
    if let Err(why) = make_special(&null, "null") {
        println!("skipped the character device: {why}");
        return;
    }
    std::os::unix::fs::symlink("null", d.join("link-null")).unwrap();
    let before = snapshot(d);
    for p in [null.clone(), d.join("link-null")] {
        atomic_write(&p, b"through").unwrap();
        let plan = OutputPlan::new();
        plan.output(&p).unwrap();
        plan.stage(&p, b"through").unwrap();
        plan.commit().unwrap();
        assert!(pamip::write::writes_through(&p));
    }
    assert_eq!(snapshot(d), before);
    assert_eq!(before[Path::new("null")], Entry::Other("char 1:3".into()));
    // Writing through a device that fails (a node with /dev/full's numbers) is an output error.
    let full = d.join("full");
    if make_special(&full, "full").is_ok() {
        let e = atomic_write(&full, b"x").unwrap_err().to_string();
        assert!(e.contains("No space left on device"), "{e}");
        assert!(matches!(
            atomic_write(&full, b"x"),
            Err(Error::Output { .. })
        ));
    }
}
