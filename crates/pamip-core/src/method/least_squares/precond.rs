//! Additive Schwarz preconditioning over overlapping 2 x 2 texel patches.
//!
//! `P^-1 = sum over patches p of R_p' A_pp^-1 R_p`, `A_pp` the 4 x 4 block of a level's
//! diagonal block (`same M_ll + tau`) on the patch's texels. Mass matrices are well conditioned
//! except where a chart cuts texel supports into slivers or is only a few texels wide: there
//! the hats that share the cut cells are nearly dependent, which Jacobi scaling cannot see. A
//! patch holds exactly the four hats of a cell, so exact patch inverses remove that
//! near-dependence (as for the finite cell method, de Prenter et al., CMAME 2017); in uniform
//! regions they halve Jacobi's condition number.
//!
//! Storage stays small: where the block is close to the *scaled model* `S (Ky (x) Kx) S`
//! (`K` the exact 1-D integrals of the level's hats, `S = diag(sqrt(K_jj / A_jj))`; exact for a
//! constant density) its inverse is applied axis by axis from per-axis 2 x 2 inverses and one
//! scale per texel, and only the other patches keep a packed inverse. Patches overlap, so their
//! contributions add up texel by texel in a fixed order: two or three colour passes of patch
//! rows that touch disjoint texel rows. `r' z` comes out of the same passes as the sum of the
//! patches' `r_p' A_pp^-1 r_p`.

use rayon::prelude::*;

use super::system::LevelSystem;

/// Marks a patch that uses the scaled model in [`LevelPrecond::rec`].
const MODEL: u32 = u32::MAX;
/// Marks a patch none of whose texels is used (outside every chart: about half the patches of
/// a typical atlas): it contributes nothing and is skipped.
const DEAD: u32 = u32::MAX - 1;

/// A patch whose scaled block `S^-1 A S^-1` differs from the uniform-density shape `K` by at
/// most this, off the diagonal and relative to `K`'s diagonal, uses the model instead of an
/// exact inverse. With 0.1 the iteration counts equal those of exact inverses everywhere
/// (measured on the spot asset; 0.25 costs one more iteration per level), and only patches at
/// chart borders keep an inverse.
const MODEL_DEVIATION: f64 = 0.1;

/// Patches along one axis: pairs of neighbouring texels (one texel when the axis has one).
fn axis_patches(n: usize, wrap: bool) -> Vec<[u32; 2]> {
    if n == 1 {
        vec![[0, 0]]
    } else if wrap && n > 2 {
        (0..n as u32).map(|i| [i, (i + 1) % n as u32]).collect()
    } else {
        (0..n as u32 - 1).map(|i| [i, i + 1]).collect()
    }
}

/// One level's patches and their inverse blocks.
pub(crate) struct LevelPrecond {
    px: Vec<[u32; 2]>,
    py: Vec<[u32; 2]>,
    /// Per-axis inverses of the 2 x 2 blocks of the 1-D integrals `k` on each axis patch
    /// (row-major; a one-texel patch has `[1 / k, 0, 0, 0]`).
    ix: Vec<[f64; 4]>,
    iy: Vec<[f64; 4]>,
    /// Per patch (`py * px.len() + px`): `DEAD` when it has no used texel, `MODEL` when its
    /// block is close to the scaled model
    /// `S (Ky (x) Kx) S` (exact for a uniform density), else the index of its inverse in `inv`.
    rec: Vec<Vec<u32>>,
    /// Per texel: `sqrt(K_jj / A_jj)` (0 for unused texels), the model's scaling (a
    /// preconditioner needs no more precision).
    sigma: Vec<f32>,
    /// Per patch row, the inverse blocks of its other patches, packed upper triangle over the
    /// corners `(x0,y0), (x1,y0), (x0,y1), (x1,y1)` (corners repeating an earlier one carry
    /// zeros).
    inv: Vec<Vec<[f64; 10]>>,
    /// Colour of each patch row: rows of one colour touch disjoint texel rows.
    colour: Vec<u8>,
}

/// The texels of a patch as `(x, y)`, with `None` for a corner repeating an earlier one.
fn corners(px: [u32; 2], py: [u32; 2]) -> [Option<(usize, usize)>; 4] {
    let (x0, x1, y0, y1) = (
        px[0] as usize,
        px[1] as usize,
        py[0] as usize,
        py[1] as usize,
    );
    [
        Some((x0, y0)),
        (x1 != x0).then_some((x1, y0)),
        (y1 != y0).then_some((x0, y1)),
        (x1 != x0 && y1 != y0).then_some((x1, y1)),
    ]
}

