//! `pam-render` (docs/design.md section 9): each level fitted, within the stored range, to what the
//! views that show it see.
//!
//! Level `l` minimises `integral (g_l - T_l)^2 rho` subject to the range bounds, where `T_l` is
//! the footprint target of [`super::footprint`]: the surface-weighted mean of level 0 over the
//! footprint of a pixel at each level of detail that samples level `l`, weighted as trilinear
//! filtering weighs them. The normal equations are `pam-bilinear`'s, `M_ll c_l = b_l`, with
//! `b_l[j] = integral phi_lj T_l rho`. The targets are represented exactly by bilinear
//! interpolation, so the integrals stay exact:
//!
//! * `T_1` on level 0's texels: the assembly takes it in place of level 0 (docs/design.md section 4),
//! * `T_l`, `l >= 2`, on level `l - 1`'s texels: `b_l = M_l,l-1 T_l`, the coupling matrix the
//!   assembly already holds (a footprint of `2^(l-1)` texels or more is sampled by that grid
//!   without aliasing; narrower boxes are widened to its texel, see [`super::footprint`]).
//!
//! A constant texture has constant targets, so its chain stays constant; with footprints of
//! zero size `T_1` is level 0 itself and level 1 is `pam-bilinear-constrained`'s.
//! Each level is solved on its own (as `pam-bilinear-constrained`, by MPRGP to the tolerance):
//! the coupled trilinear form of the same objective costs 3.6 times as much (measured at 1024^2
//! on Spot) and the targets already carry what the neighbouring levels of detail see.

use super::footprint::{Footprint, MAX_ANISO};
use super::operator::{Block, Coefs};
use super::problem::LevelBounds;
use super::system::{self, Assembly};
use super::{solve_assembly, FitFor, LsMethod, Solved};
use crate::chain::{MipChain, SolverReport};
use crate::edge::Edges;
use crate::error::Result;
use crate::image::{level_count, level_size, Image};
use crate::measure::stretch::triangle_jacobian;
use crate::measure::{local_range, SurfaceMeasure};
use crate::mesh::Triangle;
use crate::method::table::Source;
use crate::method::SolveOptions;

/// Working set beyond the chain and the measure: the larger of the footprint stage (texel
/// areas, the summed-area table, `T_1`) and the solve (the least-squares working set with
/// the couplings, `T_1` in place of level 0, the coarser targets and the per-texel bounds).
/// The view-weighted measure is counted by the caller (`crate::limits`), from its plan.
pub(crate) fn render_bytes(w: usize, h: usize, channels: usize) -> u64 {
    let (n, c) = ((w * h) as u64, channels as u64);
    let footprint = 8 * n + 8 * (n + 2 * (w + h) as u64 + 1) * (c + 1) + 4 * n * c;
    let bounds = 2 * 4 * n * c / 3 + 2 * 4 * (w as u64) * c * h as u64 / 2;
    let solve = super::working_bytes(w, h, channels) + 4 * n * c + 4 * n * c / 3 + bounds;
    footprint.max(solve)
}

/// How `pam-render` is made; [`Variant::METHOD`] is the method (the others are measured in
/// `docs/pam-render.md`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Variant {
    /// Box sides relative to a pixel's footprint (`1`).
    pub scale: f64,
    /// Weigh each level's fit by the pixels that sample it ([`view_weight`]) rather than by
    /// the surface area alone (the paper's weighting).
    pub view_weights: bool,
    /// Weigh the levels of detail under a level's hat by the pixels that show them.
    pub pixel_weights: bool,
    /// Bound every texel by the local range of level 0 under its hat
    /// ([`crate::measure::local_range`]), not only by the storable range.
    pub local_bounds: bool,
}

impl Variant {
    pub const METHOD: Variant = Variant {
        scale: 1.0,
        view_weights: true,
        pixel_weights: true,
        local_bounds: true,
    };

