//! `pamip gltf`: a glTF asset in, the same asset out with every texture's chain in KTX2
//! (Basis Universal UASTC, `KHR_texture_basisu`) or DDS (BC7, `MSFT_texture_dds`).

use std::path::{Path, PathBuf};

use super::progress;
use clap::Args;
use pamip::asset::{self, GltfOptions, GltfReport};
use pamip::channels::AlphaMode;
use pamip::encode::Codec;
use pamip::Method;

#[derive(Args, Debug, Clone)]
pub struct GltfArgs {
    /// The asset: glTF 2.0 (.gltf with its files, or .glb).
    pub input: PathBuf,
    /// The new asset (.glb or .gltf, by extension). Default: <input stem>.pamip.<input
    /// extension> beside the input.
    #[arg(long, short = 'o', value_name = "OUT")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub settings: GltfSettings,
    /// Memory budget, such as 4GiB, 512MiB or 8GB (default: the machine's physical memory).
    /// The memory each texture's run needs is estimated before the texture is decoded; one
    /// that would need more stops with an error that says how much, and nothing is written.
    #[arg(long, value_name = "SIZE", value_parser = super::parse_size)]
    pub max_memory: Option<u64>,
    /// Print the report as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The processing options `pamip gltf` and `pamip batch` share.
#[derive(Args, Debug, Clone)]
pub struct GltfSettings {
    /// Mip method for every texture.
    #[arg(long, short = 'm', value_name = "NAME", value_parser = super::parse_method, default_value = pamip::method::DEFAULT_METHOD.name())]
    pub method: Method,
    /// uastc: KTX2 with Basis Universal UASTC, zstd-supercompressed (KHR_texture_basisu);
    /// etc1s: KTX2 with Basis Universal ETC1S, BasisLZ (KHR_texture_basisu; normal maps stay
    /// UASTC, see --normal-codec); bc7: DDS with BC7 (BC4 for one-channel occlusion)
    /// (MSFT_texture_dds); none: DDS with uncompressed RGBA8 (MSFT_texture_dds). The
    /// PNG/JPEG stays as the fallback source.
    #[arg(long, value_name = "CODEC", value_parser = parse_codec, default_value = "uastc")]
    pub codec: Codec,
    /// Codec of normal maps when --codec is uastc or etc1s: uastc or etc1s. Default: --codec,
    /// except uastc with --codec etc1s (ETC1S's shared codebooks bend normals).
    #[arg(long, value_name = "CODEC", value_parser = parse_codec)]
    pub normal_codec: Option<Codec>,
    /// Alpha of colour textures: straight, or premultiplied (colour weighted by alpha while
    /// filtering, so transparent texels add no colour; the output stays straight).
    #[arg(long, value_name = "MODE", value_parser = parse_alpha, default_value = "straight")]
    pub alpha: AlphaMode,
    /// Keep the alpha-test coverage of level 0 at every level of base-colour textures with
    /// this reference. Default: each MASK material's alphaCutoff.
    #[arg(long, value_name = "REF")]
    pub alpha_coverage: Option<f32>,
    /// Do not adjust the alpha of MASK materials' base-colour textures.
    #[arg(long)]
    pub no_mask_coverage: bool,
    /// Texels per metre that a texture's median density over its surface may reach (see
    /// `pamip inspect`): a denser texture is written without its top levels (level k becomes
    /// level 0), as few as bring the median to at most T. The PNG/JPEG fallback stays whole.
    #[arg(long, value_name = "T", value_parser = super::parse_texel_density)]
    pub max_texel_density: Option<f64>,
    /// Leave the roughness of metallic-roughness textures as filtered. By default, for every
    /// material with a normal map and a metallic-roughness texture (same texCoord), the
    /// roughness (G) of levels 1 and up absorbs the normal map's variance over each texel's
    /// footprint on the surface (specular anti-aliasing).
    #[arg(long)]
    pub no_specular_aa: bool,
    #[command(flatten)]
    pub process: super::ProcessArgs,
    #[command(flatten)]
    pub encoder: super::CodecArgs,
}

impl GltfSettings {
    pub fn options(&self) -> anyhow::Result<GltfOptions> {
        Ok(GltfOptions {
            method: self.method,
            codec: self.codec,
            normal_codec: self.normal_codec,
            settings: self.encoder.settings(),
            alpha: self.alpha,
            alpha_coverage: self.alpha_coverage,
            mask_coverage: !self.no_mask_coverage,
            process: self.process.options()?,
            max_texel_density: self.max_texel_density,
            specular_aa: !self.no_specular_aa,
        })
    }
}

pub fn parse_codec(s: &str) -> Result<Codec, String> {
    s.parse()
}

pub fn parse_alpha(s: &str) -> Result<AlphaMode, String> {
    s.parse()
}

/// `<stem>.pamip.<ext>` beside the input.
pub fn default_output(input: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "asset".into());
    let ext = input
        .extension()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "glb".into());
    input.with_file_name(format!("{stem}.pamip.{ext}"))
}

pub fn run(a: GltfArgs) -> anyhow::Result<()> {
    let out = a.out.clone().unwrap_or_else(|| default_output(&a.input));
    let opts = a.settings.options()?;
    let bar = progress::bar(1, progress::TEMPLATE);
    let limits = pamip::limits::Limits {
        max_memory: a.max_memory,
    };
    let report = asset::process_gltf(&a.input, &out, &opts, &limits, &mut |done, total, what| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
            b.set_message(what.to_string());
        }
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let report = report?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_report(&report);
    }
    Ok(())
}

pub fn print_report(r: &GltfReport) {
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "{} -> {}: {} chain{} ({}, {})",
        r.input.display(),
        r.output.display(),
        r.images.len(),
        if r.images.len() == 1 { "" } else { "s" },
        r.codec,
        r.extension
    );
    for i in &r.images {
        let textures: Vec<String> = i.textures.iter().map(|t| t.to_string()).collect();
        let dropped = match i.levels_dropped {
            0 => String::new(),
            k => format!(
                "  {k} top level{} dropped (median {:.0} texels/m), {} bytes of GPU memory saved",
                if k == 1 { "" } else { "s" },
                i.texel_density.median,
                i.gpu_bytes_saved
            ),
        };
        println!(
            "  texture {:<5} {:<18} {:>5}x{:<5} {:>2} levels  {:<7} {:<10} edges u={} v={}  {:>9} bytes  {:.2} s{dropped}",
            textures.join(","),
            i.role,
            i.width,
            i.height,
            i.levels,
            i.color.to_string(),
            i.format,
            i.edges.u,
            i.edges.v,
            i.bytes,
            i.seconds
        );
        if let Some(f) = &i.roughness_from {
            println!(
                "    roughness (G) of levels 1..{} absorbs the variance of normal texture {} \
                 (image {}, scale {}; {})",
                i.levels.saturating_sub(1),
                f.normal_texture,
                f.normal_image,
                f.scale,
                f.model
            );
        }
    }
    println!("{} files written in {:.2} s", r.files.len(), r.seconds);
}
