//! The corpus's tables: per scene, and over the whole corpus, each method's mean RMSE, its
//! worst row against `box`, and the rows where it loses to `box` (issue 10's targets), with
//! the tuning rows and the held-out rows apart.
//!
//! A row is one scene, method, view and distance. Against `box` it is compared with `box`'s
//! row of the same scene, view and distance. Only rows with at least [`MIN_PIXELS`] compared
//! pixels enter the worst ratio and the counts ("a few dozen pixels decide nothing"); every
//! row enters the means.

use std::collections::HashMap;

use serde::Serialize;

use super::CorpusRow;

/// Rows with fewer compared pixels count in the means only.
pub const MIN_PIXELS: usize = 1024;
/// The target: `rmse <= TARGET_RATIO x box + TARGET_SLACK` in every counted row.
pub const TARGET_RATIO: f64 = 1.02;
pub const TARGET_SLACK: f64 = 1e-4;

/// One method's figures over a set of rows.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MethodLine {
    pub method: String,
    /// Rows in the mean.
    pub rows: usize,
    /// Mean RMSE over the rows (for the corpus: the mean of the scenes' means, each scene alike).
    pub mean_rmse: f64,
    /// `mean_rmse` over `box`'s mean of the same rows (for the corpus: the mean of the scenes'
    /// ratios).
    pub mean_vs_box: Option<f64>,
    /// Compared pixels over the rows, and the RMSE over all of them together (the second
    /// aggregation: a close view's many pixels count for more than a distant view's few).
    pub pixels: usize,
    pub pooled_rmse: f64,
    /// `pooled_rmse` over `box`'s of the same rows.
    pub pooled_vs_box: Option<f64>,
    /// Mean FLIP of the rows (for the corpus: the mean of the scenes' means), and FLIP over all
    /// compared pixels together.
    pub mean_flip: f64,
    pub pooled_flip: f64,
    /// Rows with at least [`MIN_PIXELS`] pixels and a `box` row: those the next fields count.
    pub counted: usize,
    /// The largest `rmse / rmse(box)` over the counted rows.
    pub worst_ratio: Option<f64>,
    /// Which row that is: `scene view xDISTANCE`.
    pub worst_row: Option<String>,
    /// Counted rows with `rmse > TARGET_RATIO x box + TARGET_SLACK`.
    pub above_target: usize,
    /// Counted rows with `rmse > box`.
    pub above_box: usize,
    /// Scenes where this method's mean is the lowest of all (corpus lines only).
    pub best_scenes: Option<usize>,
}

/// One scene's lines, in the order of the methods run.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct SceneSummary {
    pub scene: String,
    pub tuning: Vec<MethodLine>,
    pub held_out: Vec<MethodLine>,
}

/// Every table of the corpus report.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Summary {
    pub scenes: Vec<SceneSummary>,
    /// Over every scene's tuning rows.
    pub corpus_tuning: Vec<MethodLine>,
    /// Over every scene's held-out rows.
    pub corpus_held_out: Vec<MethodLine>,
}

type Key = (String, String, u64);

fn key(r: &CorpusRow) -> Key {
    (
        r.scene.clone(),
        r.row.view.clone(),
        r.row.distance.to_bits(),
    )
}

/// `box`'s RMSE per row.
fn box_rmse(rows: &[CorpusRow]) -> HashMap<Key, f64> {
    rows.iter()
        .filter(|r| r.row.method == "box")
        .map(|r| (key(r), r.row.rmse))
        .collect()
}

/// `rmse / box`, with `0 / 0 = 1`.
pub fn ratio(rmse: f64, box_rmse: f64) -> f64 {
    if box_rmse > 0.0 {
        rmse / box_rmse
    } else if rmse > 0.0 {
        f64::INFINITY
    } else {
        1.0
    }
}

/// Whether a row misses the target against `box`.
pub fn above_target(rmse: f64, box_rmse: f64) -> bool {
    rmse > TARGET_RATIO * box_rmse + TARGET_SLACK
}

