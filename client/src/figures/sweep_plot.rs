//! A figure of sweep results: a metric (mean over the joints) against one axis, one
//! line per results file, on a log scale, as SVG and PNG; points that did not complete
//! are left out of their line and listed. Drawn from stored results files (a daemon's
//! download, `ckcm-sweep`'s output, a reduce).

use std::path::{Path, PathBuf};

use ckcm_sweep::results::ResultsReader;
use ckcm_sweep::{Outcome, Value};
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

/// Reads the line of `path`: rows `rows` (indices), x the value of axis `x`.
pub fn read_line(
    path: &Path,
    x: &str,
    metric: &str,
    rows: std::ops::Range<u64>,
) -> Result<SweepLine, String> {
    let (header, mut reader) = ResultsReader::open(path).map_err(|e| e.to_string())?;
    let axis = header.axes.iter().position(|a| a == x).ok_or_else(|| {
        format!(
            "{}: no axis `{x}` (it has {})",
            path.display(),
            header.axes.join(", ")
        )
    })?;
    let (_, scale) = metric_axis(metric).ok_or_else(|| format!("--metric: not one of aate_mm, aase_mm, aace_mm, aaee_n, rms_e_mm, max_abs_e_mm, chattering_n: `{metric}`"))?;
    let mut line = SweepLine {
        label: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        points: Vec::new(),
        left_out: Vec::new(),
    };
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
    Ok(line)
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn draw<DB: DrawingBackend>(
    area: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x: &str,
    y: &str,
    lines: &[SweepLine],
) -> Result<(), String> {
    area.fill(&WHITE).map_err(|e| e.to_string())?;
    let all = || lines.iter().flat_map(|l| l.points.iter());
    let (x0, x1) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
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
    let pad = if x1 > x0 { 0.03 * (x1 - x0) } else { 0.5 };
    let mut chart = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 26))
        .margin(16)
        .x_label_area_size(55)
        .y_label_area_size(95)
        .build_cartesian_2d(x0 - pad..x1 + pad, (y0 / 1.5..y1 * 1.5).log_scale())
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x)
        .y_desc(y)
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .y_label_formatter(&|v| format!("{v:.3e}"))
        .draw()
        .map_err(|e| e.to_string())?;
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
    draw_legend(&mut chart)
}

/// Writes `stem.svg` and `stem.png` of `lines` into `dir`.
pub fn write(
    dir: &Path,
    stem: &str,
    title: &str,
    x: &str,
    y: &str,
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
                title,
                x,
                y,
                lines,
            )
        } else {
            draw(
                BitMapBackend::new(&path, size).into_drawing_area(),
                title,
                x,
                y,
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