    /// The method as it was before issue 19: surface-area weights, the plain hat over levels
    /// of detail, the storable range only.
    #[cfg(test)]
    pub const PAPER: Variant = Variant {
        scale: 1.0,
        view_weights: false,
        pixel_weights: false,
        local_bounds: false,
    };
}

/// How much a view protocol that is uniform in log-distance sees triangle `t` at each level
/// (`w`, `h`: the texture's size), per unit of its surface, up to a factor common to all
/// triangles: `sigma^2`, with `sigma` the level-0 texels a unit of surface spans along the axis
/// the sampler takes its level of detail from (see `docs/pam-render.md`, "The weights").
///
/// A view at distance `d` gives a surface point the level of detail
/// `lambda = log2(sigma d / d_1)` (`d_1` the distance of one texel per pixel) and `1 / d^2`
/// pixels per unit of surface. Over distances uniform in `log2 d`, level `l` gets
/// `integral hat(lambda - l) 4^-(lambda - log2 sigma) dlambda`, which is `C sigma^2` with the
/// same `C` for every point and level. Trilinear filtering takes `sigma_1` (the major axis),
/// 16x anisotropic probes `max(sigma_2, sigma_1 / 16)`; `Both` is half the views with each.
pub(crate) fn view_weight(t: &Triangle, w: usize, h: usize, fit_for: FitFor) -> f64 {
    let scale = glam::DVec2::new(w as f64, h as f64);
    let Some((s, _)) = triangle_jacobian(t.pos, t.uv.map(|p| p * scale)) else {
        return 0.0;
    };
    let tri = s[0] * s[0];
    let probe = s[1].max(s[0] / MAX_ANISO);
    let aniso = probe * probe;
    match fit_for {
        FitFor::Trilinear => tri,
        FitFor::Anisotropic => aniso,
        FitFor::Both => 0.5 * (tri + aniso),
    }
}

/// `pam-render`.
pub(crate) fn build_render(src: &Source<'_>) -> Result<MipChain> {
    let measure = src.measure()?;
    let v = Variant::METHOD;
    Ok(levels(src.level0, measure, src.edges, src.options, v)?.chain(src.level0))
}

/// Levels `1..L` of `pam-render`'s variant `v`.
pub(crate) fn levels(
    level0: &Image,
    measure: &SurfaceMeasure,
    edges: Edges,
    opts: &SolveOptions,
    v: Variant,
) -> Result<Solved> {
    let Some(asm) = assembly(level0, measure, edges, opts.fit_for, v)? else {
        return Ok(Solved {
            levels: Vec::new(),
            report: SolverReport {
                iterations: Vec::new(),
                relative_residual: 0.0,
            },
            filled: Vec::new(),
        });
    };
    let method = LsMethod {
        trilinear: false,
        constrained: true,
    };
    let local = v
        .local_bounds
        .then(|| local_bounds(level0, measure, edges, opts.bounds.unwrap_or((0.0, 1.0))));
    let mut solved = solve_assembly(&asm, level0.channels, edges, method, opts, local.as_deref());
    // The gutter colours of texels whose hat reaches level-0 texels with surface (but not the
    // surface itself, so the solve left them to push-pull) keep that range too.
    if let Some(local) = &local {
        for (img, b) in solved.levels.iter_mut().zip(local) {
            for (i, v) in img.data.iter_mut().enumerate() {
                *v = v.clamp(b.lo[i], b.hi[i]);
            }
        }
    }
    Ok(solved)
}

