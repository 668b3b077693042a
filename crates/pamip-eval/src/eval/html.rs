//! `index.html`: one self-contained page (inline style, no script, relative links only) that
//! shows the summary, the plots and the side-by-side renders with their numbers.

use std::fmt::Write as _;

use super::images::Strip;
use super::plot::{method_color, Plot};
use super::{Report, Row};

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            _ => o.push(c),
        }
    }
    o
}

fn setting(report: &Report, key: &str) -> String {
    match report.settings.get(key) {
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
        None => String::new(),
    }
}

fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.digits$}"),
        _ => "–".into(),
    }
}

const STYLE: &str = "body{font-family:sans-serif;margin:24px;color:#222;max-width:1800px}\
table{border-collapse:collapse;margin:8px 0 16px}td,th{border:1px solid #ccc;padding:3px 8px;\
text-align:right}th{background:#f2f2f2}td.l,th.l{text-align:left}.best{font-weight:bold;\
background:#e6f4e6}.worse{background:#fbe3e3}.sw{display:inline-block;width:12px;height:12px;\
margin-right:6px;vertical-align:middle}.strip{overflow-x:auto;margin:4px 0 18px}\
.caps{display:flex}.caps div{font-size:12px;text-align:center;overflow:hidden;\
white-space:nowrap}img{display:block}.note{color:#555;font-size:13px}";