/// Index of `(i, k)` in a packed symmetric 4 x 4 block.
const PACK: [[usize; 4]; 4] = {
    let mut t = [[0; 4]; 4];
    let mut n = 0;
    let mut i = 0;
    while i < 4 {
        let mut k = i;
        while k < 4 {
            t[i][k] = n;
            t[k][i] = n;
            n += 1;
            k += 1;
        }
        i += 1;
    }
    t
};

/// Inverses of the 2 x 2 blocks of `k` on each patch of one axis.
fn axis_inverses(pat: &[[u32; 2]], t: &super::system::AxisTables) -> Vec<[f64; 4]> {
    let k = |a: u32, b: u32| {
        let s = t.part[a as usize].iter().position(|&p| p == b).unwrap();
        t.k[a as usize][s]
    };
    pat.iter()
        .map(|&[a, b]| {
            if a == b {
                [1.0 / k(a, a), 0.0, 0.0, 0.0]
            } else {
                let (p, q, r, s) = (k(a, a), k(a, b), k(b, a), k(b, b));
                let det = p * s - q * r;
                [s / det, -q / det, -r / det, p / det]
            }
        })
        .collect()
}

impl LevelPrecond {
    pub fn new(s: &LevelSystem, same: f64, tau: &[f32], used: &[bool]) -> LevelPrecond {
        let (w, h) = (s.width(), s.height());
        let px = axis_patches(w, s.x.wrap);
        let py = axis_patches(h, s.y.wrap);
        let n_odd_wrap = s.y.wrap && h > 2 && h % 2 == 1;
        let colour: Vec<u8> = (0..py.len())
            .map(|i| {
                if n_odd_wrap && i == py.len() - 1 {
                    2
                } else {
                    (i % 2) as u8
                }
            })
            .collect();
        debug_assert!((0..py.len()).all(|i| colour[i] != 0
            || (i % 2 == 0 && py[i][0] as usize == i && (py[i][1] as usize == i + 1 || h == 1))));
        let ix = axis_inverses(&px, &s.x);
        let iy = axis_inverses(&py, &s.y);
        let kdiag = |x: usize, y: usize| s.x.k[x][0] * s.y.k[y][0];
        let sigma: Vec<f32> = (0..w * h)
            .into_par_iter()
            .map(|j| {
                let (x, y) = (j % w, j / w);
                if used[j] {
                    (kdiag(x, y) / (same * s.diag(x, y) + f64::from(tau[j]))).sqrt() as f32
                } else {
                    0.0
                }
            })
            .collect();
        // Per axis patch `[a, b]`: the slots of `b` among `a`'s partners and of `a` among `b`'s
        // (neighbours always are partners), so that entries need no search.
        let slots = |pat: &[[u32; 2]], t: &super::system::AxisTables| -> Vec<[Option<u8>; 2]> {
            let find = |a: u32, b: u32| t.part[a as usize].iter().position(|&p| p == b);
            pat.iter()
                .map(|&[a, b]| [find(a, b).map(|v| v as u8), find(b, a).map(|v| v as u8)])
                .collect()
        };
        let (sx, sy) = (slots(&px, &s.x), slots(&py, &s.y));
        // Slot from corner side `i` to side `k` (0: first texel of the axis patch, 1: second).
        let slot = |sl: &[Option<u8>; 2], i: usize, k: usize| -> Option<usize> {
            if i == k {
                Some(0)
            } else {
                sl[i].map(usize::from)
            }
        };
        // Per patch: None for the model, Some(inverse) otherwise.
        let block = |p: usize| -> Option<[f64; 10]> {
            let (jx, jy) = (p % px.len(), p / px.len());
            let c = corners(px[jx], py[jy]);
            // (A dead patch, see `dead`, is never asked for.)
            // One density on all four texels: the model is exact.
            let rho = |(x, y): (usize, usize)| {
                let row = &s.rows[y];
                (row.rec[x] == super::system::UNIFORM && used[y * w + x]).then_some(row.rho[x])
            };
            let r0 = rho(c[0].unwrap());
            if r0.is_some_and(|r| r > 0.0) && c.iter().flatten().all(|&t| rho(t) == r0) {
                return None;
            }
            // Slots `(y, x)` from corner `i` to corner `k`, shared by the block and the test.
            let ks: [[Option<(usize, usize)>; 4]; 4] = std::array::from_fn(|i| {
                std::array::from_fn(|k| {
                    Some((slot(&sy[jy], i >> 1, k >> 1)?, slot(&sx[jx], i & 1, k & 1)?))
                })
            });
            let mut a = [[0.0; 4]; 4];
            let mut live = [false; 4];
            let mut all = true;
            for i in 0..4 {
                let Some((ax, ay)) = c[i] else { continue };
                if !used[ay * w + ax] {
                    all = false;
                    continue;
                }
                live[i] = true;
                for k in 0..4 {
                    if let Some((bx, by)) = c[k] {
                        if let (true, Some((ky, kx))) = (used[by * w + bx], ks[i][k]) {
                            a[i][k] = same * s.entry(ax, ay, ky, kx);
                        }
                    }
                }
                a[i][i] += f64::from(tau[ay * w + ax]);
            }
            if all {
                // Deviation of S^-1 A S^-1 from K off the diagonal, relative to K's diagonal
                // (`|n - kk| <= dev sqrt(K_ii K_kk)`, squared; the block is symmetric up to
                // rounding, so each pair is checked once).
                let close = (0..4).all(|i| {
                    let Some((ax, ay)) = c[i] else { return true };
                    (i + 1..4).all(|k| {
                        let Some((bx, by)) = c[k] else { return true };
                        let kk = ks[i][k].map_or(0.0, |(ky, kx)| s.y.k[ay][ky] * s.x.k[ax][kx]);
                        let n = a[i][k] * sigma[ay * w + ax] as f64 * sigma[by * w + bx] as f64;
                        let d = n - kk;
                        d * d <= MODEL_DEVIATION * MODEL_DEVIATION * kdiag(ax, ay) * kdiag(bx, by)
                    })
                });
                if close {
                    return None;
                }
            }
            let full = invert(a, live);
            let mut packed = [0.0; 10];
            for i in 0..4 {
                for k in i..4 {
                    packed[PACK[i][k]] = full[4 * i + k];
                }
            }
            Some(packed)
        };
        // Patch rows in parallel, each compact (a model patch costs no storage).
        let (rec, inv): (Vec<Vec<u32>>, Vec<Vec<[f64; 10]>>) = (0..py.len())
            .into_par_iter()
            .map(|i| {
                let (mut rec, mut inv) = (Vec::with_capacity(px.len()), Vec::new());
                for j in 0..px.len() {
                    let dead = corners(px[j], py[i])
                        .iter()
                        .flatten()
                        .all(|&(x, y)| !used[y * w + x]);
                    if dead {
                        rec.push(DEAD);
                        continue;
                    }
                    match block(i * px.len() + j) {
                        None => rec.push(MODEL),
                        Some(b) => {
                            rec.push(inv.len() as u32);
                            inv.push(b);
                        }
                    }
                }
                inv.shrink_to_fit();
                (rec, inv)
            })
            .unzip();
        LevelPrecond {
            px,
            py,
            ix,
            iy,
            rec,
            sigma,
            inv,
            colour,
        }
    }