/// Per level `1..L`, each texel's local range of level 0 within the storable range
/// `(lo, hi)` (the storable range alone where no surface lies under its hat).
fn local_bounds(
    level0: &Image,
    measure: &SurfaceMeasure,
    edges: Edges,
    (lo, hi): (f64, f64),
) -> Vec<LevelBounds> {
    let areas = measure.texel_areas();
    let (lo, hi) = (lo as f32, hi as f32);
    (1..level_count(level0.width, level0.height))
        .map(|l| {
            let r = local_range(level0, &areas, edges, l);
            let mut b = LevelBounds { lo: r.lo, hi: r.hi };
            for (a, z) in b.lo.iter_mut().zip(b.hi.iter_mut()) {
                if a.is_finite() {
                    *a = a.clamp(lo, hi);
                    *z = z.clamp(lo, hi);
                } else {
                    (*a, *z) = (lo, hi);
                }
            }
            b
        })
        .collect()
}

/// `pam-render`'s systems: `M_ll` of every level with `b_l = integral phi_lj T_l rho` (see
/// the module docs), over the view-weighted measure when `v.view_weights`; `None` for a
/// one-level chain.
pub(super) fn assembly(
    level0: &Image,
    measure: &SurfaceMeasure,
    edges: Edges,
    fit_for: FitFor,
    v: Variant,
) -> Result<Option<Assembly>> {
    let (w, h, ch) = (level0.width, level0.height, level0.channels);
    let count = level_count(w, h);
    if count < 2 {
        return Ok(None);
    }
    // The targets first; the summed-area table is dropped before the assembly (they would
    // share the peak).
    let (target0, targets) = {
        let areas = measure.texel_areas();
        let mut fp = Footprint::new(level0, &areas, edges, measure.stretch());
        drop(areas);
        fp.scale = v.scale;
        fp.fit_for = fit_for;
        fp.pixel_weights = v.pixel_weights;
        // T_1 on level 0's grid; where no box meets the surface, level 0 itself (the bilinear
        // level 0 of the truth, docs/design.md section 7, reads it there too).
        let t1 = fp.level_target(1, count, w, h, false, |x, y, o| {
            for (o, v) in o.iter_mut().zip(level0.texel(x, y)) {
                *o = f64::from(*v);
            }
        });
        let target0 = Image {
            width: w,
            height: h,
            channels: ch,
            data: t1,
        };
        // T_l on level l - 1's grid, l >= 2; a texel with (next to) no surface under its hat
        // takes level 0's value at its centre (the couplings give it no weight that counts).
        let targets: Vec<Vec<f32>> = (2..count)
            .map(|l| {
                let (fw, fh) = level_size(w, h, l - 1);
                fp.level_target(l, count, fw, fh, true, |x, y, o| {
                    let (x0, y0) = ((2 * x + 1) * w / (2 * fw), (2 * y + 1) * h / (2 * fh));
                    for (o, v) in o.iter_mut().zip(level0.texel(x0.min(w - 1), y0.min(h - 1))) {
                        *o = f64::from(*v);
                    }
                })
            })
            .collect();
        (target0, targets)
    };
    let weighted = match v.view_weights {
        true => measure
            .reweighted(|t| view_weight(t, w, h, fit_for))
            .transpose()?,
        false => None,
    };
    let mut asm = system::assemble_with(weighted.as_ref().unwrap_or(measure), &target0, true);
    drop(weighted);
    drop(target0);
    // Level index li is level l = li + 1; its target sits on level index li - 1.
    for (li, tl) in (1..asm.levels.len()).zip(&targets) {
        let b = coupled_rhs(&asm, li, tl, ch);
        let lw = asm.levels[li].width();
        for (ty, row) in asm.levels[li].rows.iter_mut().enumerate() {
            row.b.copy_from_slice(&b[ty * lw * ch..(ty + 1) * lw * ch]);
        }
    }
    Ok(Some(asm))
}

/// `M_l,l-1 t` for level index `li` (`t` on level `li - 1`'s texels, `ch` interleaved).
fn coupled_rhs(asm: &Assembly, li: usize, t: &[f32], ch: usize) -> Vec<f64> {
    match ch {
        1 => coupled_rhs_g::<1>(asm, li, t),
        2 => coupled_rhs_g::<2>(asm, li, t),
        3 => coupled_rhs_g::<3>(asm, li, t),
        _ => coupled_rhs_g::<4>(asm, li, t),
    }
}

