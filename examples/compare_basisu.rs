//! Size and speed against the Basis Universal CLI, on the SAME levels: pamip makes a chain
//! (`pamip generate -m METHOD -f png`), and both pamip (`pamip generate ... -f ktx2 --codec`)
//! and `basisu` encode those levels with the same settings; each tool's output is decoded
//! back and compared with the levels it was given. Run by `scripts/compare-basisu`.
//!
//! ```sh
//! cargo run --release --example compare_basisu -- BASISU MESH [MESH...]
//! ```
//!
//! Settings (both tools, all threads): UASTC level 2 + zstd 18; the same with RDO lambda 1.0
//! and a 4096-byte dictionary; ETC1S quality 128, compression level 1. basisu gets the levels
//! as one image per file: UASTC as `-individual -ktx2` (one KTX2 per level, zstd per level as
//! in one file; its size is the levels' bytes plus pamip's container overhead), ETC1S as
//! `-tex_array` (one `.basis` holding every level with ONE set of codebooks, as a mipmapped
//! file has), re-contained as KTX2 by pamip's writer for its size. Wall time: the whole
//! `pamip generate` (load, measure, chain, encode, write) against basisu's whole run on the PNG
//! levels, each the fastest of `REPEAT` runs (default 3; single runs on a shared 2-core machine
//! vary by 30% or more). RMSE: 8-bit units over RGB, per level, decoded against the given level.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::run;

use pamip::asset::verify::{decode_basis_ktx2, decode_uastc_ktx2};

