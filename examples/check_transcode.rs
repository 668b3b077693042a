//! Reads back the `KHR_texture_basisu` images of glTF assets with Basis Universal's own
//! transcoder: every level zstd-decoded and transcoded to RGBA8, level 0 compared with the
//! PNG/JPEG fallback. Used by `.ci/run`.
//!
//! ```sh
//! cargo run --release --example check_transcode -- ASSET_OR_DIR...
//! ```
//!
//! Prints one line per texture and "N passed, M failed"; exits 1 when a texture fails (a
//! level does not transcode, or level 0 differs from the fallback by an RMSE above 10 steps of
//! 255 for UASTC, 40 for ETC1S; a chain written without its top levels, `--max-texel-density`,
//! is checked for its levels only).

use std::path::PathBuf;

const MAX_RMSE: f64 = 10.0;
/// ETC1S at quality 128 on the sample scene's noisy procedural textures: about 28 steps
/// (ETC1S shares one colour line per block half across the chain's codebook).
const MAX_RMSE_ETC1S: f64 = 40.0;

fn main() {
    let mut files: Vec<PathBuf> = Vec::new();
    for a in std::env::args().skip(1) {
        let p = PathBuf::from(a);
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(&p)
                .expect("readable directory")
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| matches!(f.extension().and_then(|e| e.to_str()), Some("gltf" | "glb")))
                .collect();
            v.sort();
            files.extend(v);
        } else {
            files.push(p);
        }
    }
    let (mut passed, mut failed) = (0, 0);
    for f in &files {
        match pamip::asset::verify::check_asset(f) {
            Ok(checks) if checks.is_empty() => {
                println!("--   {}: no KHR_texture_basisu texture", f.display())
            }
            Ok(checks) => {
                for c in checks {
                    let bound = if c.etc1s { MAX_RMSE_ETC1S } else { MAX_RMSE };
                    let ok = c.level0_rmse.is_none_or(|r| r <= bound);
                    if ok {
                        passed += 1;
                    } else {
                        failed += 1;
                    }
                    let against = match (c.level0_rmse, c.level0_max) {
                        (Some(r), Some(m)) => format!("level 0 vs fallback RMSE {r:.2}, max {m}"),
                        _ => format!("{} top levels dropped", c.dropped),
                    };
                    println!(
                        "{} {} texture {}: {} levels transcoded to RGBA ({}x{} .. 1x1, {}), {} bytes; {against}",
                        if ok { "ok  " } else { "FAIL" },
                        f.display(),
                        c.texture,
                        c.levels.len(),
                        c.levels[0][0],
                        c.levels[0][1],
                        if c.srgb { "sRGB" } else { "linear" },
                        c.bytes,
                    );
                }
            }
            Err(e) => {
                failed += 1;
                println!("FAIL {}: {e}", f.display());
            }
        }
    }
    println!("{passed} passed, {failed} failed");
    std::process::exit(if failed == 0 && !files.is_empty() {
        0
    } else {
        1
    });
}
