//! A figure of sweep results: a metric (mean over the joints, log scale) against one
//! axis (log when its values are log-spaced, or asked), one line per results file and
//! value of the other axes, as SVG and PNG; points that did not complete are left out
//! of their line and listed. Drawn from stored results files (a daemon's
//! download, `ckcm-sweep`'s output, a reduce).

use std::path::{Path, PathBuf};

use ckcm_sweep::results::ResultsReader;
use ckcm_sweep::{Outcome, Value};
use plotters::coord::CoordTranslate;
use plotters::prelude::*;

use super::panels::{draw_legend, legend_mark};
use super::{FigureError, FigureFile, register_font};

/// One line: its label and (axis value, metric) points; the rows left out.
pub struct SweepLine {
    /// The file's stem.
    pub label: String,
    /// The points.
    pub points: Vec<(f64, f64)>,
    /// Rows that did not complete: (index, outcome word).
    pub left_out: Vec<(u64, &'static str)>,
}

/// The metrics a sweep figure can show, with their axis text and scale.
pub fn metric_axis(metric: &str) -> Option<(&'static str, f64)> {
    Some(match metric {
        "aate_mm" => ("mean AATE (µm)", 1e3),
        "aase_mm" => ("mean AASE (µm)", 1e3),
        "aace_mm" => ("mean AACE (µm)", 1e3),
        "aaee_n" => ("mean AAEE (N)", 1.0),
        "rms_e_mm" => ("mean RMS e (µm)", 1e3),
        "max_abs_e_mm" => ("mean max |e| (µm)", 1e3),
        "chattering_n" => ("mean |Δτ| (N)", 1.0),
        _ => return None,
    })
}

/// Reads the lines of `path`: rows `rows` (indices), x the value of axis `x`, one line
/// per combination of the other axes' values (a two-axis sweep: a line per value of its
/// second axis), in the order the rows first show them, each line's points in x order.
pub fn read_lines(
    path: &Path,
    x: &str,
    metric: &str,
    rows: std::ops::Range<u64>,
) -> Result<Vec<SweepLine>, String> {
    let (header, mut reader) = ResultsReader::open(path).map_err(|e| e.to_string())?;
    let axis = header.axes.iter().position(|a| a == x).ok_or_else(|| {
        format!(
            "{}: no axis `{x}` (it has {})",
            path.display(),
            header.axes.join(", ")
        )
    })?;
    let (_, scale) = metric_axis(metric).ok_or_else(|| format!("--metric: not one of aate_mm, aase_mm, aace_mm, aaee_n, rms_e_mm, max_abs_e_mm, chattering_n: `{metric}`"))?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    // The other axes' values of a row, as `target = value` joined: its line.
    let key = |values: &[Value]| {
        header
            .axes
            .iter()
            .zip(values)
            .enumerate()
            .filter(|(i, _)| *i != axis)
            .map(|(_, (target, v))| format!("{target} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut lines: Vec<(String, SweepLine)> = Vec::new();
    while let Some(row) = reader.next_row().map_err(|e| e.to_string())? {
        if !rows.contains(&row.index) {
            continue;
        }
        let Value::Number(xv) = row.values[axis] else {
            return Err(format!(
                "{}: axis `{x}` has a word at row {}; it needs numbers",
                path.display(),
                row.index
            ));
        };
        let k = key(&row.values);
        let at = match lines.iter().position(|(known, _)| *known == k) {
            Some(at) => at,
            None => {
                let label = if k.is_empty() {
                    stem.clone()
                } else {
                    format!("{stem}: {k}")
                };
                lines.push((
                    k,
                    SweepLine {
                        label,
                        points: Vec::new(),
                        left_out: Vec::new(),
                    },
                ));
                lines.len() - 1
            }
        };
        let line = &mut lines[at].1;
        match (&row.outcome, &row.metrics) {
            (Outcome::Completed, Some(m)) => {
                let v = match metric {
                    "aate_mm" => &m.aate_mm,
                    "aase_mm" => &m.aase_mm,
                    "aace_mm" => &m.aace_mm,
                    "aaee_n" => m
                        .aaee_n
                        .as_ref()
                        .ok_or_else(|| format!("{}: the law has no AAEE", path.display()))?,
                    "rms_e_mm" => &m.rms_e_mm,
                    "max_abs_e_mm" => &m.max_abs_e_mm,
                    _ => &m.chattering_n,
                };
                line.points
                    .push((xv, v.iter().sum::<f64>() / v.len().max(1) as f64 * scale));
            }
            (o, _) => line.left_out.push((row.index, o.word())),
        }
    }
    Ok(lines
        .into_iter()
        .map(|(_, mut line)| {
            line.points.sort_by(|a, b| a.0.total_cmp(&b.0));
            line
        })
        .collect())
}

/// Whether x values are log-spaced: at least three distinct, all positive, with one
/// ratio between neighbours (within 1e-6) other than 1, and not evenly spaced.
pub fn log_spaced(xs: impl IntoIterator<Item = f64>) -> bool {
    let mut xs: Vec<f64> = xs.into_iter().collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    if xs.len() < 3 || xs[0] <= 0.0 {
        return false;
    }
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs());
    let ratio = xs[1] / xs[0];
    let step = xs[1] - xs[0];
    let geometric = xs.windows(2).all(|w| same(w[1] / w[0], ratio));
    let even = xs.windows(2).all(|w| same(w[1] - w[0], step));
    geometric && !even
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// Draws every line's points and its legend entry (on either x scale).
fn draw_lines<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'a, DB, CT>,
    lines: &[SweepLine],
) -> Result<(), String> {
    for (i, line) in lines.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        let pts: Vec<(f64, f64)> = line.points.iter().copied().filter(|p| p.1 > 0.0).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(pts.into_iter().map(|p| Circle::new(p, 4, c.filled())))
            .map_err(|e| e.to_string())?
            .label(line.label.as_str())
            .legend(move |(x, y)| legend_mark(x, y, c));
    }
    draw_legend(chart)
}

/// What a sweep figure shows: title, axis texts, and whether x is in log.
pub struct Axes<'a> {
    /// The figure's title.
    pub title: &'a str,
    /// x's text (the axis's target).
    pub x: &'a str,
    /// y's text (the metric and its unit).
    pub y: &'a str,
    /// x on a log scale.
    pub log_x: bool,
}

fn draw<DB: DrawingBackend>(
    area: DrawingArea<DB, plotters::coord::Shift>,
    axes: &Axes,
    lines: &[SweepLine],
) -> Result<(), String> {
    area.fill(&WHITE).map_err(|e| e.to_string())?;
    let all = || lines.iter().flat_map(|l| l.points.iter());
    let (x0, x1) = all()
        .filter(|p| !axes.log_x || p.0 > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let (y0, y1) = all()
        .filter(|p| p.1 > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    if !(x0.is_finite() && y0.is_finite()) {
        return Err("no completed point to draw".into());
    }
    let mut builder = ChartBuilder::on(&area);
    builder
        .caption(axes.title, ("sans-serif", 26))
        .margin(16)
        .x_label_area_size(55)
        .y_label_area_size(95);
    let y_range = (y0 / 1.5..y1 * 1.5).log_scale();
    if axes.log_x {
        let mut chart = builder
            .build_cartesian_2d((x0 / 1.2..x1 * 1.2).log_scale(), y_range)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(format!("{} (log)", axes.x))
            .y_desc(axes.y)
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .x_label_formatter(&|v| format!("{v:.3e}"))
            .y_label_formatter(&|v| format!("{v:.3e}"))
            .draw()
            .map_err(|e| e.to_string())?;
        draw_lines(&mut chart, lines)
    } else {
        let pad = if x1 > x0 { 0.03 * (x1 - x0) } else { 0.5 };
        let mut chart = builder
            .build_cartesian_2d(x0 - pad..x1 + pad, y_range)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(axes.x)
            .y_desc(axes.y)
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .x_label_formatter(&|v| super::panels::tick(*v, 3))
            .y_label_formatter(&|v| format!("{v:.3e}"))
            .draw()
            .map_err(|e| e.to_string())?;
        draw_lines(&mut chart, lines)
    }
}

/// Writes `stem.svg` and `stem.png` of `lines` into `dir`.
pub fn write(
    dir: &Path,
    stem: &str,
    axes: &Axes,
    lines: &[SweepLine],
) -> Result<Vec<FigureFile>, FigureError> {
    std::fs::create_dir_all(dir).map_err(|source| FigureError::Directory {
        path: dir.to_owned(),
        source,
    })?;
    register_font();
    let size = (1200, 800);
    let mut files = Vec::new();
    for format in ["svg", "png"] {
        let path: PathBuf = dir.join(format!("{stem}.{format}"));
        let drawn = if format == "svg" {
            draw(
                SVGBackend::new(&path, size).into_drawing_area(),
                axes,
                lines,
            )
        } else {
            draw(
                BitMapBackend::new(&path, size).into_drawing_area(),
                axes,
                lines,
            )
        };
        drawn.map_err(|message| FigureError::Draw {
            path: path.clone(),
            message,
        })?;
        files.push(FigureFile {
            path,
            format,
            width: size.0,
            height: size.1,
        });
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::log_spaced;

    #[test]
    fn log_spacing_is_told_from_even_spacing() {
        assert!(log_spaced([1e3, 1e4, 1e5, 1e6]));
        assert!(log_spaced([0.5, 2.0, 1.0, 4.0]), "in any order");
        assert!(!log_spaced([1.0, 2.0, 3.0, 4.0]), "even");
        assert!(!log_spaced([1.0, 10.0]), "two values say nothing");
        assert!(!log_spaced([-1.0, -10.0, -100.0]), "not positive");
        assert!(!log_spaced([1.0, 10.0, 50.0]), "uneven ratios");
    }
}
