//! Exact assembly of the least-squares systems (docs/design.md sections 3 and 4).
//!
//! For every level `l >= 1` the grid `G_l` (where the hats of levels `l` and `l + 1` are
//! polynomial) is streamed in row bands ([`CellGrid::stream`]); each band's cells contribute
//! exactly, from their moments, to
//!
//! * `M_ll[j, k] = integral phi_lj phi_lk rho`: a 3 x 3 stencil per texel (the two texels of a
//!   row are neighbours or equal, whatever the size or edge mode);
//! * `M_l,l+1[j, k] = integral phi_lj phi_(l+1)k rho`: per level-`l` texel, a 3 x 3 block of
//!   level-`(l+1)` texels (for power-of-two sizes each coarse texel meets 6 x 6 fine ones);
//! * `b_l[j] = integral phi_lj f rho` per channel (with `f = g_0` this is DESIGN's
//!   `sum_i c_0i integral phi_lj phi_0i rho`).
//!
//! The couplings are keyed by per-axis *slots*: `part[j][s]` (`s < 3`) lists the level-`l`
//! texels that share a cell with texel `j` along one axis (slot 0 is `j` itself), `up[j][s]`
//! the level-`(l+1)` ones. Stencil entry `(sy, sx)` of texel `(jy, jx)` couples it to
//! `(part_y[jy][sy], part_x[jx][sx])`. This is the general sparse form; it holds for any size.
//!
//! Storage is compact: a texel whose support has one constant density `rho` (the common case
//! inside a chart) has the stencils `rho * K` with `K` the tensor product of exact per-axis 1-D
//! integrals, and keeps only `rho`; the others keep their 18 entries explicitly. A texel is
//! stored the compact way only when its assembled entries match `rho * K` to `1e-11` relative,
//! so the compact form never changes the matrix by more than rounding.

use crate::image::{level_count, Image};
use crate::measure::grid::{level_len, Axis, Tap};
use crate::measure::{CellGrid, SurfaceMeasure};

/// Marks a compact (uniform-density) texel in [`Row::rec`].
pub(crate) const UNIFORM: u32 = u32::MAX;

/// Relative tolerance under which an assembled stencil is stored as `rho * K`.
const COMPACT_TOL: f64 = 1e-11;

/// One axis of one level: taps on the level's grid and the slot tables.
pub(crate) struct AxisTables {
    /// Level-`l` texels along the axis.
    pub n: usize,
    /// Indices wrap around (repeat mode).
    pub wrap: bool,
    taps: Vec<[Tap; 2]>,
    up_taps: Vec<[Tap; 2]>,
    /// Per cell: `prod[p][i][i2]` = `taps[i] taps[i2]` and `uprod[p][i][i2]` = `taps[i]
    /// up_taps[i2]` as polynomials in the cell's local coordinate.
    prod: Vec<[[[f64; 3]; 2]; 2]>,
    uprod: Vec<[[[f64; 3]; 2]; 2]>,
    /// Per cell: `slot[p][i][i2]` = slot of `taps[p][i2]` in `part[taps[p][i]]`.
    slot: Vec<[[u8; 2]; 2]>,
    uslot: Vec<[[u8; 2]; 2]>,
    /// Same-level partners per texel; unused slots repeat the texel with `k = 0`.
    pub part: Vec<[u32; 3]>,
    /// `k[j][s] = integral over [0, 1] of hat_j hat_part[j][s]` (1-D, this axis).
    pub k: Vec<[f64; 3]>,
    /// Partners at level `l + 1`, and their 1-D integrals.
    pub up: Vec<[u32; 3]>,
    pub kc: Vec<[f64; 3]>,
    /// For each level-`(l + 1)` texel `t`: the pairs `(j, s)` with `up[j][s] == t`, as
    /// `down[down_start[t]..down_start[t + 1]]`.
    pub down_start: Vec<u32>,
    pub down: Vec<(u32, u8)>,
    /// Number of (cell, tap) incidences of each texel: a band owns a texel row when it holds
    /// all of them.
    inc: Vec<u32>,
}

/// `(t.a + t.b s)(u.a + u.b s)` as coefficients of `1, s, s^2`.
fn product(t: &Tap, u: &Tap) -> [f64; 3] {
    [t.a * u.a, t.a * u.b + t.b * u.a, t.b * u.b]
}

