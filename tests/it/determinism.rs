//! Determinism through the binary: the same input and options give byte-identical outputs with
//! 1, 2 and 8 threads and from one run to the next, on a mesh where the order of floating-point
//! sums would show (thousands of overlapping triangles of different densities, a float texture
//! whose chains are stored as `f32` in KTX2), for every method.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

type Tri = (Vec<(f64, f64, f64)>, Vec<(f64, f64)>);

/// Overlapping triangles all over the texture (and across its borders), each with its own 3-D
/// size, so every texel sums many contributions of very different magnitudes; `order_seed`
/// shuffles them.
fn triangles(order_seed: u64) -> Vec<Tri> {
    let mut s = 0x2545f4914f6cdd1du64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut tris = Vec::new();
    for _ in 0..3000 {
        let (cu, cv) = (next() * 1.2 - 0.1, next() * 1.2 - 0.1);
        let r = 0.02 + 0.15 * next();
        let scale = 10f64.powf(next() * 6.0 - 3.0);
        let a = next() * std::f64::consts::TAU;
        let uv: Vec<(f64, f64)> = (0..3)
            .map(|k| {
                let t = a + k as f64 * 2.1 + next() * 0.5;
                (cu + r * t.cos(), cv + r * t.sin())
            })
            .collect();
        let pos: Vec<(f64, f64, f64)> = uv
            .iter()
            .map(|&(u, v)| (u * scale, v * scale * (1.0 + next()), next() * scale))
            .collect();
        tris.push((pos, uv));
    }
    // A different order of the same triangles (to show that order matters to the sums).
    if order_seed != 0 {
        let mut s = order_seed;
        for i in (1..tris.len()).rev() {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            tris.swap(i, (s >> 33) as usize % (i + 1));
        }
    }
    tris
}

fn mesh(tris: &[Tri]) -> pamip::Mesh {
    let triangles = tris
        .iter()
        .map(|(p, t)| pamip::Triangle {
            pos: [0, 1, 2].map(|k| glam::DVec3::new(p[k].0, p[k].1, p[k].2)),
            uv: [0, 1, 2].map(|k| glam::DVec2::new(t[k].0, t[k].1)),
        })
        .collect();
    pamip::Mesh { triangles }
}

fn obj(tris: &[Tri]) -> String {
    let mut out = String::new();
    for (pos, uv) in tris {
        for p in pos {
            out.push_str(&format!("v {:.17e} {:.17e} {:.17e}\n", p.0, p.1, p.2));
        }
        for t in uv {
            out.push_str(&format!("vt {:.17e} {:.17e}\n", t.0, 1.0 - t.1));
        }
    }
    for i in 0..tris.len() {
        let k = 3 * i + 1;
        out.push_str(&format!(
            "f {k}/{k} {}/{} {}/{}\n",
            k + 1,
            k + 1,
            k + 2,
            k + 2
        ));
    }
    out
}

fn texture(path: &Path) {
    let img = image::Rgba32FImage::from_fn(48, 40, |x, y| {
        let f = |k: u32| ((x * 7 + y * 13 + k * 5) % 17) as f32 / 16.0;
        image::Rgba([f(0), f(1) * 3.0, f(2) * 0.25, 1.0])
    });
    image::DynamicImage::from(img).save(path).unwrap();
}

fn run(
    mesh: &Path,
    tex: &Path,
    out: &Path,
    threads: usize,
    edge: &str,
) -> BTreeMap<String, Vec<u8>> {
    run_with(mesh, tex, out, threads, edge, &["-f", "ktx2", "-f", "png"])
}

fn run_with(
    mesh: &Path,
    tex: &Path,
    out: &Path,
    threads: usize,
    edge: &str,
    extra: &[&str],
) -> BTreeMap<String, Vec<u8>> {
    let o = Command::new(env!("CARGO_BIN_EXE_pamip"))
        .args([
            "generate",
            mesh.to_str().unwrap(),
            "-t",
            tex.to_str().unwrap(),
        ])
        .args(["--edge", edge, "-o", out.to_str().unwrap()])
        .args(extra)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut files = BTreeMap::new();
    for e in std::fs::read_dir(out).unwrap() {
        let p = e.unwrap().path();
        files.insert(
            p.file_name().unwrap().to_string_lossy().into_owned(),
            std::fs::read(&p).unwrap(),
        );
    }
    std::fs::remove_dir_all(out).unwrap();
    files
}

#[test]
fn outputs_are_byte_identical_for_1_2_and_8_threads_and_every_run() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("m.obj"), obj(&triangles(0))).unwrap();
    texture(&d.join("t.exr"));
    let (mesh, tex, out) = (d.join("m.obj"), d.join("t.exr"), d.join("out"));

    for edge in ["repeat", "mirror"] {
        let reference = run(&mesh, &tex, &out, 1, edge);
        // Every method, PNG levels and one KTX2 per method.
        for m in pamip::Method::ALL {
            assert!(reference.contains_key(&format!("t.{m}.ktx2")), "{m}");
        }
        for threads in [2, 8, 2] {
            let got = run(&mesh, &tex, &out, threads, edge);
            assert_eq!(
                got.keys().collect::<Vec<_>>(),
                reference.keys().collect::<Vec<_>>()
            );
            for (name, bytes) in &reference {
                assert!(
                    &got[name] == bytes,
                    "{edge}: {name} differs between 1 and {threads} threads"
                );
            }
        }
    }
}

