//! `pamip inspect`: each texture's uses, size, texels touched, charts and texel density over
//! the surface, as a table or JSON (`pamip::asset::inspect`).

use std::path::PathBuf;

use clap::Args;
use pamip::asset::inspect::{self, InspectOptions, InspectReport};
use pamip::EdgeMode;

#[derive(Args, Debug)]
pub struct InspectArgs {
    /// The asset: Wavefront OBJ, glTF 2.0 (.gltf) or GLB.
    pub asset: PathBuf,
    /// Also say, per texture, the size at which its median density would be T texels per
    /// metre (per unit of the scene's coordinates; glTF's unit is the metre), and how many top
    /// levels `pamip gltf --max-texel-density T` would drop.
    #[arg(long, value_name = "T", value_parser = super::parse_texel_density)]
    pub texel_density: Option<f64>,
    /// OBJ only: the texture image (default: the MTL's map_Kd).
    #[arg(long, short = 't', value_name = "IMAGE")]
    pub texture: Option<PathBuf>,
    /// OBJ only: the edge mode, repeat, clamp or mirror (default repeat).
    #[arg(long, value_name = "MODE", value_parser = super::parse_edge)]
    pub edge: Option<EdgeMode>,
    /// Memory budget of the measurement (as in generate).
    #[arg(long, value_name = "SIZE", value_parser = super::parse_size)]
    pub max_memory: Option<u64>,
    /// Print the report as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: InspectArgs) -> anyhow::Result<()> {
    let opts = InspectOptions {
        texture: a.texture,
        edge: a.edge,
        texel_density: a.texel_density,
    };
    let limits = pamip::limits::Limits {
        max_memory: a.max_memory,
    };
    let report = inspect::inspect(&a.asset, &opts, &limits)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_report(&report);
    }
    Ok(())
}

fn print_report(r: &InspectReport) {
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "{}: {} texture{} (texel density in texels per metre, weighted by surface area)",
        r.input.display(),
        r.textures.len(),
        if r.textures.len() == 1 { "" } else { "s" },
    );
    let target = r.textures.iter().find_map(|t| t.target);
    let fit = match target {
        Some(t) => format!("  at {} texels/m", t.texel_density),
        None => String::new(),
    };
    let wi = r
        .textures
        .iter()
        .map(|t| t.image.len())
        .max()
        .unwrap_or(0)
        .max(5);
    println!(
        "  {:<8} {:<wi$} {:>11} {:>8} {:>7} {:>10} {:>10} {:>10}{fit}",
        "texture", "image", "size", "touched", "charts", "p5", "median", "p95"
    );
    for t in &r.textures {
        let textures: Vec<String> = t.textures.iter().map(|t| t.to_string()).collect();
        let textures = if textures.is_empty() {
            "-".to_string()
        } else {
            textures.join(",")
        };
        let fit = match t.target {
            Some(x) => format!(
                "  {}x{} (drop {} level{})",
                x.size[0],
                x.size[1],
                x.levels_to_drop,
                if x.levels_to_drop == 1 { "" } else { "s" }
            ),
            None => String::new(),
        };
        let d = &t.density;
        println!(
            "  {:<8} {:<wi$} {:>11} {:>7.1}% {:>7} {:>10.1} {:>10.1} {:>10.1}{fit}",
            textures,
            t.image,
            format!("{}x{}", t.width, t.height),
            100.0 * t.touched,
            d.charts,
            d.p5,
            d.median,
            d.p95,
        );
        for u in &t.uses {
            let transform = match &u.transform {
                Some(x) => format!(
                    ", KHR_texture_transform offset {:?} rotation {} scale {:?}",
                    x.offset, x.rotation, x.scale
                ),
                None => String::new(),
            };
            println!(
                "           material {} {} ({}: {}), TEXCOORD_{}{transform}",
                u.material,
                u.slot,
                u.role.name(),
                u.reads,
                u.tex_coord,
            );
        }
    }
    println!("{:.2} s", r.seconds);
}