fn slot_of(list: &mut [u32; 3], count: &mut u8, texel: usize) -> u8 {
    let t = texel as u32;
    if let Some(s) = list[..*count as usize].iter().position(|&x| x == t) {
        return s as u8;
    }
    assert!(*count < 3, "more than three partners along an axis");
    list[*count as usize] = t;
    *count += 1;
    *count - 1
}

impl AxisTables {
    fn new(axis: &Axis, l: usize, coarsest: bool) -> AxisTables {
        let n = level_len(axis.n, l);
        let n_up = if coarsest {
            0
        } else {
            level_len(axis.n, l + 1)
        };
        let cells = axis.cells();
        let taps: Vec<[Tap; 2]> = (0..cells).map(|p| axis.taps(l, p)).collect();
        let up_taps: Vec<[Tap; 2]> = if coarsest {
            Vec::new()
        } else {
            (0..cells).map(|p| axis.taps(l + 1, p)).collect()
        };
        let mut part: Vec<[u32; 3]> = (0..n as u32).map(|j| [j; 3]).collect();
        let mut npart = vec![1u8; n];
        let mut up: Vec<[u32; 3]> = vec![[0; 3]; n];
        let mut nup = vec![0u8; n];
        let mut slot = vec![[[0u8; 2]; 2]; cells];
        let mut uslot = vec![[[0u8; 2]; 2]; cells];
        let mut k = vec![[0.0; 3]; n];
        let mut kc = vec![[0.0; 3]; n];
        let mut inc = vec![0u32; n];
        let int = |c: [f64; 3], w: f64| w * (c[0] + 0.5 * c[1] + c[2] / 3.0);
        for p in 0..cells {
            let w = axis.width(p);
            for i in 0..2 {
                let j = taps[p][i].texel;
                inc[j] += 1;
                for i2 in 0..2 {
                    let s = slot_of(&mut part[j], &mut npart[j], taps[p][i2].texel);
                    slot[p][i][i2] = s;
                    k[j][s as usize] += int(product(&taps[p][i], &taps[p][i2]), w);
                    if !coarsest {
                        let s = slot_of(&mut up[j], &mut nup[j], up_taps[p][i2].texel);
                        uslot[p][i][i2] = s;
                        kc[j][s as usize] += int(product(&taps[p][i], &up_taps[p][i2]), w);
                    }
                }
            }
        }
        // Unused coupling slots point at a real coarse texel (weight 0).
        for j in 0..n {
            for s in nup[j] as usize..3 {
                up[j][s] = up[j][0];
            }
        }
        let mut down_start = vec![0u32; n_up + 1];
        let mut down = Vec::new();
        if !coarsest {
            let mut lists: Vec<Vec<(u32, u8)>> = vec![Vec::new(); n_up];
            for j in 0..n {
                for s in 0..nup[j] as usize {
                    lists[up[j][s] as usize].push((j as u32, s as u8));
                }
            }
            for (t, list) in lists.into_iter().enumerate() {
                down.extend(list);
                down_start[t + 1] = down.len() as u32;
            }
        }
        let prod = taps
            .iter()
            .map(|t| [0, 1].map(|i| [0, 1].map(|i2| product(&t[i], &t[i2]))))
            .collect();
        let uprod = taps
            .iter()
            .zip(&up_taps)
            .map(|(t, u)| [0, 1].map(|i| [0, 1].map(|i2| product(&t[i], &u[i2]))))
            .collect();
        AxisTables {
            n,
            wrap: axis.mode == crate::edge::EdgeMode::Repeat,
            prod,
            uprod,
            taps,
            up_taps,
            slot,
            uslot,
            part,
            k,
            up,
            kc,
            down_start,
            down,
            inc,
        }
    }

    pub fn down(&self, t: usize) -> &[(u32, u8)] {
        &self.down[self.down_start[t] as usize..self.down_start[t + 1] as usize]
    }
}