/// `method`'s line over `rows` (already the rows of one scene, or of one set: tuning or held
/// out), `boxes` giving `box`'s RMSE per row.
fn line(method: &str, rows: &[&CorpusRow], boxes: &HashMap<Key, f64>) -> MethodLine {
    let mine: Vec<&CorpusRow> = rows
        .iter()
        .copied()
        .filter(|r| r.row.method == method)
        .collect();
    let n = mine.len();
    let mean = |f: &dyn Fn(&CorpusRow) -> Option<f64>| -> Option<f64> {
        let v: Vec<f64> = mine.iter().filter_map(|r| f(r)).collect();
        (!v.is_empty() && v.len() == n).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let mean_rmse = mean(&|r| Some(r.row.rmse)).unwrap_or(0.0);
    let mean_box = mean(&|r| boxes.get(&key(r)).copied());
    let mean_flip = mean(&|r| Some(r.row.flip)).unwrap_or(0.0);
    let pixels: usize = mine.iter().map(|r| r.row.pixels).sum();
    let pool = |f: &dyn Fn(&CorpusRow) -> Option<f64>| -> Option<f64> {
        let mut s = 0.0;
        for r in &mine {
            s += f(r)? * r.row.pixels as f64;
        }
        Some(s / pixels.max(1) as f64)
    };
    let pooled_rmse = pool(&|r| Some(r.row.rmse * r.row.rmse))
        .unwrap_or(0.0)
        .sqrt();
    let pooled_box = pool(&|r| boxes.get(&key(r)).map(|b| b * b)).map(f64::sqrt);
    let pooled_flip = pool(&|r| Some(r.row.flip)).unwrap_or(0.0);
    let mut worst: Option<(f64, String)> = None;
    let (mut counted, mut above_t, mut above_b) = (0, 0, 0);
    for r in &mine {
        let Some(&b) = boxes.get(&key(r)) else {
            continue;
        };
        if r.row.pixels < MIN_PIXELS {
            continue;
        }
        counted += 1;
        let q = ratio(r.row.rmse, b);
        if worst.as_ref().is_none_or(|w| q > w.0) {
            worst = Some((q, format!("{} {} x{}", r.scene, r.row.view, r.row.distance)));
        }
        above_t += usize::from(above_target(r.row.rmse, b));
        above_b += usize::from(r.row.rmse > b);
    }
    MethodLine {
        method: method.to_string(),
        rows: n,
        mean_rmse,
        mean_vs_box: mean_box.map(|b| ratio(mean_rmse, b)),
        pixels,
        pooled_rmse,
        pooled_vs_box: pooled_box.map(|b| ratio(pooled_rmse, b)),
        mean_flip,
        pooled_flip,
        counted,
        worst_ratio: worst.as_ref().map(|w| w.0),
        worst_row: worst.map(|w| w.1),
        above_target: above_t,
        above_box: above_b,
        best_scenes: None,
    }
}

/// The lines of `methods` over one set of rows.
fn lines(methods: &[String], rows: &[&CorpusRow], boxes: &HashMap<Key, f64>) -> Vec<MethodLine> {
    methods.iter().map(|m| line(m, rows, boxes)).collect()
}

/// The corpus line of each method from the scenes' lines of one set (`pick`: tuning or held
/// out): means over the scenes that have rows, the worst over all, counts summed.
fn corpus_lines(
    methods: &[String],
    scenes: &[SceneSummary],
    pick: fn(&SceneSummary) -> &[MethodLine],
) -> Vec<MethodLine> {
    methods
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let per: Vec<&MethodLine> = scenes
                .iter()
                .map(|s| &pick(s)[k])
                .filter(|l| l.rows > 0)
                .collect();
            let n = per.len().max(1) as f64;
            let ratios: Vec<f64> = per.iter().filter_map(|l| l.mean_vs_box).collect();
            let worst = per
                .iter()
                .filter_map(|l| l.worst_ratio.map(|w| (w, l.worst_row.clone())))
                .fold(None, |acc: Option<(f64, Option<String>)>, x| match acc {
                    Some(a) if a.0 >= x.0 => Some(a),
                    _ => Some(x),
                });
            let best = scenes
                .iter()
                .filter(|s| {
                    let ls = pick(s);
                    ls[k].rows > 0
                        && ls
                            .iter()
                            .filter(|l| l.rows > 0)
                            .all(|l| ls[k].mean_rmse <= l.mean_rmse)
                })
                .count();
            let pixels: usize = per.iter().map(|l| l.pixels).sum();
            let pooled = |f: &dyn Fn(&MethodLine) -> f64| {
                per.iter().map(|l| f(l) * l.pixels as f64).sum::<f64>() / pixels.max(1) as f64
            };
            let pooled_rmse = pooled(&|l| l.pooled_rmse * l.pooled_rmse).sqrt();
            // box's pooled RMSE over the same rows, from each scene's ratio.
            let pooled_box = per
                .iter()
                .map(|l| {
                    l.pooled_vs_box
                        .map(|q| (l.pooled_rmse / q.max(1e-300)).powi(2))
                })
                .zip(&per)
                .try_fold(0.0, |acc, (b, l)| b.map(|b| acc + b * l.pixels as f64))
                .map(|s| (s / pixels.max(1) as f64).sqrt());
            MethodLine {
                method: m.clone(),
                rows: per.iter().map(|l| l.rows).sum(),
                mean_rmse: per.iter().map(|l| l.mean_rmse).sum::<f64>() / n,
                mean_vs_box: (!ratios.is_empty() && ratios.len() == per.len())
                    .then(|| ratios.iter().sum::<f64>() / ratios.len() as f64),
                pixels,
                pooled_rmse,
                pooled_vs_box: pooled_box.map(|b| ratio(pooled_rmse, b)),
                mean_flip: per.iter().map(|l| l.mean_flip).sum::<f64>() / n,
                pooled_flip: pooled(&|l| l.pooled_flip),
                counted: per.iter().map(|l| l.counted).sum(),
                worst_ratio: worst.as_ref().map(|w| w.0),
                worst_row: worst.and_then(|w| w.1),
                above_target: per.iter().map(|l| l.above_target).sum(),
                above_box: per.iter().map(|l| l.above_box).sum(),
                best_scenes: Some(best),
            }
        })
        .collect()
}

/// Every table from the rows (`methods`: the methods run, `box` among them, in their order).
pub fn summarize(rows: &[CorpusRow], methods: &[String]) -> Summary {
    let boxes = box_rmse(rows);
    let mut names: Vec<&str> = Vec::new();
    for r in rows {
        if !names.contains(&r.scene.as_str()) {
            names.push(&r.scene);
        }
    }
    let scenes: Vec<SceneSummary> = names
        .iter()
        .map(|&s| {
            let tuning: Vec<&CorpusRow> = rows
                .iter()
                .filter(|r| r.scene == s && !r.held_out)
                .collect();
            let held: Vec<&CorpusRow> =
                rows.iter().filter(|r| r.scene == s && r.held_out).collect();
            SceneSummary {
                scene: s.to_string(),
                tuning: lines(methods, &tuning, &boxes),
                held_out: lines(methods, &held, &boxes),
            }
        })
        .collect();
    Summary {
        corpus_tuning: corpus_lines(methods, &scenes, |s| &s.tuning),
        corpus_held_out: corpus_lines(methods, &scenes, |s| &s.held_out),
        scenes,
    }
}
