//! Mip methods (DESIGN.md section 3): each one makes levels `1..L` from level 0.
//!
//! [`MipBuilder`] holds what several methods of one run share: the input level, the edge modes
//! and, for the methods that know the mesh, the [`SurfaceMeasure`].

pub mod image_space;
mod least_squares;
pub mod objective;
mod pam;

pub use least_squares::SolveOptions;

use std::fmt;
use std::str::FromStr;

use crate::chain::MipChain;
use crate::edge::Edges;
use crate::error::{Error, Result};
use crate::image::{level_count, level_size, Image};
use crate::measure::SurfaceMeasure;

/// A way to make a mip chain; the names are those of the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// Mean of the texels under each texel (image space).
    Box,
    /// Tent kernel of one destination texel radius, from level 0 (image space).
    Tent,
    /// Lanczos kernel, `a = 3` destination texels, from level 0 (image space).
    Lanczos3,
    /// `box` over the texels some triangle overlaps, then gutter filling.
    BoxIgnore,
    /// Texels weighted by the surface area they carry ("sum Color x Area / sum Area").
    PamBox,
    /// The level's own hat, normalised and weighted by the surface measure.
    PamTent,
    /// Per level, the least-squares fit of its bilinear reconstruction over the surface.
    PamBilinear,
    /// `pam-bilinear` with every coefficient in the storable range.
    PamBilinearConstrained,
    /// All levels at once, least squares over every trilinear level of detail.
    PamTrilinear,
    /// `pam-trilinear` with every coefficient in the storable range.
    PamTrilinearConstrained,
}

impl Method {
    pub const ALL: [Method; 10] = [
        Method::Box,
        Method::Tent,
        Method::Lanczos3,
        Method::BoxIgnore,
        Method::PamBox,
        Method::PamTent,
        Method::PamBilinear,
        Method::PamBilinearConstrained,
        Method::PamTrilinear,
        Method::PamTrilinearConstrained,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Box => "box",
            Method::Tent => "tent",
            Method::Lanczos3 => "lanczos3",
            Method::BoxIgnore => "box-ignore",
            Method::PamBox => "pam-box",
            Method::PamTent => "pam-tent",
            Method::PamBilinear => "pam-bilinear",
            Method::PamBilinearConstrained => "pam-bilinear-constrained",
            Method::PamTrilinear => "pam-trilinear",
            Method::PamTrilinearConstrained => "pam-trilinear-constrained",
        }
    }

    /// Whether the method reads the surface measure (all but the image-space baselines).
    pub fn uses_surface(self) -> bool {
        !matches!(self, Method::Box | Method::Tent | Method::Lanczos3)
    }

    /// Whether the method needs the measure's moments ([`SurfaceMeasure::new`]) rather than
    /// only per-texel areas ([`SurfaceMeasure::areas`]).
    pub fn needs_moments(self) -> bool {
        self.uses_surface() && !matches!(self, Method::BoxIgnore | Method::PamBox)
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
                format!(
                    "unknown method '{s}' (expected one of: {})",
                    names.join(", ")
                )
            })
    }
}

/// Builds mip chains of one level-0 image, sharing the surface measure between methods.
pub struct MipBuilder<'a> {
    level0: &'a Image,
    edges: Edges,
    measure: Option<&'a SurfaceMeasure>,
    options: SolveOptions,
}

impl<'a> MipBuilder<'a> {
    /// `level0` holds working values (linear light for sRGB data).
    pub fn new(level0: &'a Image, edges: Edges) -> Self {
        MipBuilder {
            level0,
            edges,
            measure: None,
            options: SolveOptions::default(),
        }
    }

    /// Adds the surface measure, which must be of `level0`'s size and the same edge modes.
    pub fn with_measure(mut self, measure: &'a SurfaceMeasure) -> Self {
        self.measure = Some(measure);
        self
    }

    /// How the least-squares methods solve (tolerance, iterations, bounds, regularisation).
    pub fn with_solve_options(mut self, options: SolveOptions) -> Self {
        self.options = options;
        self
    }

