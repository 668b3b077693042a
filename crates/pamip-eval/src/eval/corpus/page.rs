//! `corpus.md` and `index.html`: the corpus report's tables, one model rendered twice.

use std::fmt::Write as _;

use super::summary::{MethodLine, MIN_PIXELS, TARGET_RATIO, TARGET_SLACK};
use super::CorpusReport;
use crate::eval::html::escape;

/// One table: a title, an optional link (a scene's own page), a header and rows of cells.
struct Table {
    title: String,
    link: Option<String>,
    head: Vec<String>,
    rows: Vec<Vec<String>>,
}

fn num(x: Option<f64>, digits: usize) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.digits$}"),
        Some(_) => "inf".into(),
        None => "-".into(),
    }
}

fn target_head() -> String {
    format!("rows > {TARGET_RATIO} box + {TARGET_SLACK}")
}

fn corpus_table(title: &str, lines: &[MethodLine]) -> Table {
    Table {
        title: title.into(),
        link: None,
        head: [
            "method",
            "mean RMSE",
            "mean / box",
            "pooled RMSE",
            "pooled / box",
            "mean FLIP",
            "pooled FLIP",
            "worst row / box",
            "worst row",
            &target_head(),
            "rows > box",
            "rows counted",
            "scenes best",
        ]
        .map(String::from)
        .to_vec(),
        rows: lines
            .iter()
            .map(|l| {
                vec![
                    l.method.clone(),
                    num(Some(l.mean_rmse), 5),
                    num(l.mean_vs_box, 3),
                    num(Some(l.pooled_rmse), 5),
                    num(l.pooled_vs_box, 3),
                    num(Some(l.mean_flip), 4),
                    num(Some(l.pooled_flip), 4),
                    num(l.worst_ratio, 3),
                    // box against itself has no worst row.
                    l.worst_row
                        .clone()
                        .filter(|_| l.method != "box")
                        .unwrap_or_else(|| "-".into()),
                    l.above_target.to_string(),
                    l.above_box.to_string(),
                    l.counted.to_string(),
                    l.best_scenes.map(|b| b.to_string()).unwrap_or_default(),
                ]
            })
            .collect(),
    }
}

fn cells(l: &MethodLine) -> [String; 7] {
    [
        num((l.rows > 0).then_some(l.mean_rmse), 5),
        num(l.mean_vs_box, 3),
        num(l.pooled_vs_box, 3),
        num((l.rows > 0).then_some(l.mean_flip), 4),
        num(l.worst_ratio, 3),
        l.above_target.to_string(),
        l.above_box.to_string(),
    ]
}

fn tables(r: &CorpusReport) -> Vec<Table> {
    let s = &r.summary;
    let mut out = vec![
        corpus_table("Corpus: tuning rows", &s.corpus_tuning),
        corpus_table("Corpus: held-out rows", &s.corpus_held_out),
    ];
    // Overview: each scene's mean against box, tuning rows.
    let methods: Vec<String> = s.corpus_tuning.iter().map(|l| l.method.clone()).collect();
    let mut head = vec!["scene".to_string(), "box mean RMSE".to_string()];
    head.extend(methods.iter().filter(|m| *m != "box").cloned());
    out.push(Table {
        title: "Mean RMSE / box, per scene (tuning rows)".into(),
        link: None,
        head,
        rows: s
            .scenes
            .iter()
            .map(|sc| {
                let mut row = vec![sc.scene.clone()];
                let b = sc.tuning.iter().find(|l| l.method == "box");
                row.push(num(b.map(|l| l.mean_rmse), 5));
                row.extend(
                    sc.tuning
                        .iter()
                        .filter(|l| l.method != "box")
                        .map(|l| num(l.mean_vs_box, 3)),
                );
                row
            })
            .collect(),
    });
    // Each scene's mean FLIP, tuning rows (the lowest is the best).
    let mut head = vec!["scene".to_string()];
    head.extend(methods.iter().cloned());
    out.push(Table {
        title: "Mean FLIP, per scene (tuning rows)".into(),
        link: None,
        head: head.clone(),
        rows: s
            .scenes
            .iter()
            .map(|sc| {
                let mut row = vec![sc.scene.clone()];
                row.extend(sc.tuning.iter().map(|l| num(Some(l.mean_flip), 4)));
                row
            })
            .collect(),
    });
    // Overshoot: per scene and method, over its levels: the largest excess (8-bit steps) and
    // the largest share of a level's surface texels beyond their range by more than 4 steps.
    out.push(Table {
        title: format!(
            "Overshoot beyond the local range of level 0 (largest excess, 8-bit steps / worst \
             level's % of surface texels > 4 steps; target: <= {} and <= {}%)",
            crate::eval::overshoot::TARGET_MAX_STEPS,
            100.0 * crate::eval::overshoot::TARGET_FRACTION_ABOVE_4
        ),
        link: None,
        head,
        rows: r
            .overshoot
            .iter()
            .map(|so| {
                let mut row = vec![so.scene.clone()];
                row.extend(methods.iter().map(|m| {
                    so.methods
                        .iter()
                        .find(|o| &o.method == m)
                        .map(|o| {
                            format!(
                                "{} / {:.2}%{}",
                                o.max_steps(),
                                100.0 * o.worst_fraction(0),
                                if o.meets_target() { "" } else { " *" }
                            )
                        })
                        .unwrap_or_else(|| "-".into())
                }));
                row
            })
            .collect(),
    });
    let t = target_head();
    for sc in &s.scenes {
        out.push(Table {
            title: sc.scene.clone(),
            link: Some(format!("scenes/{}/index.html", sc.scene)),
            // The same columns for the tuning scenes and the held-out ones.
            head: {
                let mut head = vec!["method".to_string()];
                for part in ["", "held out: "] {
                    head.push(format!("{part}mean RMSE"));
                    let rest = ["/ box", "pooled / box", "FLIP", "worst / box", &t, "> box"];
                    head.extend(rest.map(String::from));
                }
                head
            },
            rows: sc
                .tuning
                .iter()
                .zip(&sc.held_out)
                .map(|(a, b)| {
                    let mut row = vec![a.method.clone()];
                    row.extend(cells(a));
                    row.extend(cells(b));
                    row
                })
                .collect(),
        });
    }
    out
}