/// One texel row of a level's system.
pub(crate) struct Row {
    /// Per texel: the constant density of its support when compact (`rec == UNIFORM`).
    pub rho: Vec<f64>,
    /// Per texel: `UNIFORM`, or the index of its entries in `explicit` and `coupling`.
    pub rec: Vec<u32>,
    /// `M_ll` at slot `3 sy + sx`.
    pub explicit: Vec<[f64; 9]>,
    /// `M_l,l+1` at slot `(sy, sx)` as `coupling[sy][rec][sx]` (empty at the coarsest level):
    /// the transposed product reads one `sy` at a time.
    pub coupling: [Vec<[f64; 3]>; 3],
    /// `integral phi_lj rho` (the row sum of `M_ll`, since the hats sum to one).
    pub den: Vec<f64>,
    /// `b_l`, `width x channels`, interleaved.
    pub b: Vec<f64>,
}

/// A level's assembled system.
pub(crate) struct LevelSystem {
    pub x: AxisTables,
    pub y: AxisTables,
    pub rows: Vec<Row>,
}

impl LevelSystem {
    pub fn width(&self) -> usize {
        self.x.n
    }

    pub fn height(&self) -> usize {
        self.y.n
    }

    pub fn texels(&self) -> usize {
        self.x.n * self.y.n
    }

    /// `M_ll[j, j]` of texel `(jx, jy)`.
    pub fn diag(&self, jx: usize, jy: usize) -> f64 {
        let row = &self.rows[jy];
        match row.rec[jx] {
            UNIFORM => row.rho[jx] * self.y.k[jy][0] * self.x.k[jx][0],
            r => row.explicit[r as usize][0],
        }
    }

    /// `M_ll` entry at slot `(sy, sx)` of texel `(jx, jy)`.
    pub fn entry(&self, jx: usize, jy: usize, sy: usize, sx: usize) -> f64 {
        let row = &self.rows[jy];
        match row.rec[jx] {
            UNIFORM => row.rho[jx] * self.y.k[jy][sy] * self.x.k[jx][sx],
            r => row.explicit[r as usize][3 * sy + sx],
        }
    }

    /// `M_l,l+1` entry at slot `(sy, sx)` of texel `(jx, jy)`.
    #[cfg(test)]
    pub fn coupling(&self, jx: usize, jy: usize, sy: usize, sx: usize) -> f64 {
        let row = &self.rows[jy];
        match row.rec[jx] {
            UNIFORM => row.rho[jx] * self.y.kc[jy][sy] * self.x.kc[jx][sx],
            r => row.coupling[sy][r as usize][sx],
        }
    }
}

/// Everything the least-squares methods and the objective need, for levels `1..levels`.
pub(crate) struct Assembly {
    pub channels: usize,
    /// `levels[l - 1]` is level `l`.
    pub levels: Vec<LevelSystem>,
    /// Texels whose `integral phi rho` is at most this are unused (as for `pam-tent`: `1e-14`
    /// of the surface).
    pub floor: f64,
    /// Every entry and right-hand side is stored divided by this (the total surface): the
    /// solutions do not depend on the scale of the density, and the stored values then stay
    /// in a range where the solvers' `f32` weights cannot overflow or underflow, whatever the
    /// mesh's units. The objectives multiply it back.
    pub scale: f64,
}

impl Assembly {
    /// Bytes held (capacities), for diagnostics and memory estimates.
    #[allow(dead_code)]
    pub fn bytes(&self) -> usize {
        let mut n = 0;
        for l in &self.levels {
            for r in &l.rows {
                n += r.rho.capacity() * 8 + r.rec.capacity() * 4 + r.den.capacity() * 8;
                n += r.b.capacity() * 8 + r.explicit.capacity() * 72;
                n += r.coupling.iter().map(|c| c.capacity() * 24).sum::<usize>();
            }
        }
        n
    }

    /// Explicit (non-compact) texels and all texels.
    #[allow(dead_code)]
    pub fn explicit_count(&self) -> (usize, usize) {
        let e = self
            .levels
            .iter()
            .flat_map(|l| &l.rows)
            .map(|r| r.explicit.len())
            .sum();
        let t = self.levels.iter().map(|l| l.texels()).sum();
        (e, t)
    }
}

/// The dense, partial row a band makes for a texel row it shares with other bands.
struct DenseRow {
    m: Vec<[f64; 18]>,
    b: Vec<f64>,
}

impl DenseRow {
    fn new(w: usize, ch: usize) -> DenseRow {
        DenseRow {
            m: vec![[0.0; 18]; w],
            b: vec![0.0; w * ch],
        }
    }

