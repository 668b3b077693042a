//! What the unit tests share: a seeded generator (tests must not depend on a crate's RNG
//! stream), random meshes and images of arbitrary values.

use glam::{DVec2, DVec3};

use crate::image::Image;
use crate::mesh::{Mesh, Triangle};

/// A small deterministic generator of values in `[0, 1)`.
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` well-shaped triangles (quadrature in the tests cannot resolve slivers) with UVs in
/// `[lo, hi]^2`, of radius `0.05` to `0.05 + spread`, and random 3-D positions.
pub fn random_mesh(n: usize, seed: u64, lo: f64, hi: f64, spread: f64) -> Mesh {
    let mut r = Lcg(seed);
    let mut triangles = Vec::new();
    for _ in 0..n {
        // Centres far enough inside that every vertex stays in [lo, hi].
        let span = hi - lo - 0.3;
        let c = DVec2::new(lo + 0.15 + span * r.next(), lo + 0.15 + span * r.next());
        let (theta, radius) = (r.next() * 6.3, 0.05 + spread * r.next());
        let mut uv = [DVec2::ZERO; 3];
        let mut pos = [DVec3::ZERO; 3];
        for k in 0..3 {
            let a = theta + k as f64 * 2.1 + 0.3 * r.next();
            uv[k] = c + DVec2::new(a.cos(), a.sin()) * radius;
            pos[k] = DVec3::new(r.next(), r.next(), r.next()) * 2.0;
        }
        triangles.push(Triangle { pos, uv });
    }
    Mesh { triangles }
}

/// An image of `Lcg(seed)`'s values, texel by texel.
pub fn noise(w: usize, h: usize, ch: usize, seed: u64) -> Image {
    let mut r = Lcg(seed);
    let mut img = Image::new(w, h, ch);
    img.data.iter_mut().for_each(|x| *x = r.next() as f32);
    img
}

/// An image of arbitrary values in `[-50, 50)`, for what a fill must overwrite.
pub fn garbage(w: usize, h: usize, ch: usize) -> Image {
    let mut im = Image::new(w, h, ch);
    for (i, v) in im.data.iter_mut().enumerate() {
        *v = ((i * 7919) % 1000) as f32 / 10.0 - 50.0;
    }
    im
}

/// `f` run on a pool of `threads` threads (results must not depend on how many).
pub fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads);
    pool.build().unwrap().install(f)
}