    /// `y_p = A_pp^-1 r_p` for patch row `i`, patch `j`, with `r` holding texel rows from
    /// `y0` on: the corners, `y_p` at them, and `r_p' y_p` (the patch's share of `r' z`).
    #[inline]
    #[allow(clippy::type_complexity)]
    fn solve<const G: usize>(
        &self,
        w: usize,
        i: usize,
        j: usize,
        r: &[f64],
        y0: usize,
    ) -> ([Option<(usize, usize)>; 4], [[f64; G]; 4], [f64; G]) {
        let c = corners(self.px[j], self.py[i]);
        if self.rec[i][j] == DEAD {
            return ([None; 4], [[0.0; G]; 4], [0.0; G]);
        }
        let mut rv = [[0.0; G]; 4];
        for (k, c) in c.iter().enumerate() {
            if let Some((x, y)) = c {
                let t = ((y - y0) * w + x) * G;
                rv[k].copy_from_slice(&r[t..t + G]);
            }
        }
        let zv = patch_inverse(
            self.rec[i][j],
            (&self.ix[j], &self.iy[i]),
            &self.inv[i],
            || c.map(|c| c.map_or(0.0, |(x, y)| self.sigma[y * w + x] as f64)),
            &rv,
        );
        let mut rz = [0.0; G];
        for k in 0..4 {
            for g in 0..G {
                rz[g] += rv[k][g] * zv[k][g];
            }
        }
        (c, zv, rz)
    }