    fn add(&mut self, o: &DenseRow) {
        for (a, b) in self.m.iter_mut().zip(&o.m) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        for (x, y) in self.b.iter_mut().zip(&o.b) {
            *x += y;
        }
    }

    /// The compact form of a complete row, entries multiplied by `scale`.
    fn compress(self, x: &AxisTables, y: &AxisTables, jy: usize, scale: f64) -> Row {
        compress(&self.m, self.b, x, y, jy, scale)
    }
}

/// The compact form of a complete row with entries `m` and right-hand sides `b`, multiplied by
/// `scale`.
fn compress(
    m: &[[f64; 18]],
    mut b: Vec<f64>,
    x: &AxisTables,
    y: &AxisTables,
    jy: usize,
    scale: f64,
) -> Row {
    let w = m.len();
    b.iter_mut().for_each(|v| *v *= scale);
    let coarsest = x.up_taps.is_empty();
    let mut row = Row {
        rho: vec![0.0; w],
        rec: vec![UNIFORM; w],
        explicit: Vec::new(),
        coupling: [Vec::new(), Vec::new(), Vec::new()],
        den: vec![0.0; w],
        b,
    };
    let (ky, kcy) = (&y.k[jy], &y.kc[jy]);
    for (jx, m) in m.iter().enumerate() {
        let m: [f64; 18] = m.map(|v| v * scale);
        row.den[jx] = m[..9].iter().sum();
        let (kx, kcx) = (&x.k[jx], &x.kc[jx]);
        let rho = m[0] / (ky[0] * kx[0]);
        let tol = COMPACT_TOL * m[0].abs();
        let mut compact = rho.is_finite();
        for sy in 0..3 {
            for sx in 0..3 {
                let s = 3 * sy + sx;
                compact &= (m[s] - rho * ky[sy] * kx[sx]).abs() <= tol;
                compact &= (m[9 + s] - rho * kcy[sy] * kcx[sx]).abs() <= tol;
            }
        }
        if compact {
            row.rho[jx] = rho;
        } else {
            row.rho[jx] = f64::NAN;
            row.rec[jx] = row.explicit.len() as u32;
            row.explicit.push(std::array::from_fn(|i| m[i]));
            if !coarsest {
                for (sy, c) in row.coupling.iter_mut().enumerate() {
                    c.push(std::array::from_fn(|sx| m[9 + 3 * sy + sx]));
                }
            }
        }
    }
    row.explicit.shrink_to_fit();
    row.coupling.iter_mut().for_each(Vec::shrink_to_fit);
    row
}