/// Basis Universal's multithreaded stages (UASTC RDO splits levels by thread count; ETC1S
/// builds its codebooks on every thread): the KTX2 bytes are the same for 1, 2 and 8 threads.
#[test]
fn basis_encodings_are_byte_identical_for_1_2_and_8_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("m.obj"), obj(&triangles(0))).unwrap();
    // 8-bit, large enough for RDO to split level 0 into parts.
    let img = image::RgbImage::from_fn(256, 192, |x, y| {
        let f = |k: u32| (((x / 3) * 7 + (y / 5) * 13 + k * 5) % 17 * 15) as u8;
        image::Rgb([f(0), f(1), f(2)])
    });
    img.save(d.join("t.png")).unwrap();
    let (mesh, tex, out) = (d.join("m.obj"), d.join("t.png"), d.join("out"));
    for codec in [
        &[
            "--codec",
            "uastc",
            "--uastc-rdo",
            "1",
            "--uastc-rdo-dict",
            "1024",
        ][..],
        &["--codec", "etc1s", "--etc1s-quality", "128"][..],
    ] {
        let mut args = vec!["-f", "ktx2", "-m", "pam-box", "-m", "box"];
        args.extend_from_slice(codec);
        let reference = run_with(&mesh, &tex, &out, 1, "repeat", &args);
        assert_eq!(reference.len(), 2, "{codec:?}");
        for threads in [2, 8] {
            let got = run_with(&mesh, &tex, &out, threads, "repeat", &args);
            assert!(
                got == reference,
                "{codec:?}: 1 and {threads} threads differ"
            );
        }
    }
}

/// The same mesh in the library: the surface each texel carries (`f64`) changes in its last bits
/// when the triangles come in another order, so a summation order that followed the threads
/// would show; with 1, 2 and 8 threads it is bit-identical, and so is every method's chain.
#[test]
fn summation_order_shows_and_threads_do_not_change_it() {
    let (w, h) = (48, 40);
    let edges = pamip::Edges::both(pamip::EdgeMode::Repeat);
    let areas = |tris: &[Tri], threads: usize| {
        crate::common::on_threads(threads, || {
            let m = pamip::SurfaceMeasure::new(&mesh(tris), w, h, edges);
            let bits: Vec<u64> = m.texel_areas().iter().map(|a| a.to_bits()).collect();
            let img = image_of(w, h);
            let b = pamip::method::MipBuilder::new(&img, edges).with_measure(&m);
            let chains: Vec<Vec<u32>> = pamip::Method::ALL
                .iter()
                .map(|&me| {
                    let c = b.build(me).unwrap();
                    c.levels
                        .iter()
                        .flat_map(|l| l.data.iter().map(|x| x.to_bits()))
                        .collect()
                })
                .collect();
            (bits, chains)
        })
    };
    let tris = triangles(0);
    let one = areas(&tris, 1);
    for threads in [2, 8] {
        assert!(areas(&tris, threads) == one, "{threads} threads");
    }
    let shuffled = areas(&triangles(7), 2);
    let differ = one
        .0
        .iter()
        .zip(&shuffled.0)
        .filter(|(a, b)| a != b)
        .count();
    assert!(differ > 10, "only {differ} texel areas depend on the order");
}

fn image_of(w: usize, h: usize) -> pamip::Image {
    let mut img = pamip::Image::new(w, h, 3);
    for (i, x) in img.data.iter_mut().enumerate() {
        *x = ((i * 37) % 101) as f32 / 100.0;
    }
    img
}

/// Own gutters (docs/design.md section 3): on an atlas whose background continues its charts
/// (so the continuation test and `box`'s chain enter every surface method's chain), every
/// method's PNG levels and UASTC KTX2 are the same bytes for 1, 2 and 8 threads; the report
/// says the empty space was kept.
#[test]
fn own_gutters_are_byte_identical_for_1_2_and_8_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let atlas = crate::common::atlas();
    let tris: Vec<Tri> = atlas
        .triangles
        .iter()
        .map(|t| {
            (
                t.pos.iter().map(|p| (p.x, p.y, p.z)).collect(),
                t.uv.iter().map(|u| (u.x, u.y)).collect(),
            )
        })
        .collect();
    std::fs::write(d.join("m.obj"), obj(&tris)).unwrap();
    let (w, h) = (93, 70);
    let edges = pamip::Edges::both(pamip::EdgeMode::Repeat);
    let img = crate::common::painted_atlas(&atlas, w, h, edges, &[0.95, 0.9, 0.85], 11);
    let png = image::RgbImage::from_fn(w as u32, h as u32, |x, y| {
        let t = img.texel(x as usize, y as usize);
        image::Rgb([0, 1, 2].map(|k| (t[k] * 255.0).round() as u8))
    });
    png.save(d.join("t.png")).unwrap();
    let (mesh, tex, out) = (d.join("m.obj"), d.join("t.png"), d.join("out"));
    let args = ["-f", "ktx2", "-f", "png", "--codec", "uastc", "--json"];
    let reference = run_with(&mesh, &tex, &out, 1, "repeat", &args);
    for m in pamip::Method::ALL {
        assert!(reference.contains_key(&format!("t.{m}.ktx2")), "{m}");
    }
    for threads in [2, 8] {
        let got = run_with(&mesh, &tex, &out, threads, "repeat", &args);
        assert!(got == reference, "1 and {threads} threads differ");
    }
    // The report (stdout) says the background continues its charts.
    let o = Command::new(env!("CARGO_BIN_EXE_pamip"))
        .args([
            "generate",
            mesh.to_str().unwrap(),
            "-t",
            tex.to_str().unwrap(),
        ])
        .args([
            "-m",
            "pam-box",
            "-f",
            "png",
            "--json",
            "-o",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let own = &report["own_gutter"];
    assert!(own["own_texels"].as_u64().unwrap() > 0, "{own}");
    assert_eq!(own["own_texels"], own["empty_texels"], "{own}");
}