    /// Adds `A_pp^-1 r_p` of patch `j` of patch row `i` into `z` and its `r_p' y_p` to `rz`,
    /// by [`Self::solve`]: the general path of [`Self::patch_row`], for the patches on a
    /// one-texel axis (rare: kept out of the main loop).
    ///
    /// # Safety
    /// As for [`Self::patch_row`].
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    unsafe fn general_patch<const G: usize>(
        &self,
        w: usize,
        i: usize,
        j: usize,
        r: &[f64],
        ry0: usize,
        z: *mut f64,
        zy0: usize,
        rz: &mut [f64; G],
    ) {
        let (c4, zv, d) = self.solve::<G>(w, i, j, r, ry0);
        for (k, c4) in c4.iter().enumerate() {
            if let Some((xx, yy)) = c4 {
                let t = ((yy - zy0) * w + xx) * G;
                for g in 0..G {
                    *z.add(t + g) += zv[k][g];
                }
            }
        }
        for g in 0..G {
            rz[g] += d[g];
        }
    }

    /// Adds `A_pp^-1 r_p` of every patch of patch row `i` into `z` and returns the row's share
    /// of `r' z`. `r` holds texel rows from `ry0` on, `z` (a raw pointer) from `zy0` on.
    ///
    /// # Safety
    /// `z` must be valid for the texel rows `py[i]` (relative to `zy0`), and no other thread
    /// may access those rows meanwhile.
    #[inline]
    unsafe fn patch_row<const G: usize>(
        &self,
        w: usize,
        i: usize,
        r: &[f64],
        ry0: usize,
        z: *mut f64,
        zy0: usize,
    ) -> [f64; G] {
        let mut rz = [0.0; G];
        let [y0, y1] = self.py[i].map(|y| y as usize);
        if y0 == y1 {
            for j in 0..self.px.len() {
                self.general_patch::<G>(w, i, j, r, ry0, z, zy0, &mut rz);
            }
            return rz;
        }
        let (iy, inv) = (&self.iy[i], &self.inv[i][..]);
        let (ra, rb) = ((y0 - ry0) * w, (y1 - ry0) * w);
        let (za, zb) = ((y0 - zy0) * w, (y1 - zy0) * w);
        let (sa, sb) = (y0 * w, y1 * w);
        let recs = &self.rec[i];
        for (j, (&[x0, x1], ix)) in self.px.iter().zip(&self.ix).enumerate() {
            let (x0, x1) = (x0 as usize, x1 as usize);
            if x0 == x1 {
                self.general_patch::<G>(w, i, j, r, ry0, z, zy0, &mut rz);
                continue;
            }
            if recs[j] == DEAD {
                continue;
            }
            // Corners (x0,y0), (x1,y0), (x0,y1), (x1,y1).
            let rt = [(ra + x0) * G, (ra + x1) * G, (rb + x0) * G, (rb + x1) * G];
            let zt = [(za + x0) * G, (za + x1) * G, (zb + x0) * G, (zb + x1) * G];
            let rv: [[f64; G]; 4] = rt.map(|t| std::array::from_fn(|g| r[t + g]));
            let zv = patch_inverse(
                recs[j],
                (ix, iy),
                inv,
                || [sa + x0, sa + x1, sb + x0, sb + x1].map(|t| self.sigma[t] as f64),
                &rv,
            );
            for k in 0..4 {
                for g in 0..G {
                    rz[g] += rv[k][g] * zv[k][g];
                    *z.add(zt[k] + g) += zv[k][g];
                }
            }
        }
        rz
    }