thread_local! {
    /// Dense accumulators of one band, kept per worker (fresh multi-megabyte buffers per band
    /// would be paid in page faults).
    static SCRATCH: std::cell::RefCell<(Vec<[f64; 18]>, Vec<f64>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

/// What one band gives one level: the rows it holds whole, compact, and its share of others;
/// `end` is the band's last grid row plus one.
struct BandPart {
    owned: Vec<(usize, Row)>,
    shared: Vec<(usize, DenseRow)>,
    end: usize,
}

/// Contracts one band of `G_l` into level `l`'s stencils and right-hand sides.
fn assemble_band(x: &AxisTables, y: &AxisTables, band: &CellGrid, scale: f64) -> BandPart {
    match band.channels {
        1 => assemble_band_ch::<1>(x, y, band, scale),
        2 => assemble_band_ch::<2>(x, y, band, scale),
        3 => assemble_band_ch::<3>(x, y, band, scale),
        4 => assemble_band_ch::<4>(x, y, band, scale),
        n => panic!("{n} channels: at most 4 are supported"),
    }
}

fn assemble_band_ch<const CH: usize>(
    x: &AxisTables,
    y: &AxisTables,
    band: &CellGrid,
    scale: f64,
) -> BandPart {
    let nx = band.xa.cells();
    let nrows = band.rho.len() / nx;
    let (q0, q1) = (band.q0, band.q0 + nrows);
    // Texel rows this band touches, and whether it holds all their incidences.
    let mut local = vec![u32::MAX; y.n];
    let mut touched: Vec<usize> = Vec::new();
    let mut count = vec![0u32; y.n];
    for q in q0..q1 {
        for t in &y.taps[q] {
            count[t.texel] += 1;
            if local[t.texel] == u32::MAX {
                local[t.texel] = touched.len() as u32;
                touched.push(t.texel);
            }
        }
    }
    SCRATCH.with_borrow_mut(|(dm, db)| {
        dm.clear();
        dm.resize(touched.len() * x.n, [0.0; 18]);
        db.clear();
        db.resize(touched.len() * x.n * CH, 0.0);
        contract::<CH>(x, y, band, &local, dm, db);
        let mut part = BandPart {
            owned: Vec::new(),
            shared: Vec::new(),
            end: q1,
        };
        for (i, &t) in touched.iter().enumerate() {
            let m = &dm[i * x.n..(i + 1) * x.n];
            let b = db[i * x.n * CH..(i + 1) * x.n * CH].to_vec();
            if count[t] == y.inc[t] {
                part.owned.push((t, compress(m, b, x, y, t, scale)));
            } else {
                part.shared.push((t, DenseRow { m: m.to_vec(), b }));
            }
        }
        part
    })
}

/// The cells' contributions to the dense rows (`local[texel row]` is a row's index in them).
fn contract<const CH: usize>(
    x: &AxisTables,
    y: &AxisTables,
    band: &CellGrid,
    local: &[u32],
    dm: &mut [[f64; 18]],
    db: &mut [f64],
) {
    let nx = band.xa.cells();
    let nrows = band.rho.len() / nx;
    let (q0, q1) = (band.q0, band.q0 + nrows);
    let dot3 = |c: &[f64; 3], h: &[f64; 3]| c[0] * h[0] + c[1] * h[1] + c[2] * h[2];
    for q in q0..q1 {
        let ty = &y.taps[q];
        let (yp, yu) = (&y.prod[q], y.uprod.get(q));
        let rows = [
            local[ty[0].texel] as usize * x.n,
            local[ty[1].texel] as usize * x.n,
        ];
        let (ysl, yusl) = (&y.slot[q], &y.uslot);
        for p in 0..nx {
            let c = (q - q0) * nx + p;
            let m = &band.rho[c];
            if m[0] == 0.0 {
                continue;
            }
            let tx = &x.taps[p];
            let (xp, xsl) = (&x.prod[p], &x.slot[p]);
            // h[a] = sum_b (y product)[b] m[3a + b].
            let cy = |c: &[f64; 3]| {
                [
                    c[0] * m[0] + c[1] * m[1] + c[2] * m[2],
                    c[0] * m[3] + c[1] * m[4] + c[2] * m[5],
                    c[0] * m[6] + c[1] * m[7] + c[2] * m[8],
                ]
            };
            let h01 = cy(&yp[0][1]);
            let hll = [[cy(&yp[0][0]), h01], [h01, cy(&yp[1][1])]];
            let hlu = yu.map(|u| [[cy(&u[0][0]), cy(&u[0][1])], [cy(&u[1][0]), cy(&u[1][1])]]);
            // M_ll contributions, x products shared by both rows.
            let v01 = [
                dot3(&xp[0][1], &hll[0][0]),
                dot3(&xp[0][1], &hll[0][1]),
                dot3(&xp[0][1], &hll[1][1]),
            ];
            let f = &band.f[c * 4 * CH..(c + 1) * 4 * CH];
            for i in 0..2 {
                for kx in 0..2 {
                    let jx = tx[kx].texel;
                    let e = &mut dm[rows[i] + jx];
                    for i2 in 0..2 {
                        let sy = ysl[i][i2] as usize;
                        let h = &hll[i][i2];
                        // (kx, kx) and (kx, 1 - kx): the mixed product is shared.
                        let same = dot3(&xp[kx][kx], h);
                        let mixed = v01[i + i2];
                        e[3 * sy + xsl[kx][kx] as usize] += same;
                        e[3 * sy + xsl[kx][1 - kx] as usize] += mixed;
                    }
                    if let Some(hlu) = &hlu {
                        let (xu, xusl) = (&x.uprod[p], &x.uslot[p]);
                        for i2 in 0..2 {
                            let sy = yusl[q][i][i2] as usize;
                            let h = &hlu[i][i2];
                            for k2 in 0..2 {
                                e[9 + 3 * sy + xusl[kx][k2] as usize] += dot3(&xu[kx][k2], h);
                            }
                        }
                    }
                    // b: weight (ax + bx S)(ay + by T) against the f moments.
                    let w = [
                        tx[kx].a * ty[i].a,
                        tx[kx].a * ty[i].b,
                        tx[kx].b * ty[i].a,
                        tx[kx].b * ty[i].b,
                    ];
                    let bo = &mut db[(rows[i] + jx) * CH..(rows[i] + jx + 1) * CH];
                    for k in 0..CH {
                        bo[k] += w[0] * f[k]
                            + w[1] * f[CH + k]
                            + w[2] * f[2 * CH + k]
                            + w[3] * f[3 * CH + k];
                    }
                }
            }
        }
    }
}

/// Assembles every level `1..L` of the chain of `level0` over `measure`.
pub(crate) fn assemble(measure: &SurfaceMeasure, level0: &Image) -> Assembly {
    assemble_with(measure, level0, true)
}

/// [`assemble`]; without `coupling` the `M_l,l+1` are left out (every level is assembled as
/// if it were the coarsest): all `pam-bilinear` needs, for about a third less work.
pub(crate) fn assemble_with(measure: &SurfaceMeasure, level0: &Image, coupling: bool) -> Assembly {
    let (w, h, edges) = (measure.width(), measure.height(), measure.edges());
    let levels = level_count(w, h);
    let ch = level0.channels;
    let total = measure.total();
    let scale = if total > 0.0 && total.is_finite() {
        total
    } else {
        1.0
    };
    let floor = 1e-14 * total / scale;
    if levels < 2 {
        return Assembly {
            channels: ch,
            levels: Vec::new(),
            floor,
            scale,
        };
    }
    let tables: Vec<(AxisTables, AxisTables)> = (1..levels)
        .map(|l| {
            let coarsest = l + 1 == levels || !coupling;
            let xa = Axis::coarse(w, l, levels, edges.u);
            let ya = Axis::coarse(h, l, levels, edges.v);
            (
                AxisTables::new(&xa, l, coarsest),
                AxisTables::new(&ya, l, coarsest),
            )
        })
        .collect();
    // Per level: finished rows, and partial rows waiting for the bands below them. A texel
    // row is complete once the bands have passed the last grid row whose taps reach it.
    struct Merge {
        rows: Vec<Option<Row>>,
        pending: Vec<Option<DenseRow>>,
        waiting: Vec<usize>,
        last: Vec<usize>,
    }
    let mut merges: Vec<Merge> = tables
        .iter()
        .map(|(_, y)| {
            let mut last = vec![0; y.n];
            for (q, t) in y.taps.iter().enumerate() {
                last[t[0].texel] = q;
                last[t[1].texel] = q;
            }
            Merge {
                rows: (0..y.n).map(|_| None).collect(),
                pending: (0..y.n).map(|_| None).collect(),
                waiting: Vec::new(),
                last,
            }
        })
        .collect();
    CellGrid::stream(
        measure,
        level0,
        |band| {
            let (x, y) = &tables[band.level - 1];
            assemble_band(x, y, band, 1.0 / scale)
        },
        |level, part| {
            let (x, y) = &tables[level - 1];
            let m = &mut merges[level - 1];
            for (t, r) in part.owned {
                debug_assert!(m.rows[t].is_none());
                m.rows[t] = Some(r);
            }
            for (t, d) in part.shared {
                match &mut m.pending[t] {
                    Some(p) => p.add(&d),
                    slot => {
                        *slot = Some(d);
                        m.waiting.push(t);
                    }
                }
            }
            let end = part.end;
            let (rows, pending, last) = (&mut m.rows, &mut m.pending, &m.last);
            m.waiting.retain(|&t| {
                if last[t] < end {
                    rows[t] = Some(pending[t].take().unwrap().compress(x, y, t, 1.0 / scale));
                    false
                } else {
                    true
                }
            });
        },
    );
    let mut out = Vec::with_capacity(levels - 1);
    for ((x, y), m) in tables.into_iter().zip(merges) {
        debug_assert!(m.waiting.is_empty());
        let rows: Vec<Row> = m
            .rows
            .into_iter()
            .enumerate()
            .map(|(t, r)| r.unwrap_or_else(|| DenseRow::new(x.n, ch).compress(&x, &y, t, 1.0)))
            .collect();
        out.push(LevelSystem { x, y, rows });
    }
    Assembly {
        channels: ch,
        levels: out,
        floor,
        scale,
    }
}