fn coupled_rhs_g<const G: usize>(asm: &Assembly, li: usize, t: &[f32]) -> Vec<f64> {
    let n = asm.levels[li].texels();
    let x = vec![t.iter().map(|&v| f64::from(v)).collect(), vec![0.0; n * G]];
    let mut y = vec![0.0; n * G];
    let block = Block {
        levels: &asm.levels,
        first: li - 1,
    };
    let down = Coefs {
        same: 0.0,
        up: 0.0,
        down: 1.0,
    };
    block.apply_level::<G>(li, down, &x, None, None, &mut y, false);
    y
}

#[cfg(test)]
mod tests {
    use glam::{DVec2, DVec3};

    use super::super::problem::{Kind, Problem};
    use super::*;
    use crate::edge::EdgeMode;
    use crate::mesh::{Mesh, Triangle};
    use crate::method::{Method, MipBuilder};

    /// Two charts of different density and stretch in a 32 x 24 texture, with empty space.
    fn atlas() -> Mesh {
        let mut triangles = Vec::new();
        let quad = |t: &mut Vec<Triangle>, [u0, v0, u1, v1]: [f64; 4], [sx, sy, z]: [f64; 3]| {
            let (uv0, uv1) = (DVec2::new(u0, v0), DVec2::new(u1, v1));
            let p = |u: f64, v: f64| DVec3::new(u * sx, v * sy, z + 0.3 * u * v);
            let c = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
            let at = |k: usize| {
                let (u, v) = c[k];
                (p(u, v), uv0 + (uv1 - uv0) * DVec2::new(u, v))
            };
            for tri in [[0, 1, 2], [0, 2, 3]] {
                let v = tri.map(at);
                t.push(Triangle {
                    pos: v.map(|x| x.0),
                    uv: v.map(|x| x.1),
                });
            }
        };
        // UV rectangles (u0, v0, u1, v1) and surface sizes and heights (sx, sy, z).
        quad(&mut triangles, [0.05, 0.1, 0.45, 0.8], [1.0, 4.0, 0.0]);
        quad(&mut triangles, [0.55, 0.2, 0.93, 0.55], [0.3, 0.3, 2.0]);
        Mesh { triangles }
    }

    fn noise(w: usize, h: usize, ch: usize) -> Image {
        crate::test_util::noise(w, h, ch, 12345)
    }

    /// Per level, `E_l(c) = c' (M_ll + tau) c / 2 - c' (b_l + tau t)`, the objective the
    /// solver minimises, summed over channels.
    fn objective(asm: &Assembly, li: usize, level: &Image) -> f64 {
        let sys = Problem::new(asm, Kind::Bilinear(li), 1e-6);
        let ch = level.channels;
        let mut total = 0.0;
        for k in 0..ch {
            let x: Vec<Vec<f64>> = vec![level
                .data
                .chunks(ch)
                .zip(&sys.used[0])
                .map(|(t, &u)| if u { f64::from(t[k]) } else { 0.0 })
                .collect()];
            let mut y = vec![vec![0.0; x[0].len()]];
            let xax = sys.apply::<1>(&x, &mut y, false)[0];
            let xb: f64 = (0..x[0].len()).map(|j| x[0][j] * sys.rhs(0, j, k)).sum();
            total += 0.5 * xax - xb;
        }
        total
    }

