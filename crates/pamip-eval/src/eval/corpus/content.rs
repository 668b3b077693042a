//! The corpus's generated worst cases (its `text` and `noise` textures; the checker is the
//! plane's own, [`crate::render::scene::plane_texture`]): made in code from a seed, so that the
//! same seed and size give the same texels on every machine (integer arithmetic and exact
//! divisions only).

use crate::image::Image;

/// SplitMix64 (Steele, Lea and Flood 2014): a small, well-mixed generator whose whole state is
/// the seed, so the corpus needs no dependency and no platform's generator.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform integer in `0..n` (`n >= 1`; the bias of the modulo is below `n / 2^64`).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
}

/// White noise: every channel of every texel an independent uniform 8-bit stored value
/// (`k / 255`, `k` in `0..=255`), `channels` per texel.
pub fn noise(width: usize, height: usize, channels: usize, seed: u64) -> Image {
    let mut rng = SplitMix64::new(seed);
    let mut img = Image::new(width, height, channels);
    for x in img.data.iter_mut() {
        *x = rng.below(256) as f32 / 255.0;
    }
    img
}

/// Glyph box of [`text`]: 5 texels wide, 7 high (a classic bitmap font's cell).
pub const GLYPH_W: usize = 5;
pub const GLYPH_H: usize = 7;
/// Horizontal advance (one blank column between glyphs) and line pitch (three blank rows).
pub const ADVANCE: usize = GLYPH_W + 1;
pub const LINE_PITCH: usize = GLYPH_H + 3;
/// Blank border around the page, texels.
pub const MARGIN: usize = 8;
/// Glyphs in the alphabet.
pub const ALPHABET: usize = 64;
/// Stored values of the ink and the paper (8-bit steps, like print on paper: away from 0 and 1
/// so that a method's overshoot is not hidden by the storable range).
pub const INK: u8 = 16;
pub const PAPER: u8 = 240;

/// The strokes glyphs are made of, on the `5 x 7` box: one-texel lines, as in a 14-segment
/// display. Each is a list of `(x, y)` texels.
fn segments() -> Vec<Vec<(usize, usize)>> {
    let h = |y: usize, x0: usize, x1: usize| (x0..=x1).map(|x| (x, y)).collect::<Vec<_>>();
    let v = |x: usize, y0: usize, y1: usize| (y0..=y1).map(|y| (x, y)).collect::<Vec<_>>();
    // Diagonals from a corner to the centre (2, 3), one texel per row.
    let d = |x0: usize| -> Vec<(usize, usize)> {
        (0..=3)
            .map(|t| {
                (
                    if x0 == 0 {
                        (2 * t) / 3
                    } else {
                        4 - (2 * t) / 3
                    },
                    t,
                )
            })
            .collect()
    };
    let flip = |s: Vec<(usize, usize)>| s.into_iter().map(|(x, y)| (x, 6 - y)).collect();
    vec![
        h(0, 0, 4),
        h(3, 0, 2),
        h(3, 2, 4),
        h(6, 0, 4),
        v(0, 0, 3),
        v(0, 3, 6),
        v(4, 0, 3),
        v(4, 3, 6),
        v(2, 0, 3),
        v(2, 3, 6),
        d(0),
        d(4),
        flip(d(0)),
        flip(d(4)),
    ]
}

/// The alphabet: [`ALPHABET`] glyphs, each 3 to 6 distinct strokes of [`segments`] drawn by
/// `rng`; a glyph is a `5 x 7` mask, row-major.
fn alphabet(rng: &mut SplitMix64) -> Vec<[bool; GLYPH_W * GLYPH_H]> {
    let segs = segments();
    (0..ALPHABET)
        .map(|_| {
            let mut g = [false; GLYPH_W * GLYPH_H];
            let strokes = 3 + rng.below(4) as usize;
            let mut chosen = Vec::with_capacity(strokes);
            while chosen.len() < strokes {
                let s = rng.below(segs.len() as u64) as usize;
                if !chosen.contains(&s) {
                    chosen.push(s);
                }
            }
            for s in chosen {
                for &(x, y) in &segs[s] {
                    g[y * GLYPH_W + x] = true;
                }
            }
            g
        })
        .collect()
}

