//! The method table: one row per [`Method`] says everything the rest of pamip asks about it.
//!
//! A row gives the method's command-line name (docs/design.md section 3 names them), a one-line
//! description, what it reads besides level 0 ([`Needs`]), the bytes of its working set
//! (`pamip_io::limits::method_bytes`; `tests/limits.rs` calibrates them against the counting
//! allocator), whether `pamip eval` compares it by default, and the function that builds its
//! chain (each family in its own file). [`Method::ALL`], [`Method::name`], `FromStr`, `Display`,
//! [`Method::uses_surface`] and [`Method::needs_moments`] all read the table.
//!
//! A new method is one variant of [`Method`], one row here (in the variant's place: the
//! compiler checks the order) and one file with its build and memory functions.

use super::{boxes, kernels, least_squares, pam, Method, SolveOptions};
use crate::chain::MipChain;
use crate::edge::Edges;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::measure::{Needs, SurfaceMeasure};

/// One method's row.
#[derive(Clone, Copy, Debug)]
pub struct MethodInfo {
    pub method: Method,
    /// The command-line name.
    pub name: &'static str,
    /// What it does, in one line.
    pub description: &'static str,
    pub needs: Needs,
    /// Whether `pamip eval` compares it when no method is named.
    pub shown_in_eval: bool,
    /// Bytes of its working set beyond its finished chain and the surface measure, for a
    /// `width x height` texture of `channels` (see `pamip_io::limits::method_bytes`).
    pub memory: fn(width: usize, height: usize, channels: usize) -> u64,
    /// Makes the full chain, level 0 included.
    pub(crate) build: fn(&Source<'_>) -> Result<MipChain>,
}

/// What a build function works from: the input level, the edge modes, the solver options and,
/// for a method that reads the surface, the measure (checked against [`MethodInfo::needs`] and
/// the texture's size before the call).
pub(crate) struct Source<'a> {
    pub method: Method,
    pub level0: &'a Image,
    pub edges: Edges,
    pub measure: Option<&'a SurfaceMeasure>,
    pub options: &'a SolveOptions,
}

impl<'a> Source<'a> {
    /// The surface measure of a method that reads it.
    pub fn measure(&self) -> Result<&'a SurfaceMeasure> {
        self.measure.ok_or_else(|| {
            Error::Internal(format!(
                "method {} was built without a measure",
                self.method
            ))
        })
    }
}

/// The table, in the order of [`Method`]'s variants.
pub static TABLE: [MethodInfo; 12] = [
    MethodInfo {
        method: Method::Box,
        name: "box",
        description: "mean of the texels under each texel (image space)",
        needs: Needs::NOTHING,
        shown_in_eval: true,
        memory: boxes::box_bytes,
        build: boxes::build_box,
    },
    MethodInfo {
        method: Method::Tent,
        name: "tent",
        description: "tent kernel of one destination texel radius, from level 0 (image space)",
        needs: Needs::NOTHING,
        shown_in_eval: false,
        memory: kernels::kernel_bytes,
        build: kernels::build_tent,
    },
    MethodInfo {
        method: Method::Lanczos3,
        name: "lanczos3",
        description: "Lanczos kernel, a = 3 destination texels, from level 0 (image space)",
        needs: Needs::NOTHING,
        shown_in_eval: false,
        memory: kernels::kernel_bytes,
        build: kernels::build_lanczos3,
    },
    MethodInfo {
        method: Method::Kaiser,
        name: "kaiser",
        description:
            "Basis Universal's default: Kaiser-windowed sinc, 3 texels, level by level (image space)",
        needs: Needs::NOTHING,
        shown_in_eval: true,
        memory: kernels::kernel_bytes,
        build: kernels::build_kaiser,
    },
    MethodInfo {
        method: Method::BoxIgnore,
        name: "box-ignore",
        description: "box over the texels some triangle overlaps, then gutter filling",
        needs: Needs::AREAS,
        shown_in_eval: true,
        memory: boxes::surface_box_bytes,
        build: boxes::build_box_ignore,
    },
    MethodInfo {
        method: Method::PamBox,
        name: "pam-box",
        description: "texels weighted by the surface area they carry (sum color x area / sum area)",
        needs: Needs::AREAS,
        shown_in_eval: true,
        memory: boxes::surface_box_bytes,
        build: boxes::build_pam_box,
    },
    MethodInfo {
        method: Method::PamTent,
        name: "pam-tent",
        description: "the level's own hat, normalised and weighted by the surface measure",
        needs: Needs::MOMENTS,
        shown_in_eval: true,
        memory: pam::tent_bytes,
        build: pam::build_tent,
    },
    MethodInfo {
        method: Method::PamBilinear,
        name: "pam-bilinear",
        description:
            "per level, the least-squares fit of its bilinear reconstruction over the surface",
        needs: Needs::MOMENTS,
        shown_in_eval: true,
        memory: least_squares::working_bytes,
        build: least_squares::build_bilinear,
    },
    MethodInfo {
        method: Method::PamBilinearConstrained,
        name: "pam-bilinear-constrained",
        description: "pam-bilinear with every coefficient in the storable range",
        needs: Needs::MOMENTS,
        shown_in_eval: true,
        memory: least_squares::working_bytes,
        build: least_squares::build_bilinear_constrained,
    },
    MethodInfo {
        method: Method::PamTrilinear,
        name: "pam-trilinear",
        description: "all levels at once, least squares over every trilinear level of detail",
        needs: Needs::MOMENTS,
        shown_in_eval: true,
        memory: least_squares::working_bytes,
        build: least_squares::build_trilinear,
    },
    MethodInfo {
        method: Method::PamTrilinearConstrained,
        name: "pam-trilinear-constrained",
        description: "pam-trilinear with every coefficient in the storable range",
        needs: Needs::MOMENTS,
        shown_in_eval: true,
        memory: least_squares::working_bytes,
        build: least_squares::build_trilinear_constrained,
    },
    MethodInfo {
        method: Method::PamRender,
        name: "pam-render",
        description: "per level, the range-bounded fit to what views at its levels of detail \
            see: the surface-weighted mean over each pixel's footprint",
        needs: Needs::FOOTPRINT,
        shown_in_eval: true,
        memory: least_squares::render_bytes,
        build: least_squares::build_render,
    },
];

// Row `i` is the variant with discriminant `i` (what `Method::info` relies on), and the names
// differ.
const _: () = {
    let mut i = 0;
    while i < TABLE.len() {
        assert!(
            TABLE[i].method as usize == i,
            "TABLE is out of Method's order"
        );
        let mut k = 0;
        while k < i {
            assert!(
                !same(TABLE[i].name.as_bytes(), TABLE[k].name.as_bytes()),
                "two methods share a name"
            );
            k += 1;
        }
        i += 1;
    }
};

const fn same(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// Bytes of one `f32` sample, for the memory functions.
pub(crate) const F32: u64 = 4;

/// Bytes of the dense per-cell moments on the coarse grid `G_1` of a `w x h` texture (nine
/// `rho` moments and four `f rho` moments per channel, `f64`), which the methods that
/// integrate hats hold or stream.
pub(crate) fn moment_grid_bytes(w: usize, h: usize, channels: usize) -> u64 {
    crate::measure::coarse_cells(w, h) * (72 + 32 * channels as u64)
}