    /// One conjugate-gradient update fused with the preconditioner, on this level:
    /// `x += alpha p`, `r -= alpha q`, then `q = P^-1 r` (the buffer of `q` becomes `z`).
    /// Returns per channel `(||r||_W^2, r' z)`; texel rows are owned by the tasks of the
    /// first colour, which update them before they apply their patches.
    #[allow(clippy::too_many_arguments)]
    pub fn update_apply<const G: usize>(
        &self,
        w: usize,
        inv_diag: &[f32],
        alpha: [f64; G],
        x: &mut [f64],
        r: &mut [f64],
        p: &[f64],
        q: &mut [f64],
    ) -> ([f64; G], [f64; G]) {
        let rl = w * G;
        let parallel = self.px.len() * self.py.len() >= 4096;
        // First colour: chunk c holds texel rows 2c and 2c + 1 (and patch row 2c if it is
        // first-colour and spans exactly those rows).
        let body0 = |(c, (((x, r), q), p)): (usize, RowPair<'_>)| {
            let mut rw = [0.0; G];
            for (t, ((x, r), (q, p))) in x
                .chunks_exact_mut(G)
                .zip(r.chunks_exact_mut(G))
                .zip(q.chunks_exact_mut(G).zip(p.chunks_exact(G)))
                .enumerate()
            {
                let d = f64::from(inv_diag[2 * c * w + t]);
                for g in 0..G {
                    x[g] += alpha[g] * p[g];
                    r[g] -= alpha[g] * q[g];
                    rw[g] += r[g] * r[g] * d;
                    q[g] = 0.0;
                }
            }
            let mut rz = [0.0; G];
            let i = 2 * c;
            let rows = r.len() / rl;
            let own = i < self.py.len()
                && self.colour[i] == 0
                && (self.py[i][0] as usize == i)
                && (self.py[i][1] as usize == i + rows - 1);
            if own {
                // SAFETY: this task owns texel rows i and i + 1, which are `q`.
                rz = unsafe { self.patch_row::<G>(w, i, r, i, q.as_mut_ptr(), i) };
            }
            (rw, rz)
        };
        let chunks: Vec<RowPair<'_>> = x
            .chunks_mut(2 * rl)
            .zip(r.chunks_mut(2 * rl))
            .zip(q.chunks_mut(2 * rl))
            .zip(p.chunks(2 * rl))
            .collect();
        let parts: Vec<([f64; G], [f64; G])> = if parallel {
            chunks.into_par_iter().enumerate().map(body0).collect()
        } else {
            chunks.into_iter().enumerate().map(body0).collect()
        };
        let (mut rw, mut rz) = ([0.0; G], [0.0; G]);
        for (a, b) in parts {
            for g in 0..G {
                rw[g] += a[g];
                rz[g] += b[g];
            }
        }
        // The first-colour patch rows are exactly the chunks' (see `new`); the others follow.
        for colour in 1..3u8 {
            self.colour_pass::<G>(w, colour, r, q, parallel, &mut rz);
        }
        (rw, rz)
    }

    /// `z = P^-1 r` on this level (`G` channels interleaved); returns `r' z` per channel.
    pub fn apply<const G: usize>(&self, w: usize, r: &[f64], z: &mut [f64]) -> [f64; G] {
        let parallel = self.px.len() * self.py.len() >= 4096;
        z.fill(0.0);
        let mut rz = [0.0; G];
        for colour in 0..3u8 {
            self.colour_pass::<G>(w, colour, r, z, parallel, &mut rz);
        }
        rz
    }

    /// Adds `A_pp^-1 r_p` of every patch of the patch rows of `colour` into `z` (rows of one
    /// colour write disjoint texel rows, so they run in parallel), and their shares of `r' z`
    /// to `rz`, in row order.
    fn colour_pass<const G: usize>(
        &self,
        w: usize,
        colour: u8,
        r: &[f64],
        z: &mut [f64],
        parallel: bool,
        rz: &mut [f64; G],
    ) {
        let rows: Vec<usize> = (0..self.py.len())
            .filter(|&i| self.colour[i] == colour)
            .collect();
        if rows.is_empty() {
            return;
        }
        let zp = SyncPtr(z.as_mut_ptr());
        let body = |&i: &usize| {
            let zp = &zp;
            // SAFETY: patch rows of one colour write disjoint texel rows of `z`.
            unsafe { self.patch_row::<G>(w, i, r, 0, zp.0, 0) }
        };
        let parts: Vec<[f64; G]> = if parallel {
            rows.par_iter().map(body).collect()
        } else {
            rows.iter().map(body).collect()
        };
        for part in parts {
            for g in 0..G {
                rz[g] += part[g];
            }
        }
    }
}

