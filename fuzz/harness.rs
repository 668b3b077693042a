//! The bodies of the fuzz targets, shared with the regression tests (`tests/robustness.rs`
//! includes this file): each takes arbitrary bytes and panics only on a bug.
//!
//! - [`obj`]: the bytes as an OBJ file (material libraries resolve below a directory that does
//!   not exist).
//! - [`gltf`]: the bytes as a `.gltf` or `.glb` file, and its embedded texture decoded.
//! - [`measure`]: the bytes as a texture size, edge modes, a set of methods and up to 64
//!   triangles whose coordinates are drawn from small grid values, special values (zero,
//!   subnormal, huge, non-finite, around the UV limit) and raw `f32` bit patterns; the surface
//!   measurement and every chosen method must stay finite and in range.

#![allow(dead_code)]

use std::path::Path;

use glam::{DVec2, DVec3};
use pamip::measure::Needs;
use pamip::mesh::{LoadOptions, TextureRef};
use pamip::{EdgeMode, Edges, Error, Image, Mesh, Method, SurfaceMeasure, Triangle};

/// Mesh files "live" here; nothing exists below it.
pub const DIR: &str = "/nonexistent-pamip-fuzz";

fn check_error(e: &Error, path: &Path) {
    let s = e.to_string();
    assert!(!s.contains('\n'), "error on more than one line: {s}");
    match e {
        Error::Input { .. } => {
            let name = path.display().to_string();
            assert!(s.starts_with(&name), "error does not name {name}: {s}");
        }
        Error::Limit(_) => {}
        other => panic!("unexpected kind of error: {other:?}"),
    }
}

fn check_mesh(mesh: &Mesh) {
    assert!(!mesh.triangles.is_empty());
    for t in &mesh.triangles {
        assert!(t.pos.iter().all(|p| p.is_finite()) && t.uv.iter().all(|u| u.is_finite()));
    }
}

/// Fuzz target `obj`.
pub fn obj(data: &[u8]) {
    let path = Path::new(DIR).join("fuzz.obj");
    match pamip::mesh::obj::load_obj_bytes(&path, data) {
        Ok(m) => {
            check_mesh(&m.mesh);
            assert!(m.edges.is_none());
        }
        Err(e) => check_error(&e, &path),
    }
}

/// Fuzz target `gltf`: a `.glb` path when the bytes start with the GLB magic.
pub fn gltf(data: &[u8]) {
    let name = if data.starts_with(b"glTF") {
        "fuzz.glb"
    } else {
        "fuzz.gltf"
    };
    let path = Path::new(DIR).join(name);
    let loaded = match pamip::mesh::gltf::load_gltf_slice(&path, data, &LoadOptions::default()) {
        Ok(m) => m,
        Err(e) => return check_error(&e, &path),
    };
    check_mesh(&loaded.mesh);
    if let Some(t @ TextureRef::Embedded { .. }) = &loaded.texture {
        // Small images only: the decoders' speed is not what is fuzzed here.
        let r = pamip::texture::load::load_texture_checked(t, None, &mut |info| {
            if info.width * info.height > 1 << 16 {
                Err(Error::Limit("large image (skipped)".into()))
            } else {
                Ok(())
            }
        });
        if let Err(e) = r {
            check_error(&e, &path);
        }
    }
}

/// Reads the fuzzer's bytes; past the end, zeros.
pub struct Bytes<'a>(pub &'a [u8]);

