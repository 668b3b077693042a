//! Mip methods (docs/design.md section 3): each one makes levels `1..L` from level 0.
//!
//! [`Method`] names them; its [`table`] says, per method, the name, what it needs, its memory
//! and how it is built. Each family is built in its own file: `boxes` (`box`, `box-ignore`,
//! `pam-box`), `kernels` (`tent`, `lanczos3`, `kaiser`), `pam` (`pam-tent`) and `least_squares`
//! (`pam-bilinear`, `pam-trilinear` and their constrained forms); the image-space filters the
//! first two use are [`crate::resample`]'s.
//!
//! [`MipBuilder`] holds what several methods of one run share: the input level, the edge modes
//! and, for the methods that know the mesh, the [`SurfaceMeasure`].

mod boxes;
mod kernels;
mod least_squares;
pub mod objective;
mod pam;
pub mod table;

pub use crate::measure::Needs;
pub use least_squares::profile;
pub use least_squares::{FitFor, SolveOptions};
pub use table::MethodInfo;

use crate::chain::MipChain;
use crate::edge::Edges;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::measure::SurfaceMeasure;
use table::{Source, TABLE};

/// A way to make a mip chain. Each variant's name, description, needs and memory are in its
/// row of [`table::TABLE`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// `box`
    Box,
    /// `tent`
    Tent,
    /// `lanczos3`
    Lanczos3,
    /// `kaiser`
    Kaiser,
    /// `box-ignore`
    BoxIgnore,
    /// `pam-box`
    PamBox,
    /// `pam-tent`
    PamTent,
    /// `pam-bilinear`
    PamBilinear,
    /// `pam-bilinear-constrained`
    PamBilinearConstrained,
    /// `pam-trilinear`
    PamTrilinear,
    /// `pam-trilinear-constrained`
    PamTrilinearConstrained,
    /// `pam-render`
    PamRender,
}

/// The method every front end uses when none is named: `pamip gltf` and `pamip batch`, the
/// asset pipeline's `GltfOptions` and the bindings. One constant, so that they cannot disagree.
pub const DEFAULT_METHOD: Method = Method::PamBox;

impl Method {
    /// Every method, in the table's order.
    pub const ALL: [Method; TABLE.len()] = {
        let mut all = [Method::Box; TABLE.len()];
        let mut i = 0;
        while i < all.len() {
            all[i] = TABLE[i].method;
            i += 1;
        }
        all
    };

    /// The method's row of the table.
    pub fn info(self) -> &'static MethodInfo {
        &TABLE[self as usize]
    }

    /// The command-line name.
    pub fn name(self) -> &'static str {
        self.info().name
    }

    /// What the method does, in one line.
    pub fn description(self) -> &'static str {
        self.info().description
    }

    /// What the method reads besides level 0.
    pub fn needs(self) -> Needs {
        self.info().needs
    }

    /// Whether the method reads the surface measure (all but the image-space baselines).
    pub fn uses_surface(self) -> bool {
        self.needs().surface()
    }

    /// Whether the method needs the measure's moments rather than only per-texel areas
    /// ([`Needs::moments`]).
    pub fn needs_moments(self) -> bool {
        self.needs().moments
    }

    /// Whether `pamip eval` compares the method when none is named (all but `tent` and
    /// `lanczos3`, image-space kernels that `box` and `kaiser` already represent).
    pub fn shown_in_eval(self) -> bool {
        self.info().shown_in_eval
    }
}

/// What a run of `methods` needs measured: the union of their [`Needs`].
pub fn needs_of(methods: &[Method]) -> Needs {
    methods
        .iter()
        .fold(Needs::NOTHING, |n, m| n.union(m.needs()))
}

crate::named_values!(Method, "method", OneOf);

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
        let info = method.info();
        let measure = match info.needs.surface() {
            false => None,
            true => Some(self.measure(method)?),
        };
        (info.build)(&Source {
            method,
            level0: self.level0,
            edges: self.edges,
            measure,
            options: &self.options,
        })
    }

    /// The measure, checked for `method`. A missing or mismatched measure is a bug of the
    /// caller (the pipeline always measures what its methods need).
    fn measure(&self, method: Method) -> Result<&'a SurfaceMeasure> {
        let m = self.measure.ok_or_else(|| {
            Error::Internal(format!("method {method} needs a mesh (a surface measure)"))
        })?;
        if !method.needs().met_by(m.holds()) {
            return Err(Error::Internal(format!(
                "method {method} needs a surface measure with {:?}, the measure holds {:?}",
                method.needs(),
                m.holds()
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
