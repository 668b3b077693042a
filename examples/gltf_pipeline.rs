//! The asset-pipeline step from the library: make a glTF scene (the built-in sample: base
//! colour, normal and ORM maps on one atlas; and the transformed sample: `KHR_texture_transform`
//! required, material extensions' textures), then run `pamip gltf`'s processing on them with
//! every codec.
//!
//! ```sh
//! cargo run --release --example gltf_pipeline -- OUT_DIR [SIZE]
//! ```
//!
//! Writes `OUT_DIR/in/sample.gltf` (+ .bin, PNGs), `OUT_DIR/in/sample.glb`,
//! `OUT_DIR/in/transformed.gltf` (+ .bin, PNGs) and `OUT_DIR/in/transformed.glb`, and in
//! `OUT_DIR/out/`: `sample.uastc.gltf` (+ KTX2 files), `sample.uastc.glb`, `sample.bc7.glb`,
//! `sample.etc1s.glb` (normal map in UASTC), `sample.none.gltf` (+ DDS files),
//! `transformed.uastc.glb`, `transformed.bc7.gltf` (+ DDS files).

use std::path::PathBuf;

use pamip::asset::{process_gltf, sample, GltfOptions};
use pamip::encode::Codec;
use pamip::Method;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(args.next().ok_or("usage: gltf_pipeline OUT_DIR [SIZE]")?);
    let size: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(128);

    let gltf = sample::write_sample(&dir.join("in"), size, false)?;
    let glb = sample::write_sample(&dir.join("in"), size, true)?;
    let t_gltf = sample::write_transformed_sample(&dir.join("in"), size, false)?;
    let t_glb = sample::write_transformed_sample(&dir.join("in"), size, true)?;
    println!(
        "inputs: {}, {}, {} and {}",
        gltf.display(),
        glb.display(),
        t_gltf.display(),
        t_glb.display()
    );

    let out = dir.join("out");
    for (input, codec, name) in [
        (&gltf, Codec::Uastc, "sample.uastc.gltf"),
        (&glb, Codec::Uastc, "sample.uastc.glb"),
        (&glb, Codec::Bc7, "sample.bc7.glb"),
        (&glb, Codec::Etc1s, "sample.etc1s.glb"),
        (&gltf, Codec::None, "sample.none.gltf"),
        (&t_glb, Codec::Uastc, "transformed.uastc.glb"),
        (&t_gltf, Codec::Bc7, "transformed.bc7.gltf"),
    ] {
        let opts = GltfOptions {
            method: Method::PamBox,
            codec,
            ..GltfOptions::default()
        };
        let limits = pamip::limits::Limits::default();
        let report = process_gltf(input, &out.join(name), &opts, &limits, &mut |_, _, _| {})?;
        println!(
            "{name}: {} chains ({})",
            report.images.len(),
            report.extension
        );
        for i in &report.images {
            println!(
                "  textures {:?} {:<18} {}x{} {} levels {:<6} {:<9} {} triangles, {} bytes",
                i.textures,
                i.role,
                i.width,
                i.height,
                i.levels,
                i.color,
                i.format,
                i.triangles,
                i.bytes
            );
        }
        for w in &report.warnings {
            println!("  warning: {w}");
        }
    }
    Ok(())
}