/// `A_pp^-1 r_p` for one live patch from its corner residuals `rv`: for a `MODEL` patch
/// `S (Iy (x) Ix) S r` (scale, along x, along y, scale) with the axis inverses `(ix, iy)` and
/// the corner scales `sigma()`, else the packed inverse `inv[rec]` of its patch row.
#[inline(always)]
fn patch_inverse<const G: usize>(
    rec: u32,
    (ix, iy): (&[f64; 4], &[f64; 4]),
    inv: &[[f64; 10]],
    sigma: impl FnOnce() -> [f64; 4],
    rv: &[[f64; G]; 4],
) -> [[f64; G]; 4] {
    let mut zv = [[0.0; G]; 4];
    match rec {
        MODEL => {
            let sg = sigma();
            for g in 0..G {
                let v = [
                    sg[0] * rv[0][g],
                    sg[1] * rv[1][g],
                    sg[2] * rv[2][g],
                    sg[3] * rv[3][g],
                ];
                let t0 = [ix[0] * v[0] + ix[1] * v[1], ix[2] * v[0] + ix[3] * v[1]];
                let t1 = [ix[0] * v[2] + ix[1] * v[3], ix[2] * v[2] + ix[3] * v[3]];
                zv[0][g] = sg[0] * (iy[0] * t0[0] + iy[1] * t1[0]);
                zv[1][g] = sg[1] * (iy[0] * t0[1] + iy[1] * t1[1]);
                zv[2][g] = sg[2] * (iy[2] * t0[0] + iy[3] * t1[0]);
                zv[3][g] = sg[3] * (iy[2] * t0[1] + iy[3] * t1[1]);
            }
        }
        rec => {
            let b = &inv[rec as usize];
            for (k, zv) in zv.iter_mut().enumerate() {
                let row = [b[PACK[k][0]], b[PACK[k][1]], b[PACK[k][2]], b[PACK[k][3]]];
                for g in 0..G {
                    zv[g] = row[0] * rv[0][g]
                        + row[1] * rv[1][g]
                        + row[2] * rv[2][g]
                        + row[3] * rv[3][g];
                }
            }
        }
    }
    zv
}

/// The chunks `((x, r), q), p` of one pair of texel rows.
type RowPair<'a> = (((&'a mut [f64], &'a mut [f64]), &'a mut [f64]), &'a [f64]);

struct SyncPtr(*mut f64);
unsafe impl Sync for SyncPtr {}
unsafe impl Send for SyncPtr {}

/// The inverse of the SPD block on its `live` corners (zeros elsewhere), by Cholesky; should
/// rounding leave it not positive definite (densities many orders of magnitude apart), the
/// inverse of its diagonal, which is SPD too.
fn invert(a: [[f64; 4]; 4], live: [bool; 4]) -> [f64; 16] {
    let idx: Vec<usize> = (0..4).filter(|&i| live[i]).collect();
    let n = idx.len();
    let diagonal = || {
        let mut out = [0.0; 16];
        for &i in &idx {
            if a[i][i] > 0.0 {
                out[5 * i] = 1.0 / a[i][i];
            }
        }
        out
    };
    let mut l = [[0.0; 4]; 4];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[idx[i]][idx[j]];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                // The regularised block keeps relative pivots near `eps` or above; far below,
                // rounding has taken over.
                if s.is_nan() || s <= 1e-10 * a[idx[i]][idx[i]] {
                    return diagonal();
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    // inv = L^-T L^-1, column by column.
    let mut out = [0.0; 16];
    for c in 0..n {
        let mut y = [0.0; 4];
        for i in 0..n {
            let mut s = if i == c { 1.0 } else { 0.0 };
            for k in 0..i {
                s -= l[i][k] * y[k];
            }
            y[i] = s / l[i][i];
        }
        let mut x = [0.0; 4];
        for i in (0..n).rev() {
            let mut s = y[i];
            for k in i + 1..n {
                s -= l[k][i] * x[k];
            }
            x[i] = s / l[i][i];
        }
        for r in 0..n {
            out[4 * idx[r] + idx[c]] = x[r];
        }
    }
    let sound = (0..n).all(|i| out[4 * idx[i] + idx[i]] > 0.0) && out.iter().all(|v| v.is_finite());
    if sound {
        out
    } else {
        diagonal()
    }
}