/// Pixel-aligned text: one grey channel, [`INK`] glyphs with one-texel strokes on [`PAPER`],
/// laid out as a page of words. The alphabet, the words (1 to 9 glyphs, one blank cell between
/// words) and the paragraphs (a blank line with probability 1/8 after each line; lines end
/// early with probability 1/6, as a paragraph's last line does) all come from `seed`. No font
/// file: every glyph is made of `segments`.
pub fn text(width: usize, height: usize, seed: u64) -> Image {
    let mut rng = SplitMix64::new(seed);
    let glyphs = alphabet(&mut rng);
    let (ink, paper) = (f32::from(INK) / 255.0, f32::from(PAPER) / 255.0);
    let mut img = Image::filled(width, height, &[paper]);
    let right = width.saturating_sub(MARGIN);
    let mut y = MARGIN;
    while y + GLYPH_H <= height.saturating_sub(MARGIN) {
        let end = if rng.below(6) == 0 {
            MARGIN + (right.saturating_sub(MARGIN)) / 2
        } else {
            right
        };
        let mut x = MARGIN;
        loop {
            let len = 1 + rng.below(9) as usize;
            if x + len * ADVANCE > end + 1 {
                break;
            }
            for _ in 0..len {
                let g = &glyphs[rng.below(ALPHABET as u64) as usize];
                for gy in 0..GLYPH_H {
                    for gx in 0..GLYPH_W {
                        if g[gy * GLYPH_W + gx] {
                            img.texel_mut(x + gx, y + gy)[0] = ink;
                        }
                    }
                }
                x += ADVANCE;
            }
            x += ADVANCE;
        }
        y += LINE_PITCH;
        if rng.below(8) == 0 {
            y += LINE_PITCH;
        }
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_matches_the_reference_sequence() {
        // The first outputs for seed 1234567 of the published reference implementation.
        let mut r = SplitMix64::new(1234567);
        let want = [
            6457827717110365317u64,
            3203168211198807973,
            9817491932198370423,
            4593380528125082431,
            16408922859458223821,
        ];
        for w in want {
            assert_eq!(r.next_u64(), w);
        }
    }

    #[test]
    fn strokes_are_one_texel_wide_and_inside_the_box() {
        for s in segments() {
            assert!(s.len() >= 3);
            for w in s.windows(2) {
                // Consecutive texels of a stroke touch (4- or 8-neighbours): a line, no gaps.
                let (a, b) = (w[0], w[1]);
                assert!(a.0.abs_diff(b.0) <= 1 && a.1.abs_diff(b.1) <= 1 && a != b);
            }
            assert!(s.iter().all(|&(x, y)| x < GLYPH_W && y < GLYPH_H));
        }
    }

    #[test]
    fn text_is_ink_on_paper_and_depends_on_the_seed_only() {
        let a = text(128, 96, 7);
        assert_eq!(a, text(128, 96, 7));
        assert_ne!(a.data, text(128, 96, 8).data);
        let (ink, paper) = (f32::from(INK) / 255.0, f32::from(PAPER) / 255.0);
        assert!(a.data.iter().all(|&x| x == ink || x == paper));
        let inked = a.data.iter().filter(|&&x| x == ink).count();
        assert!(inked > 128 * 96 / 20, "{inked} ink texels");
        // The margins stay blank.
        for y in 0..96 {
            for x in 0..128 {
                if x < MARGIN || y < MARGIN || x >= 128 - MARGIN || y >= 96 - MARGIN {
                    assert_eq!(a.texel(x, y)[0], paper, "({x},{y})");
                }
            }
        }
        // Tiny pages make no text, and no panic.
        for (w, h) in [(1, 1), (8, 40), (20, 20)] {
            assert!(text(w, h, 1).data.iter().all(|&x| x == paper));
        }
    }

    #[test]
    fn noise_is_uniform_and_seeded() {
        let a = noise(64, 64, 3, 11);
        assert_eq!(a, noise(64, 64, 3, 11));
        assert_ne!(a.data, noise(64, 64, 3, 12).data);
        let mean = a.data.iter().map(|&x| f64::from(x)).sum::<f64>() / a.data.len() as f64;
        assert!((mean - 0.5).abs() < 0.02, "{mean}");
        assert!(a.data.iter().all(|&x| (x * 255.0).round() == x * 255.0));
    }
}