impl Bytes<'_> {
    pub fn byte(&mut self) -> u8 {
        match self.0.split_first() {
            Some((b, rest)) => {
                self.0 = rest;
                *b
            }
            None => 0,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// A coordinate: `(tag - 64) / 16` for tags below 128 (a grid of small values: overlaps,
    /// degenerate and border-crossing triangles), a special value for tags 128 to 191, else the
    /// next four bytes as the bits of an `f32`.
    pub fn value(&mut self) -> f64 {
        const MAX_UV: f64 = pamip::measure::MAX_UV;
        const SPECIAL: [f64; 32] = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1.0 / 3.0,
            1e-7,
            -1e-7,
            1e-30,
            1e-38,
            1.4e-45,
            1.0 - 1e-7,
            1.0 + 1e-7,
            0.25 + 1e-9,
            1e7,
            -1e7,
            1e30,
            3.4e38,
            -3.4e38,
            MAX_UV,
            -MAX_UV,
            MAX_UV + 2.0,
            65536.0,
            4096.5,
            1000.0,
            -1000.0,
            123.456,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.03125,
            0.96875,
        ];
        let tag = self.byte();
        match tag {
            0..=127 => (tag as f64 - 64.0) / 16.0,
            128..=191 => SPECIAL[(tag - 128) as usize % SPECIAL.len()],
            _ => {
                let b = [self.byte(), self.byte(), self.byte(), self.byte()];
                f32::from_le_bytes(b) as f64
            }
        }
    }
}

/// A decoded `measure` input.
pub struct MeasureCase {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    pub edges: Edges,
    pub methods: Vec<Method>,
    pub mesh: Mesh,
}

pub fn decode_measure(data: &[u8]) -> MeasureCase {
    let mut b = Bytes(data);
    let width = 1 + (b.byte() % 16) as usize;
    let height = 1 + (b.byte() % 16) as usize;
    let modes = [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror];
    let e = b.byte();
    let edges = Edges {
        u: modes[(e % 3) as usize],
        v: modes[(e / 3 % 3) as usize],
    };
    let channels = 1 + (e / 9 % 4) as usize;
    let mask = u16::from_le_bytes([b.byte(), b.byte()]);
    let methods = Method::ALL
        .iter()
        .enumerate()
        .filter(|(i, _)| mask & (1 << (i % 16)) != 0)
        .map(|(_, &m)| m)
        .collect();
    let mut triangles = Vec::new();
    while !b.is_empty() && triangles.len() < 64 {
        let mut t = Triangle {
            pos: [DVec3::ZERO; 3],
            uv: [DVec2::ZERO; 3],
        };
        for k in 0..3 {
            t.pos[k] = DVec3::new(b.value(), b.value(), b.value());
            t.uv[k] = DVec2::new(b.value(), b.value());
        }
        triangles.push(t);
    }
    MeasureCase {
        width,
        height,
        channels,
        edges,
        methods,
        mesh: Mesh { triangles },
    }
}

/// A deterministic texture with values in `[0.1, 0.9]`.
pub fn texture(w: usize, h: usize, ch: usize) -> Image {
    let mut img = Image::new(w, h, ch);
    let mut s = 0x9e3779b97f4a7c15u64 ^ (w * 31 + h) as u64;
    for x in img.data.iter_mut() {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *x = 0.1 + 0.8 * ((s >> 40) as f32 / (1u64 << 24) as f32);
    }
    img
}

/// Methods whose texels are weighted means of level 0 (so they stay within its range).
pub fn is_mean(m: Method) -> bool {
    matches!(
        m.name(),
        "box" | "tent" | "box-ignore" | "pam-box" | "pam-tent"
    )
}

