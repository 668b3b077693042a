//! Temporary probe (not committed): statistics of the empty space of real atlases.
use std::path::Path;

use pamip::mesh::LoadOptions;
use pamip::{ColorSpace, EdgeMode, Edges, SurfaceMeasure};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let mesh_path = Path::new(&a[0]);
    let idx: Option<usize> = a.get(1).and_then(|s| s.parse().ok());
    let tex_override = a.get(2).filter(|s| !s.is_empty()).cloned();
    let color = match a.get(3).map(String::as_str) {
        Some("linear") => ColorSpace::Linear,
        _ => ColorSpace::Srgb,
    };
    let loaded = pamip::mesh::load(mesh_path, &LoadOptions { texture_index: idx }).unwrap();
    let src = match tex_override {
        Some(t) => pamip::mesh::TextureRef::File(t.into()),
        None => loaded.texture.clone().unwrap(),
    };
    let tex = pamip::texture::load::load_texture(&src, Some(color)).unwrap();
    let edges = loaded.edges.unwrap_or(Edges::both(EdgeMode::Repeat));
    let img = &tex.image;
    let (w, h, ch) = (img.width, img.height, img.channels);
    let areas = SurfaceMeasure::areas(&loaded.mesh, w, h, edges).texel_areas();
    let used: Vec<bool> = areas.iter().map(|&x| x > 0.0).collect();
    let empty = used.iter().filter(|&&u| !u).count();
    if let Ok(out) = std::env::var("MAGENTA") {
        // Spot's charts on magenta: texels within one texel of the surface keep their colour.
        let st = tex.to_stored(img);
        let mut buf = image::RgbImage::new(w as u32, h as u32);
        for y in 0..h {
            for x in 0..w {
                let near = (-1i64..=1).any(|dy| {
                    (-1i64..=1).any(|dx| {
                        let xx = edges.u.index(x as i64 + dx, w);
                        let yy = edges.v.index(y as i64 + dy, h);
                        used[yy * w + xx]
                    })
                });
                let t = st.texel(x, y);
                let px = if near {
                    [t[0], t[1], t[2]]
                } else {
                    [1.0, 0.0, 1.0]
                };
                buf.put_pixel(
                    x as u32,
                    y as u32,
                    image::Rgb(px.map(|v| (v * 255.0).round() as u8)),
                );
            }
        }
        buf.save(&out).unwrap();
        return;
    }
    println!(
        "{w}x{h}x{ch} edges {edges:?}: empty {:.1}%",
        100.0 * empty as f64 / (w * h) as f64
    );
    // Regions: 8-connected components of empty texels through the edge modes.
    let mut label = vec![u32::MAX; w * h];
    let mut regions: Vec<usize> = Vec::new();
    let nb = |x: usize, y: usize, dx: i64, dy: i64| -> Option<usize> {
        let (xx, yy) = (x as i64 + dx, y as i64 + dy);
        let xi = match edges.u {
            EdgeMode::Repeat => xx.rem_euclid(w as i64),
            _ => {
                if xx < 0 || xx >= w as i64 {
                    return None;
                }
                xx
            }
        };
        let yi = match edges.v {
            EdgeMode::Repeat => yy.rem_euclid(h as i64),
            _ => {
                if yy < 0 || yy >= h as i64 {
                    return None;
                }
                yy
            }
        };
        Some(yi as usize * w + xi as usize)
    };
    for s in 0..w * h {
        if used[s] || label[s] != u32::MAX {
            continue;
        }
        let id = regions.len() as u32;
        let mut stack = vec![s];
        label[s] = id;
        let mut n = 0;
        while let Some(k) = stack.pop() {
            n += 1;
            let (x, y) = (k % w, k / w);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if let Some(j) = nb(x, y, dx, dy) {
                        if !used[j] && label[j] == u32::MAX {
                            label[j] = id;
                            stack.push(j);
                        }
                    }
                }
            }
        }
        regions.push(n);
    }
    let mut order: Vec<usize> = (0..regions.len()).collect();
    order.sort_by_key(|&r| std::cmp::Reverse(regions[r]));
    println!(
        "{} regions; largest: {:?}",
        regions.len(),
        order
            .iter()
            .take(6)
            .map(|&r| regions[r])
            .collect::<Vec<_>>()
    );
    // Seam differences: per empty texel with a used 8-neighbour, min over those of max-channel diff.
    let d = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max)
    };
    let taus = [0.001f32, 0.002, 0.004, 0.008, 0.016, 0.032, 0.064];
    let mut seam_fail = vec![vec![0usize; taus.len()]; regions.len()];
    let mut seam_n = vec![0usize; regions.len()];
    let mut hist = vec![0usize; taus.len() + 1];
    // seam colour sets for (b'): quantised cells per region, at tau 0.016
    for k in 0..w * h {
        if used[k] {
            continue;
        }
        let (x, y) = (k % w, k / w);
        let mut best = f32::INFINITY;
        for dy in -1..=1 {
            for dx in -1..=1 {
                if let Some(j) = nb(x, y, dx, dy) {
                    if used[j] {
                        best = best.min(d(img.texel(x, y), img.texel(j % w, j / w)));
                    }
                }
            }
        }
        if best.is_finite() {
            let r = label[k] as usize;
            if best > 0.004 && std::env::var("SHOW").is_ok() {
                let mut ns = Vec::new();
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        if let Some(j) = nb(x, y, dx, dy) {
                            if used[j] {
                                ns.push((dx, dy, img.texel(j % w, j / w).to_vec(), areas[j]));
                            }
                        }
                    }
                }
                println!(
                    "   fail ({x},{y}) r{r} best {best:.4} empty {:?} used {:?}",
                    img.texel(x, y),
                    ns
                );
            }
            seam_n[r] += 1;
            let mut bucket = taus.len();
            for (i, &t) in taus.iter().enumerate() {
                if best > t {
                    seam_fail[r][i] += 1;
                }
                if best <= t && bucket == taus.len() {
                    bucket = i;
                }
            }
            hist[bucket] += 1;
        }
    }
    println!("seam texels by min diff bucket (<= {taus:?}, more): {hist:?}");
    for &r in order.iter().take(8) {
        println!(
            "  region {r}: {} texels, seam {} , seam fails per tau {:?}",
            regions[r], seam_n[r], seam_fail[r]
        );
    }
    let accepted = |ti: usize| -> (usize, usize) {
        let mut n = 0;
        let mut t = 0;
        for r in 0..regions.len() {
            if seam_fail[r][ti] == 0 {
                n += 1;
                t += regions[r];
            }
        }
        (n, t)
    };
    for (i, t) in taus.iter().enumerate() {
        let (n, tx) = accepted(i);
        println!(
            "  tau {t}: {n} regions accepted by seam test, {:.1}% of empty",
            100.0 * tx as f64 / empty.max(1) as f64
        );
    }
    // Stored encoding and local-range criterion C2.
    let stored = tex.to_stored(img);
    for r in [1i64, 2] {
        let steps = [0.5f32, 1.0, 1.5, 2.0, 3.0, 4.0, 8.0];
        let mut fails = vec![0usize; steps.len()];
        let mut region_fail = vec![vec![0usize; steps.len()]; regions.len()];
        let mut c1 = vec![0usize; steps.len()];
        for k in 0..w * h {
            if used[k] {
                continue;
            }
            let (x, y) = (k % w, k / w);
            let e = stored.texel(x, y);
            let mut lo = vec![f32::INFINITY; ch];
            let mut hi = vec![f32::NEG_INFINITY; ch];
            let mut adj = false;
            let mut best = f32::INFINITY;
            for dy in -r..=r {
                for dx in -r..=r {
                    if let Some(j) = nb(x, y, dx, dy) {
                        if used[j] {
                            let u = stored.texel(j % w, j / w);
                            if dx.abs() <= 1 && dy.abs() <= 1 {
                                adj = true;
                                best = best.min(d(e, u));
                            }
                            for c in 0..ch {
                                lo[c] = lo[c].min(u[c]);
                                hi[c] = hi[c].max(u[c]);
                            }
                        }
                    }
                }
            }
            if !adj {
                continue;
            }
            let out = (0..ch)
                .map(|c| (lo[c] - e[c]).max(e[c] - hi[c]).max(0.0))
                .fold(0.0f32, f32::max)
                * 255.0;
            for (i, &s) in steps.iter().enumerate() {
                if out > s {
                    fails[i] += 1;
                    region_fail[label[k] as usize][i] += 1;
                }
                if best * 255.0 > s {
                    c1[i] += 1;
                }
            }
        }
        println!("  stored: C1 (nearest used 8-nb) fails at steps {steps:?}: {c1:?}");
        println!("  stored: C2 radius {r} (range of used within r) fails: {fails:?}; largest regions {:?}", order.iter().take(4).map(|&q| region_fail[q].clone()).collect::<Vec<_>>());
    }
    // Interior test (b'): every texel within tau of a seam colour (either side) of its region.
    for &tau in &[0.004f32, 0.008, 0.016] {
        use std::collections::HashSet;
        let cell = |t: &[f32]| -> Vec<i32> { t.iter().map(|v| (v / tau).floor() as i32).collect() };
        let mut sets: Vec<HashSet<Vec<i32>>> = vec![HashSet::new(); regions.len()];
        for k in 0..w * h {
            if used[k] {
                continue;
            }
            let (x, y) = (k % w, k / w);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if let Some(j) = nb(x, y, dx, dy) {
                        if used[j] {
                            let r = label[k] as usize;
                            sets[r].insert(cell(img.texel(j % w, j / w)));
                            sets[r].insert(cell(img.texel(x, y)));
                        }
                    }
                }
            }
        }
        let mut bad = vec![0usize; regions.len()];
        for k in 0..w * h {
            if used[k] {
                continue;
            }
            let r = label[k] as usize;
            let c = cell(img.texel(k % w, k / w));
            // any neighbouring cell (within +-1 per channel) in the set
            let mut found = false;
            let n = c.len();
            let combos = 3usize.pow(n as u32);
            for m in 0..combos {
                let mut cc = c.clone();
                let mut mm = m;
                for v in cc.iter_mut() {
                    *v += (mm % 3) as i32 - 1;
                    mm /= 3;
                }
                if sets[r].contains(&cc) {
                    found = true;
                    break;
                }
            }
            if !found {
                bad[r] += 1;
            }
        }
        let ok: usize = (0..regions.len())
            .filter(|&r| bad[r] == 0)
            .map(|r| regions[r])
            .sum();
        println!(
            "  interior tau {tau}: regions with all texels near a seam colour cover {:.1}% of empty; largest regions bad counts {:?}",
            100.0 * ok as f64 / empty.max(1) as f64,
            order.iter().take(6).map(|&r| bad[r]).collect::<Vec<_>>()
        );
    }
}