    /// pam-render's levels minimise its own objective within its bounds (every texel in the
    /// local range of level 0 under its hat): no other method's chain, projected onto those
    /// bounds, does better at any level.
    #[test]
    fn no_chain_in_range_has_a_smaller_objective() {
        let mesh = atlas();
        let (w, h) = (32, 24);
        let img = noise(w, h, 3);
        for mode in [EdgeMode::Repeat, EdgeMode::Clamp, EdgeMode::Mirror] {
            let edges = Edges::both(mode);
            let m = SurfaceMeasure::new(&mesh, w, h, edges);
            let asm = assembly(&img, &m, edges, FitFor::Both, Variant::METHOD)
                .unwrap()
                .unwrap();
            let opts = SolveOptions {
                tolerance: 1e-10,
                ..SolveOptions::default()
            };
            let b = MipBuilder::new(&img, edges)
                .with_measure(&m)
                .with_solve_options(opts);
            let render = b.build(Method::PamRender).unwrap();
            let local = local_bounds(&img, &m, edges, (0.0, 1.0));
            for other in [
                Method::Box,
                Method::PamBox,
                Method::PamTent,
                Method::PamBilinearConstrained,
                Method::PamTrilinearConstrained,
            ] {
                let chain = b.build(other).unwrap();
                for li in 0..asm.levels.len() {
                    let mut c = chain.levels[li + 1].clone();
                    let lb = &local[li];
                    for (i, v) in c.data.iter_mut().enumerate() {
                        *v = v.clamp(lb.lo[i], lb.hi[i]);
                    }
                    // pam-render's own levels are inside them.
                    for (i, v) in render.levels[li + 1].data.iter().enumerate() {
                        assert!(*v >= lb.lo[i] && *v <= lb.hi[i], "texel {i} out of bounds");
                    }
                    let (er, eo) = (
                        objective(&asm, li, &render.levels[li + 1]),
                        objective(&asm, li, &c),
                    );
                    assert!(
                        er <= eo + 1e-9 * eo.abs().max(1e-12),
                        "{mode:?} level {}: pam-render {er} > {other} {eo}",
                        li + 1
                    );
                }
            }
        }
    }

    /// A constant target makes a constant right-hand side: `b_l = value * integral phi_lj
    /// rho`, the coupled form for the coarse levels as the assembly for level 1.
    #[test]
    fn constant_texture_has_the_tent_right_hand_side() {
        let mesh = atlas();
        let (w, h) = (32, 24);
        let img = Image::filled(w, h, &[0.25, 0.5]);
        let edges = Edges::both(EdgeMode::Repeat);
        let m = SurfaceMeasure::new(&mesh, w, h, edges);
        let asm = assembly(&img, &m, edges, FitFor::Both, Variant::METHOD)
            .unwrap()
            .unwrap();
        for (li, s) in asm.levels.iter().enumerate() {
            for row in &s.rows {
                for (jx, &den) in row.den.iter().enumerate() {
                    for (k, v) in [0.25, 0.5].iter().enumerate() {
                        let b = row.b[jx * 2 + k];
                        assert!(
                            (b - v * den).abs() <= 1e-6 * den.abs() + 1e-15,
                            "level {}: b {b} vs {}",
                            li + 1,
                            v * den
                        );
                    }
                }
            }
        }
    }

    /// With zero-size footprints, level 1's target is level 0 and the level is
    /// pam-bilinear-constrained's.
    #[test]
    fn zero_footprints_make_level_one_the_unfiltered_fit() {
        let mesh = atlas();
        let (w, h) = (32, 24);
        let img = noise(w, h, 1);
        let edges = Edges::both(EdgeMode::Clamp);
        let m = SurfaceMeasure::new(&mesh, w, h, edges);
        let opts = SolveOptions {
            tolerance: 1e-10,
            ..SolveOptions::default()
        };
        let v = Variant {
            scale: 0.0,
            ..Variant::PAPER
        };
        let levels = super::levels(&img, &m, edges, &opts, v).unwrap().levels;
        let pbc = MipBuilder::new(&img, edges)
            .with_measure(&m)
            .with_solve_options(opts)
            .build(Method::PamBilinearConstrained)
            .unwrap();
        for (a, b) in levels[0].data.iter().zip(&pbc.levels[1].data) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }
}