/// Fuzz target `measure`.
pub fn measure(data: &[u8]) {
    let case = decode_measure(data);
    let moments = case.methods.iter().any(|m| m.needs_moments());
    let (w, h) = (case.width, case.height);
    // Planning clips every row strip of a large triangle (a triangle spanning 2^22 rows, as
    // the limits allow, takes a second, and a minute under the sanitizer): leave such inputs to
    // `tests/robustness.rs`'s limit tests, so that fuzzing stays fast.
    let rows: f64 = case
        .mesh
        .triangles
        .iter()
        .filter(|t| t.uv.iter().all(|p| p.is_finite()))
        .map(|t| {
            let (lo, hi) =
                t.uv.iter()
                    .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
            (hi - lo) * 2.0 * h as f64 + 2.0
        })
        .sum();
    if rows > (1u64 << 18) as f64 {
        return;
    }
    let needs = if moments {
        Needs::MOMENTS
    } else {
        Needs::AREAS
    };
    let plan = match SurfaceMeasure::plan(&case.mesh, w, h, case.edges, needs) {
        Ok(p) => p,
        Err(e) => {
            assert!(matches!(e, Error::Limit(_)), "{e:?}");
            assert!(!e.to_string().contains('\n'));
            return;
        }
    };
    assert!(plan.cell_visits <= plan.max_cell_visits);
    // What the pipeline's memory budget would refuse, and what would make fuzzing slow.
    if plan.cell_visits > 1 << 16 || plan.storage_bytes() > 16 << 20 {
        return;
    }
    let m = if moments {
        SurfaceMeasure::try_new(&case.mesh, w, h, case.edges)
    } else {
        SurfaceMeasure::measure(&case.mesh, w, h, case.edges, Needs::AREAS)
    }
    .expect("the plan accepted it");
    let stats = m.stats();
    assert_eq!(stats.triangles, case.mesh.triangles.len());
    assert_eq!(stats.degenerate + plan.surface_triangles, stats.triangles);
    assert!(stats.surface_area.is_finite() && stats.surface_area >= 0.0);
    let areas = m.texel_areas();
    assert_eq!(areas.len(), w * h);
    assert!(
        areas.iter().all(|a| a.is_finite() && *a >= 0.0),
        "texel areas {areas:?}"
    );
    let total: f64 = areas.iter().sum();
    let wraps = case.edges.u != EdgeMode::Clamp && case.edges.v != EdgeMode::Clamp;
    if wraps && well_conditioned(&case.mesh) {
        let s = stats.surface_area;
        assert!(
            (total - s).abs() <= 1e-6 * s,
            "measured {total}, surface {s}"
        );
    }

    let img = texture(w, h, case.channels);
    let builder = pamip::method::MipBuilder::new(&img, case.edges)
        .with_measure(&m)
        .with_bounds(0.0, 1.0);
    for &method in &case.methods {
        let chain = match builder.build(method) {
            Ok(c) => c,
            Err(e) => panic!("{method}: {e}"),
        };
        check_chain(method, &img, &chain.levels);
    }
}

/// Every level of the right size, finite, and in range for the methods that promise it.
pub fn check_chain(method: Method, level0: &Image, levels: &[Image]) {
    let (w, h) = (level0.width, level0.height);
    assert_eq!(levels.len(), pamip::image::level_count(w, h), "{method}");
    let lo = level0.data.iter().cloned().fold(f32::INFINITY, f32::min);
    let hi = level0
        .data
        .iter()
        .cloned()
        .fold(f32::NEG_INFINITY, f32::max);
    for (l, img) in levels.iter().enumerate() {
        assert_eq!(
            (img.width, img.height),
            pamip::image::level_size(w, h, l),
            "{method} level {l}"
        );
        assert_eq!(img.data.len(), img.width * img.height * level0.channels);
        for &x in &img.data {
            assert!(x.is_finite(), "{method} level {l}: {x}");
            if is_mean(method) {
                let eps = 1e-4;
                assert!(
                    x >= lo - eps && x <= hi + eps,
                    "{method} level {l}: {x} outside [{lo}, {hi}]"
                );
            } else if method.name().ends_with("-constrained") {
                assert!((-1e-5..=1.0 + 1e-5).contains(&x), "{method} level {l}: {x}");
            }
        }
    }
}

/// Triangles for which the total measured area must match the 3-D area closely: UVs near the
/// unit square and UV areas far from the rounding of their coordinates.
fn well_conditioned(mesh: &Mesh) -> bool {
    mesh.triangles.iter().all(|t| {
        let small = t.uv.iter().all(|u| u.x.abs() <= 16.0 && u.y.abs() <= 16.0);
        let a = t.uv_signed_area().abs();
        let area = t.area();
        // Degenerate ones carry nothing; the others must not be slivers.
        !a.is_finite() || !area.is_finite() || a == 0.0 || area == 0.0 || (small && a > 1e-9)
    })
}