/// The page `index.html` (relative links to the plots and strips).
pub fn index(report: &Report, plots: &[Plot], strips: &[Strip]) -> String {
    let methods: Vec<String> = report.summary.iter().map(|s| s.method.clone()).collect();
    // Colour of each method: its position in the settings' list (as in the plots).
    let order = report.setting_methods();
    let swatch = |m: &str| {
        let i = order.iter().position(|o| o == m).unwrap_or(0);
        let (r, g, b) = method_color(i);
        format!("<span class=\"sw\" style=\"background:rgb({r},{g},{b})\"></span>")
    };
    let mut h = String::new();
    let title = format!(
        "pamip evaluation: {} ({})",
        setting(report, "mesh"),
        setting(report, "scene")
    );
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <link rel=\"icon\" href=\"data:,\"><title>{}</title><style>{STYLE}</style></head><body>\n\
         <h1>{}</h1>\n",
        escape(&title),
        escape(&title)
    );
    // Settings.
    h.push_str("<table>");
    for (k, label) in [
        ("texture", "texture"),
        ("texture_size", "texture size"),
        ("triangles", "triangles"),
        ("color", "filtering"),
        ("edges", "edge modes"),
        ("size", "render size"),
        ("samples", "truth samples per pixel axis (S)"),
        ("renderer", "test renderer"),
        ("stored_as", "chains stored as"),
        ("fov_y_deg", "vertical field of view (deg)"),
        ("distances", "distances (x fit distance)"),
        ("metric", "metric"),
        ("truth", "truth"),
    ] {
        let _ = write!(
            h,
            "<tr><th class=\"l\">{}</th><td class=\"l\">{}</td></tr>",
            escape(label),
            escape(&setting(report, k))
        );
    }
    let secs = report
        .timings
        .iter()
        .map(|(k, v)| format!("{k} {:.2} s", v.as_f64().unwrap_or(0.0)))
        .collect::<Vec<_>>()
        .join(", ");
    let _ = write!(
        h,
        "<tr><th class=\"l\">timings</th><td class=\"l\">{}</td></tr></table>\n\
         <p class=\"note\">Every number is in <a href=\"report.json\">report.json</a>.</p>\n",
        escape(&secs)
    );

    // Summary.
    h.push_str(
        "<h2>Summary (means over every view and distance)</h2>\n<table><tr><th>rank</th>\
         <th class=\"l\">method</th><th>RMSE</th><th>PSNR (dB)</th><th>RMSE linear</th>\
         <th>RMSE pooled over pixels</th>\
         <th>rows worse than box</th><th>max RMSE / box</th><th>rows best</th>\
         <th>build (s)</th></tr>\n",
    );
    for s in &report.summary {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td class=\"l\">{}{}</td><td>{:.5}</td><td>{:.2}</td><td>{:.5}</td>\
             <td>{:.5}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.3}</td></tr>",
            s.rank,
            swatch(&s.method),
            escape(&s.method),
            s.rmse,
            s.psnr,
            s.rmse_linear,
            s.rmse_pooled,
            fmt_opt(s.worse_than_box.map(|n| n as f64), 0),
            fmt_opt(s.max_ratio_to_box, 3),
            s.best,
            s.build_seconds
        );
    }
    h.push_str("</table>\n");
    for p in plots.iter().filter(|p| p.view.is_none()) {
        let _ = writeln!(
            h,
            "<img src=\"{}\" alt=\"{}\" width=\"760\" height=\"440\">",
            escape(&p.file),
            escape(&p.title)
        );
    }

    // Views.
    fn view_name(v: &serde_json::Value) -> Option<&str> {
        v.get("name")?.as_str()
    }
    let views: Vec<String> = report
        .setting_list("views")
        .iter()
        .filter_map(|v| view_name(v).map(String::from))
        .collect();
    for v in &views {
        let aniso = report
            .setting_list("views")
            .iter()
            .find(|x| view_name(x) == Some(v))
            .and_then(|x| x.get("aniso"))
            .map(|a| a.to_string())
            .unwrap_or_default();
        let _ = writeln!(
            h,
            "<h2 id=\"view-{0}\">View {0} (max anisotropy {1})</h2>",
            escape(v),
            escape(&aniso)
        );
        for p in plots.iter().filter(|p| p.view.as_deref() == Some(v)) {
            let _ = writeln!(
                h,
                "<img src=\"{}\" alt=\"{}\" width=\"760\" height=\"440\">",
                escape(&p.file),
                escape(&p.title)
            );
        }
        let rows: Vec<&Row> = report.results.iter().filter(|r| &r.view == v).collect();
        let mut dists: Vec<f64> = rows.iter().map(|r| r.distance).collect();
        dists.sort_by(f64::total_cmp);
        dists.dedup();
        h.push_str("<table><tr><th>distance</th><th>mean LOD</th><th>pixels</th>");
        for m in &methods {
            let _ = write!(h, "<th class=\"l\">{}{} RMSE</th>", swatch(m), escape(m));
        }
        h.push_str("</tr>\n");
        for &d in &dists {
            let at: Vec<&&Row> = rows.iter().filter(|r| r.distance == d).collect();
            let first = at.first();
            let best = at.iter().map(|r| r.rmse).fold(f64::INFINITY, f64::min);
            let boxr = at.iter().find(|r| r.method == "box").map(|r| r.rmse);
            let _ = write!(
                h,
                "<tr><td>{d}</td><td>{:.2}</td><td>{}</td>",
                first.map(|r| r.mean_lod).unwrap_or(f64::NAN),
                first.map(|r| r.pixels).unwrap_or(0)
            );
            for m in &methods {
                match at.iter().find(|r| &r.method == m) {
                    Some(r) => {
                        let class = if r.rmse == best {
                            " class=\"best\""
                        } else if boxr.is_some_and(|b| r.rmse > b) {
                            " class=\"worse\""
                        } else {
                            ""
                        };
                        let _ = write!(h, "<td{class}>{:.5}</td>", r.rmse);
                    }
                    None => h.push_str("<td>–</td>"),
                }
            }
            h.push_str("</tr>\n");
        }
        h.push_str(
            "</table>\n<p class=\"note\">Bold: lowest RMSE of the row; red: above box.</p>\n",
        );
        for s in strips.iter().filter(|s| &s.view == v) {
            let _ = writeln!(
                h,
                "<h3>{} at distance {} (tiles enlarged {}x; heat maps: 0 to {} RMSE, \
                 colour bar under the truth)</h3><div class=\"strip\"><div class=\"caps\">",
                escape(v),
                s.distance,
                s.scale,
                s.heat_scale
            );
            for (i, c) in s.columns.iter().enumerate() {
                let num = report
                    .results
                    .iter()
                    .find(|r| &r.view == v && r.distance == s.distance && &r.method == c)
                    .map(|r| format!(" {:.4}", r.rmse))
                    .unwrap_or_default();
                let width = s.tile_width
                    + if i + 1 < s.columns.len() {
                        super::images::GAP
                    } else {
                        0
                    };
                let _ = write!(
                    h,
                    "<div style=\"width:{width}px;min-width:{width}px\">{}{}</div>",
                    escape(c),
                    escape(&num)
                );
            }
            let iw = s.columns.len() * s.tile_width + (s.columns.len() - 1) * super::images::GAP;
            let ih = 2 * s.tile_height + super::images::GAP;
            let _ = writeln!(
                h,
                "</div><img src=\"{}\" alt=\"renders and error heat maps of {} at distance {}\" \
                 width=\"{iw}\" height=\"{ih}\"></div>",
                escape(&s.file),
                escape(v),
                s.distance
            );
        }
    }
    h.push_str("</body></html>\n");
    h
}