/// One setting in both tools' words, each as parts to be joined.
struct Setting {
    name: &'static str,
    pamip: &'static [&'static [&'static str]],
    basisu: &'static [&'static [&'static str]],
    etc1s: bool,
}

const SETTINGS: [Setting; 3] = [
    Setting {
        name: "UASTC 2",
        pamip: &[common::UASTC_2_PAMIP],
        basisu: &[common::UASTC_2_BASISU],
        etc1s: false,
    },
    Setting {
        name: "UASTC 2 RDO 1.0/4096",
        pamip: &[
            common::UASTC_2_PAMIP,
            &["--uastc-rdo", "1", "--uastc-rdo-dict", "4096"],
        ],
        basisu: &[
            common::UASTC_2_BASISU,
            &["-uastc_rdo_l", "1", "-uastc_rdo_d", "4096"],
        ],
        etc1s: false,
    },
    Setting {
        name: "ETC1S q128 c1",
        pamip: &[&[
            "--codec",
            "etc1s",
            "--etc1s-quality",
            "128",
            "--etc1s-level",
            "1",
        ]],
        basisu: &[&["-q", "128", "-comp_level", "1", "-tex_array"]],
        etc1s: true,
    },
];

/// Per-level RGB RMSE (8-bit units) of decoded levels against the given PNGs.
fn rmse(decoded: &[(usize, usize, Vec<u8>)], given: &[image::RgbaImage]) -> Vec<f64> {
    decoded
        .iter()
        .zip(given)
        .map(|((w, h, d), g)| {
            assert_eq!((*w as u32, *h as u32), g.dimensions());
            let (mut sq, mut n) = (0.0, 0usize);
            for (a, b) in d.chunks_exact(4).zip(g.as_raw().chunks_exact(4)) {
                for k in 0..3 {
                    sq += (f64::from(a[k]) - f64::from(b[k])).powi(2);
                    n += 1;
                }
            }
            (sq / n as f64).sqrt()
        })
        .collect()
}

fn ktx2_level_bytes(file: &[u8]) -> usize {
    ktx2::Reader::new(file)
        .expect("KTX2")
        .levels()
        .map(|l| l.data.len())
        .sum()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: compare_basisu BASISU MESH [MESH...]");
        std::process::exit(2);
    }
    let basisu = PathBuf::from(&args[0]);
    let pamip = common::pamip_binary();
    let method = std::env::var("METHOD").unwrap_or_else(|_| "pam-box".into());
    let repeat: usize = std::env::var("REPEAT")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(3)
        .max(1);
    let tmp = tempfile::tempdir().unwrap();
    println!(
        "| asset | setting | tool | file bytes | wall s | level RMSE 0 / 1 / 2 / 3 (8-bit) | render RMSE (eval, aniso 16) |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for mesh in &args[1..] {
        let mesh = Path::new(mesh);
        let asset = mesh.file_stem().unwrap().to_string_lossy().into_owned();
        let levels_dir = tmp.path().join(format!("{asset}-levels"));
        // `pamip generate MESH -m METHOD -f FORMAT -o OUT`.
        let generate = |format: &str, out: &Path| {
            let mut cmd = Command::new(&pamip);
            let args = [
                "generate",
                mesh.to_str().unwrap(),
                "-m",
                &method,
                "-f",
                format,
            ];
            cmd.args(args).arg("-o").arg(out);
            cmd
        };
        run(&mut generate("png", &levels_dir));
        let mut pngs: Vec<PathBuf> = std::fs::read_dir(&levels_dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        let level_of = |p: &Path| -> usize {
            let s = p.file_stem().unwrap().to_string_lossy();
            s.rsplit("mip").next().unwrap().parse().unwrap()
        };
        pngs.sort_by_key(|p| level_of(p));
        let given: Vec<image::RgbaImage> = pngs
            .iter()
            .map(|p| image::open(p).unwrap().to_rgba8())
            .collect();
        for s in &SETTINGS {
            // pamip, end to end.
            let out = tmp.path().join(format!("{asset}-pamip"));
            let mut secs = f64::INFINITY;
            for _ in 0..repeat {
                std::fs::remove_dir_all(&out).ok();
                secs = secs.min(run(generate("ktx2", &out).args(s.pamip.concat())));
            }
            let file = std::fs::read(
                std::fs::read_dir(&out)
                    .unwrap()
                    .next()
                    .unwrap()
                    .unwrap()
                    .path(),
            )
            .unwrap();
            let (dec, _) = decode_basis_ktx2(&file).unwrap();
            let dec: Vec<_> = dec
                .into_iter()
                .map(|l| (l.width, l.height, l.rgba))
                .collect();
            let pamip_rmse = rmse(&dec, &given);
            let overhead = file.len() - ktx2_level_bytes(&file);
            // Render error of the same chain decoded back, through pamip eval.
            let ev = tmp.path().join(format!("{asset}-eval"));
            let mut ea = vec![
                "eval",
                mesh.to_str().unwrap(),
                "-m",
                &method,
                "--aniso",
                "16",
            ];
            ea.extend_from_slice(&[
                "--size",
                "256",
                "--distances",
                "6",
                "--images",
                "0",
                "--json",
            ]);
            ea.extend_from_slice(&s.pamip.concat());
            let o = Command::new(&pamip)
                .args(&ea)
                .arg("-o")
                .arg(&ev)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            let render = j["summary"][0]["rmse"].as_f64().unwrap();
            std::fs::remove_dir_all(&out).ok();
            std::fs::remove_dir_all(&ev).ok();

            // basisu on the same levels.
            let bdir = tmp.path().join(format!("{asset}-basisu"));
            let mut bsecs = f64::INFINITY;
            for _ in 0..repeat {
                std::fs::remove_dir_all(&bdir).ok();
                std::fs::create_dir_all(&bdir).unwrap();
                let mut cmd = Command::new(&basisu);
                cmd.current_dir(&bdir).args(s.basisu.concat()).args(&pngs);
                if s.etc1s {
                    cmd.args(["-output_file", "levels.basis"]);
                }
                bsecs = bsecs.min(run(&mut cmd));
            }
            let (bbytes, bdec) = if s.etc1s {
                let basis = std::fs::read(bdir.join("levels.basis")).unwrap();
                let ktx = pamip::write::ktx2_block::ktx2_of_basis_file(&basis, true).unwrap();
                let (d, _) = decode_basis_ktx2(&ktx).unwrap();
                (
                    ktx.len(),
                    d.into_iter()
                        .map(|l| (l.width, l.height, l.rgba))
                        .collect::<Vec<_>>(),
                )
            } else {
                let mut total = overhead;
                let mut d = Vec::new();
                for p in &pngs {
                    let f = bdir.join(p.with_extension("ktx2").file_name().unwrap());
                    let bytes = std::fs::read(&f).unwrap();
                    total += ktx2_level_bytes(&bytes);
                    let (l, _) = decode_uastc_ktx2(&bytes).unwrap();
                    d.push((l[0].width, l[0].height, l[0].rgba.clone()));
                }
                (total, d)
            };
            let basisu_rmse = rmse(&bdec, &given);
            std::fs::remove_dir_all(&bdir).ok();
            let fmt = |r: &[f64]| {
                r.iter()
                    .take(4)
                    .map(|x| format!("{x:.2}"))
                    .collect::<Vec<_>>()
                    .join(" / ")
            };
            println!(
                "| {asset} | {} | pamip | {} | {secs:.2} | {} | {render:.5} |",
                s.name,
                file.len(),
                fmt(&pamip_rmse)
            );
            println!(
                "| {asset} | {} | basisu | {bbytes} | {bsecs:.2} | {} | - |",
                s.name,
                fmt(&basisu_rmse)
            );
        }
    }
}