fn setting(r: &CorpusReport, key: &str) -> String {
    match r.settings.get(key) {
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
        None => String::new(),
    }
}

/// The lines above the tables: what was run, what was held out, what is missing.
fn preamble(r: &CorpusReport) -> Vec<String> {
    let st = &r.settings;
    let n = st["scenes"].as_array().map_or(0, |a| a.len());
    let list = |v: &serde_json::Value| -> String {
        v.as_array()
            .map(|a| {
                a.iter()
                    .map(|x| match x {
                        serde_json::Value::String(s) => s.clone(),
                        // Distances are whole numbers: 1, 2, 4, not 1.0, 2.0, 4.0.
                        x => match x.as_f64() {
                            Some(f) if f.fract() == 0.0 => format!("{f}"),
                            _ => x.to_string(),
                        },
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default()
    };
    let mut p = vec![
        format!(
            "{n} scenes, {} settings: {} px renders, S = {}, distances {} (x the fit \
             distance), generated textures {} px square, tolerance {}. Methods: {}.",
            if st["frozen"] == true {
                "the frozen corpus's"
            } else {
                "NOT the frozen corpus's"
            },
            list(&st["size"]).replace(", ", "x"),
            setting(r, "samples"),
            list(&st["distances"]),
            setting(r, "generated_size"),
            setting(r, "tolerance"),
            list(&st["methods"]),
        ),
        format!(
            "Means over every row; worst row and counts over rows with at least {MIN_PIXELS} \
             pixels (target: {}). Corpus lines: means of the scenes' means; scenes best: \
             scenes where the method's mean is the lowest.",
            setting(r, "target")
        ),
        format!("Held out of tuning: {}.", setting(r, "held_out")),
    ];
    for s in &r.skipped {
        p.push(format!(
            "SKIPPED {}: {} not found.",
            s.scene,
            s.missing.display()
        ));
    }
    p
}

/// `corpus.md`.
pub fn markdown(r: &CorpusReport) -> String {
    let mut o = String::from("# pamip content corpus\n\n");
    for p in preamble(r) {
        let _ = writeln!(o, "{p}\n");
    }
    for t in tables(r) {
        match &t.link {
            Some(l) => {
                let _ = writeln!(o, "## [{}]({l})\n", t.title);
            }
            None => {
                let _ = writeln!(o, "## {}\n", t.title);
            }
        }
        let _ = writeln!(o, "| {} |", t.head.join(" | "));
        let _ = writeln!(o, "|{}", " --- |".repeat(t.head.len()));
        for row in &t.rows {
            let _ = writeln!(o, "| {} |", row.join(" | "));
        }
        o.push('\n');
    }
    o
}

/// `index.html`: the same tables, each scene's title linking to its own report page.
pub fn html(r: &CorpusReport) -> String {
    let mut o = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>pamip content corpus</title><style>\
         body{font-family:sans-serif;margin:2em;max-width:90em}\
         table{border-collapse:collapse;margin-bottom:1.5em}\
         td,th{border:1px solid #bbb;padding:2px 8px;text-align:right}\
         td:first-child,th:first-child{text-align:left}\
         </style></head><body>\n<h1>pamip content corpus</h1>\n",
    );
    for p in preamble(r) {
        let _ = writeln!(o, "<p>{}</p>", escape(&p));
    }
    for t in tables(r) {
        match &t.link {
            Some(l) => {
                let _ = writeln!(
                    o,
                    "<h2><a href=\"{}\">{}</a></h2>",
                    escape(l),
                    escape(&t.title)
                );
            }
            None => {
                let _ = writeln!(o, "<h2>{}</h2>", escape(&t.title));
            }
        }
        o.push_str("<table><tr>");
        for h in &t.head {
            let _ = write!(o, "<th>{}</th>", escape(h));
        }
        o.push_str("</tr>\n");
        for row in &t.rows {
            o.push_str("<tr>");
            for c in row {
                let _ = write!(o, "<td>{}</td>", escape(c));
            }
            o.push_str("</tr>\n");
        }
        o.push_str("</table>\n");
    }
    o.push_str("</body></html>\n");
    o
}
