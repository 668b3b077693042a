//! SVG plots of the error against distance, one line per method: one plot per view and one of
//! the mean over views (plotters, SVG backend).

use plotters::prelude::*;

use super::Report;
use crate::error::{Error, Result};
use crate::render::View;

/// One written plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// `None` for the mean over views.
    pub view: Option<String>,
    pub title: String,
    /// Relative to the output directory.
    pub file: String,
}

/// Line colours, by method position in the report.
const COLORS: [RGBColor; 10] = [
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(127, 127, 127),
];

/// The colour of the `i`-th method (shared with the HTML tables).
pub fn method_color(i: usize) -> (u8, u8, u8) {
    let c = COLORS[i % COLORS.len()];
    (c.0, c.1, c.2)
}

fn plot_err(e: impl std::fmt::Display) -> Error {
    Error::encode("SVG plot", e.to_string())
}

/// One series per method: `(log2 distance, rmse)` points.
type Series = Vec<(String, Vec<(f64, f64)>)>;

fn draw(title: &str, series: &Series, max_log2: f64) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 440)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let ymax = series
            .iter()
            .flat_map(|s| s.1.iter().map(|p| p.1))
            .fold(0.0f64, f64::max)
            .max(1e-6)
            * 1.08;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(64)
            .build_cartesian_2d(-0.1f64..max_log2 + 0.1, 0f64..ymax)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("distance (times the fit distance; screen size halves per step)")
            .y_desc("RMSE (display values)")
            .x_labels((max_log2 as usize + 1).min(16))
            .x_label_formatter(&|x| format!("{}", 2f64.powf(x.round())))
            .y_label_formatter(&|y| format!("{y:.3}"))
            .draw()
            .map_err(plot_err)?;
        for (i, (name, pts)) in series.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            chart
                .draw_series(LineSeries::new(pts.iter().cloned(), c.stroke_width(2)))
                .map_err(plot_err)?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(plot_err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The plot of `view` (`None`: the mean over views), relative to the output directory:
/// `plots/rmse_mean.svg` or `plots/rmse_<view>.svg`.
pub fn file_name(view: Option<&str>) -> String {
    match view {
        None => "plots/rmse_mean.svg".to_string(),
        Some(v) => format!("plots/rmse_{v}.svg"),
    }
}

/// The plots of a report, each with its SVG text: the mean over views, then one per view
/// (files [`file_name`]).
pub fn plots(report: &Report, views: &[View], factors: &[f64]) -> Result<Vec<(Plot, String)>> {
    let methods = report.setting_methods();
    let max_log2 = (factors.len().max(1) - 1) as f64;
    let mut plots = Vec::new();
    let mut add = |view: Option<&str>, series: Series| -> Result<()> {
        let title = match view {
            None => "RMSE against distance, mean over views".to_string(),
            Some(v) => format!("RMSE against distance, view {v}"),
        };
        let svg = draw(&title, &series, max_log2)?;
        let plot = Plot {
            view: view.map(String::from),
            title,
            file: file_name(view),
        };
        plots.push((plot, svg));
        Ok(())
    };
    let mean: Series = methods
        .iter()
        .map(|m| {
            let pts = factors
                .iter()
                .filter_map(|&d| {
                    let v: Vec<f64> = report
                        .results
                        .iter()
                        .filter(|r| &r.method == m && r.distance == d)
                        .map(|r| r.rmse)
                        .collect();
                    (!v.is_empty()).then(|| (d.log2(), v.iter().sum::<f64>() / v.len() as f64))
                })
                .collect();
            (m.clone(), pts)
        })
        .collect();
    add(None, mean)?;
    for v in views {
        let series: Series = methods
            .iter()
            .map(|m| {
                let pts = report
                    .results
                    .iter()
                    .filter(|r| &r.method == m && r.view == v.name)
                    .map(|r| (r.distance.log2(), r.rmse))
                    .collect();
                (m.clone(), pts)
            })
            .collect();
        add(Some(&v.name), series)?;
    }
    Ok(plots)
}