    /// The storable range of working values, kept by the constrained methods (default
    /// `(0, 1)`, normalised formats; see `Texture::storable_range`).
    pub fn with_bounds(mut self, lo: f64, hi: f64) -> Self {
        self.options.bounds = Some((lo, hi));
        self
    }

    /// The full chain of `method`, level 0 included.
    pub fn build(&self, method: Method) -> Result<MipChain> {
        let img = self.level0;
        let levels = level_count(img.width, img.height);
        let mut out = vec![img.clone()];
        let mut solver = None;
        match method {
            Method::Box => {
                let mut w = vec![1.0; img.texels()];
                for _ in 1..levels {
                    let (next, nw) = image_space::box_reduce(out.last().unwrap(), &w);
                    out.push(next);
                    w = nw;
                }
            }
            Method::Tent | Method::Lanczos3 => {
                for l in 1..levels {
                    let (w, h) = level_size(img.width, img.height, l);
                    out.push(if method == Method::Tent {
                        image_space::tent_level(img, w, h, self.edges)
                    } else {
                        image_space::lanczos3_level(img, w, h, self.edges)
                    });
                }
            }
            Method::BoxIgnore | Method::PamBox => {
                let areas = self.measure(method)?.texel_areas();
                let mut w: Vec<f64> = if method == Method::PamBox {
                    areas
                } else {
                    areas
                        .iter()
                        .map(|&a| if a > 0.0 { 1.0 } else { 0.0 })
                        .collect()
                };
                let mut used = vec![w.iter().map(|&x| x > 0.0).collect::<Vec<bool>>()];
                for _ in 1..levels {
                    let (next, mut nw) = image_space::box_reduce(out.last().unwrap(), &w);
                    if method == Method::BoxIgnore {
                        // A texel counts when any texel under it does (c = sum m f / sum m).
                        nw.iter_mut()
                            .for_each(|x| *x = if *x > 0.0 { 1.0 } else { 0.0 });
                    }
                    used.push(nw.iter().map(|&x| x > 0.0).collect());
                    out.push(next);
                    w = nw;
                }
                // The chain is its own push pyramid: one pull pass fills every level's gutter.
                crate::gutter::pull_chain(&mut out, &used, self.edges);
            }
            Method::PamTent => {
                let measure = self.measure(method)?;
                out.extend(pam::tent_levels(img, measure, self.edges));
            }
            Method::PamBilinear
            | Method::PamBilinearConstrained
            | Method::PamTrilinear
            | Method::PamTrilinearConstrained => {
                let measure = self.measure(method)?;
                let ls = least_squares::LsMethod {
                    trilinear: matches!(
                        method,
                        Method::PamTrilinear | Method::PamTrilinearConstrained
                    ),
                    constrained: matches!(
                        method,
                        Method::PamBilinearConstrained | Method::PamTrilinearConstrained
                    ),
                };
                // The solver's peak is the chain's: hold no copy of level 0 meanwhile.
                out.clear();
                let (levels, report) =
                    least_squares::levels(img, measure, self.edges, ls, &self.options);
                out.push(img.clone());
                out.extend(levels);
                solver = Some(report);
            }
        }
        Ok(MipChain {
            levels: out,
            solver,
        })
    }

    /// The measure, checked for `method`. A missing or mismatched measure is a bug of the
    /// caller (the pipeline always measures what its methods need).
    fn measure(&self, method: Method) -> Result<&'a SurfaceMeasure> {
        let m = self.measure.ok_or_else(|| {
            Error::Internal(format!("method {method} needs a mesh (a surface measure)"))
        })?;
        if method.needs_moments() && !m.has_moments() {
            return Err(Error::Internal(format!(
                "method {method} needs a surface measure with moments (SurfaceMeasure::new)"
            )));
        }
        if (m.width(), m.height()) != (self.level0.width, self.level0.height) {
            return Err(Error::Internal(format!(
                "surface measure is for {}x{}, texture is {}x{}",
                m.width(),
                m.height(),
                self.level0.width,
                self.level0.height
            )));
        }
        Ok(m)
    }
}
