//! The equivalents of the paper's Figures 5-9 drawn from recorded samples with plotters,
//! each as SVG and PNG: the XY path against the desired one, tracking errors,
//! synchronization and cross-coupling errors, estimation errors, control forces. Every
//! law given is drawn on every figure, joints as panels.

use std::path::{Path, PathBuf};
use std::sync::Once;

use ckcm_proto::v1 as pb;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One figure file written.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureFile {
    /// Where it is.
    pub path: PathBuf,
    /// `svg` or `png`.
    pub format: &'static str,
    /// Pixels (the SVG's user units).
    pub width: u32,
    /// Pixels (the SVG's user units).
    pub height: u32,
}

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The output directory could not be created.
    #[error("cannot create {path}: {source}")]
    Directory {
        /// The directory.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A backend failed (a file that cannot be written, mostly).
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The file.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
    /// Nothing to draw.
    #[error("no samples to draw (the recording is empty)")]
    Empty,
}

/// The recorded samples of one run, by column, joints as the inner index.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend label (the law's name).
    pub label: String,
    /// Time, s.
    pub t: Vec<f64>,
    /// End-effector position, m.
    pub x: Vec<(f64, f64)>,
    /// Desired end-effector position, m.
    pub x_d: Vec<(f64, f64)>,
    /// Tracking error per joint, m.
    pub e: Vec<Vec<f64>>,
    /// Synchronization error per joint, m.
    pub e_s: Vec<Vec<f64>>,
    /// Cross-coupling error per joint, m.
    pub e_c: Vec<Vec<f64>>,
    /// H − Ĥ per joint, N (empty for laws without an estimator).
    pub estimation_error: Vec<Vec<f64>>,
    /// Applied force per joint, N.
    pub force: Vec<Vec<f64>>,
}

fn push_joints(columns: &mut Vec<Vec<f64>>, values: &[f64]) {
    if columns.len() < values.len() {
        columns.resize(values.len(), Vec::new());
    }
    for (column, v) in columns.iter_mut().zip(values) {
        column.push(*v);
    }
}

fn point(v: &[f64]) -> (f64, f64) {
    (
        v.first().copied().unwrap_or(f64::NAN),
        v.get(1).copied().unwrap_or(f64::NAN),
    )
}

impl Series {
    /// An empty series with this legend label.
    pub fn new(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            ..Self::default()
        }
    }

    /// Appends one telemetry or recording sample.
    pub fn push(&mut self, s: &pb::Sample) {
        self.t.push(s.t_s);
        self.x.push(point(&s.x_m));
        self.x_d.push(point(&s.x_d_m));
        push_joints(&mut self.e, &s.e_m);
        push_joints(&mut self.e_s, &s.e_s_m);
        push_joints(&mut self.e_c, &s.e_c_m);
        push_joints(&mut self.estimation_error, &s.estimation_error_n);
        push_joints(&mut self.force, &s.force_n);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    fn joints(&self) -> usize {
        self.e.len()
    }
}

/// Width and height of a figure of one or two rows of panels, px.
const FIGURE_SIZE: (u32, u32) = (1600, 1000);
/// The XY figure is square.
const XY_FIGURE_SIZE: (u32, u32) = (1100, 1000);
/// Figure 7 has four rows (e_s, e_s zoomed, e_c, e_c zoomed).
const TALL_FIGURE_SIZE: (u32, u32) = (1600, 1800);
/// Buckets per time series; each keeps its minimum and maximum, so chattering keeps its
/// envelope while a 20,000-sample run draws 4,000 points per line.
const BUCKETS: usize = 2000;

/// Colours of the five laws in the paper's order; more series cycle through them.
const COLOURS: [RGBColor; 5] = [
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
    RGBColor(148, 103, 189),
];

fn colour(i: usize) -> RGBColor {
    COLOURS[i % COLOURS.len()]
}

static FONT: Once = Once::new();

/// Registers the embedded DejaVu Sans as plotters' sans-serif, so figures render the same
/// on a machine without any system font.
fn register_font() {
    FONT.call_once(|| {
        // The bytes are a valid TrueType font compiled into the `dejavu` crate; failing
        // here would leave text unrendered, which the figure tests would catch.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Min/max decimation of one time series to at most 2 × BUCKETS points, in time order.
fn envelope(t: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
    let n = t.len().min(v.len());
    if n <= 2 * BUCKETS {
        return (0..n)
            .filter(|&k| v[k].is_finite())
            .map(|k| (t[k], v[k]))
            .collect();
    }
    let size = n.div_ceil(BUCKETS);
    let mut out = Vec::with_capacity(2 * BUCKETS + 2);
    for start in (0..n).step_by(size) {
        let end = (start + size).min(n);
        let (mut lo, mut hi) = (None::<usize>, None::<usize>);
        for k in start..end {
            if !v[k].is_finite() {
                continue;
            }
            if lo.is_none_or(|l| v[k] < v[l]) {
                lo = Some(k);
            }
            if hi.is_none_or(|h| v[k] > v[h]) {
                hi = Some(k);
            }
        }
        match (lo, hi) {
            (Some(l), Some(h)) if l <= h => out.extend([(t[l], v[l]), (t[h], v[h])]),
            (Some(l), Some(h)) => out.extend([(t[h], v[h]), (t[l], v[l])]),
            _ => {}
        }
    }
    out
}

/// Every k-th point of a path, at most 4,000 points.
fn thin(path: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let step = path.len().div_ceil(2 * BUCKETS).max(1);
    path.iter()
        .step_by(step)
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect()
}

/// The range covering every value, padded by 5 % (and never empty).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        lo.abs().max(1e-9) * 0.05
    };
    (lo - pad, hi + pad)
}

/// One panel's lines: (label, colour index, points).
type Lines = Vec<(String, usize, Vec<(f64, f64)>)>;

/// Draws one panel of time series.
fn time_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    y_label: &str,
    lines: &Lines,
) -> Result<(), String> {
    let (t0, t1) = range(lines.iter().flat_map(|(_, _, p)| p.iter().map(|q| q.0)));
    let (y0, y1) = range(lines.iter().flat_map(|(_, _, p)| p.iter().map(|q| q.1)));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 24))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d(t0.max(0.0)..t1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(y_label)
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .y_label_formatter(&|v| format!("{v:.3}"))
        .draw()
        .map_err(|e| e.to_string())?;
    // Last law first, so that a chattering sliding-mode force (the paper puts those
    // last) does not hide the smooth lines under it; one-pixel lines, because plotters
    // joins wider ones with mitres that spike out of the panel where a force turns back
    // every tick.
    for (_, c, points) in lines.iter().rev() {
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                colour(*c).stroke_width(1),
            ))
            .map_err(|e| e.to_string())?;
    }
    // The legend in the given order, from empty series.
    for (label, c, _) in lines {
        let c = colour(*c);
        chart
            .draw_series(LineSeries::new(std::iter::empty(), c.stroke_width(1)))
            .map_err(|e| e.to_string())?
            .label(label.as_str())
            .legend(move |(x, y)| legend_mark(x, y, c));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// The legend's swatch of a colour.
fn legend_mark(x: i32, y: i32, c: RGBColor) -> Rectangle<(i32, i32)> {
    Rectangle::new([(x, y - 4), (x + 24, y + 4)], c.filled())
}

/// What one figure shows.
#[derive(Clone, Copy)]
enum Quantity {
    Tracking,
    Sync,
    Coupling,
    Estimation,
    Force,
}

impl Quantity {
    fn columns(self, s: &Series) -> &Vec<Vec<f64>> {
        match self {
            Quantity::Tracking => &s.e,
            Quantity::Sync => &s.e_s,
            Quantity::Coupling => &s.e_c,
            Quantity::Estimation => &s.estimation_error,
            Quantity::Force => &s.force,
        }
    }

    /// (symbol, unit, scale from SI to that unit).
    fn axis(self) -> (&'static str, &'static str, f64) {
        match self {
            Quantity::Tracking => ("e", "mm", 1e3),
            Quantity::Sync => ("e_s", "mm", 1e3),
            Quantity::Coupling => ("e_c", "mm", 1e3),
            Quantity::Estimation => ("H − Ĥ", "N", 1.0),
            Quantity::Force => ("τ", "N", 1.0),
        }
    }

    fn lines(self, series: &[Series], joint: usize, skip: Option<usize>) -> Lines {
        let (_, _, scale) = self.axis();
        series
            .iter()
            .enumerate()
            .filter(|(i, _)| Some(*i) != skip)
            .filter_map(|(i, s)| {
                let column = self.columns(s).get(joint)?;
                let scaled: Vec<f64> = column.iter().map(|v| v * scale).collect();
                Some((s.label.clone(), i, envelope(&s.t, &scaled)))
            })
            .collect()
    }
}

/// The series whose RMS on this quantity is over ten times every other's, if any: the
/// zoomed panels leave it out so that the others are visible at all.
fn dominant(quantity: Quantity, series: &[Series]) -> Option<usize> {
    let rms: Vec<f64> = series
        .iter()
        .map(|s| {
            let (sum, n) = quantity
                .columns(s)
                .iter()
                .flatten()
                .filter(|v| v.is_finite())
                .fold((0.0, 0usize), |(sum, n), v| (sum + v * v, n + 1));
            if n == 0 { 0.0 } else { (sum / n as f64).sqrt() }
        })
        .collect();
    let (top, &largest) = rms.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    let others_max = rms
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != top)
        .map(|(_, v)| *v)
        .fold(0.0, f64::max);
    (series.len() >= 3 && largest > 10.0 * others_max).then_some(top)
}

/// One panel: a quantity of one joint, optionally zoomed (without the dominant series).
#[derive(Clone, Copy)]
struct Panel {
    quantity: Quantity,
    joint: usize,
    zoom: bool,
}

fn letter(i: usize) -> char {
    char::from(b'a' + (i % 26) as u8)
}

/// Draws one figure: a title, then panels (quantity, joint) in a grid of `rows`.
fn time_figure<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    series: &[Series],
    panels: &[Panel],
    rows: usize,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    // Name the runs a figure cannot show (LINEAR has no estimate to plot).
    let absent: Vec<&str> = series
        .iter()
        .filter(|s| {
            panels
                .iter()
                .all(|p| p.quantity.columns(s).get(p.joint).is_none())
        })
        .map(|s| s.label.as_str())
        .collect();
    let title = if absent.is_empty() {
        title.to_owned()
    } else {
        format!("{title} (none recorded: {})", absent.join(", "))
    };
    let body = root
        .titled(&title, ("sans-serif", 30))
        .map_err(|e| e.to_string())?;
    let cols = panels.len().div_ceil(rows);
    let areas = body.split_evenly((rows, cols));
    for (k, (panel, area)) in panels.iter().zip(&areas).enumerate() {
        let Panel {
            quantity,
            joint,
            zoom,
        } = *panel;
        let (symbol, unit, _) = quantity.axis();
        let skip = if zoom {
            dominant(quantity, series)
        } else {
            None
        };
        let lines = quantity.lines(series, joint, skip);
        let caption = match skip {
            _ if lines.is_empty() => format!(
                "({}) {symbol}, joint {}: no law here has it",
                letter(k),
                joint + 1
            ),
            Some(i) => format!(
                "({}) {symbol}, joint {}, zoomed: without {}",
                letter(k),
                joint + 1,
                series[i].label
            ),
            None => format!("({}) {symbol}, joint {}", letter(k), joint + 1),
        };
        time_panel(
            area,
            &caption,
            &format!("{symbol}, joint {} ({unit})", joint + 1),
            &lines,
        )?;
    }
    root.present().map_err(|e| e.to_string())
}

fn xy_figure<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    series: &[Series],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let desired = thin(&series[0].x_d);
    let paths: Vec<Vec<(f64, f64)>> = series.iter().map(|s| thin(&s.x)).collect();
    let all = || desired.iter().chain(paths.iter().flatten());
    let (x0, x1) = range(all().map(|p| p.0 * 1e3));
    let (y0, y1) = range(all().map(|p| p.1 * 1e3));
    // Equal scales on both axes, so a circle looks like one.
    let half = 0.5 * (x1 - x0).max(y1 - y0);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Figure 5. End-effector path in the X-Y plane",
            ("sans-serif", 30),
        )
        .margin(16)
        .x_label_area_size(60)
        .y_label_area_size(90)
        .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("x (mm)")
        .y_desc("y (mm)")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(|e| e.to_string())?;
    let mm = |p: &(f64, f64)| (p.0 * 1e3, p.1 * 1e3);
    chart
        .draw_series(LineSeries::new(
            desired.iter().map(mm),
            BLACK.stroke_width(3),
        ))
        .map_err(|e| e.to_string())?
        .label("desired")
        .legend(move |(x, y)| legend_mark(x, y, BLACK));
    for (i, (s, path)) in series.iter().zip(&paths).enumerate() {
        let c = colour(i);
        chart
            .draw_series(LineSeries::new(path.iter().map(mm), c.stroke_width(1)))
            .map_err(|e| e.to_string())?
            .label(s.label.as_str())
            .legend(move |(x, y)| legend_mark(x, y, c));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

/// The five figures: file stem and size.
const FIGURES: [(&str, (u32, u32)); 5] = [
    ("fig5_xy_path", XY_FIGURE_SIZE),
    ("fig6_tracking_errors", FIGURE_SIZE),
    ("fig7_sync_coupling_errors", TALL_FIGURE_SIZE),
    ("fig8_estimation_errors", FIGURE_SIZE),
    ("fig9_control_forces", FIGURE_SIZE),
];

fn draw_one<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    stem: &str,
    series: &[Series],
) -> Result<(), String> {
    let joints = series.iter().map(Series::joints).max().unwrap_or(0);
    let per_joint = |quantity: Quantity| {
        (0..joints).map(move |joint| Panel {
            quantity,
            joint,
            zoom: false,
        })
    };
    let zoomed = |quantity: Quantity| {
        (0..joints).map(move |joint| Panel {
            quantity,
            joint,
            zoom: true,
        })
    };
    let zoom_tracking = dominant(Quantity::Tracking, series).is_some();
    match stem {
        "fig5_xy_path" => xy_figure(root, series),
        "fig6_tracking_errors" => time_figure(
            root,
            "Figure 6. Tracking errors",
            series,
            &per_joint(Quantity::Tracking)
                .chain(zoomed(Quantity::Tracking).filter(|_| zoom_tracking))
                .collect::<Vec<_>>(),
            if zoom_tracking { 2 } else { 1 },
        ),
        "fig7_sync_coupling_errors" => time_figure(
            root,
            "Figure 7. Synchronization errors (upper half) and cross-coupling errors (lower half)",
            series,
            &per_joint(Quantity::Sync)
                .chain(zoomed(Quantity::Sync))
                .chain(per_joint(Quantity::Coupling))
                .chain(zoomed(Quantity::Coupling))
                .collect::<Vec<_>>(),
            4,
        ),
        "fig8_estimation_errors" => time_figure(
            root,
            "Figure 8. Estimation errors of the time-delay estimate",
            series,
            &per_joint(Quantity::Estimation).collect::<Vec<_>>(),
            1,
        ),
        _ => time_figure(
            root,
            "Figure 9. Control forces",
            series,
            &per_joint(Quantity::Force).collect::<Vec<_>>(),
            1,
        ),
    }
}

/// Writes the five figures of these runs into `dir` as SVG and PNG (ten files).
pub fn write_all(dir: &Path, series: &[Series]) -> Result<Vec<FigureFile>, FigureError> {
    if series.iter().all(|s| s.len() == 0) {
        return Err(FigureError::Empty);
    }
    std::fs::create_dir_all(dir).map_err(|source| FigureError::Directory {
        path: dir.to_owned(),
        source,
    })?;
    register_font();
    let series: Vec<Series> = series.iter().filter(|s| s.len() > 0).cloned().collect();
    let mut files = Vec::new();
    for (stem, size) in FIGURES {
        for format in ["svg", "png"] {
            let path = dir.join(format!("{stem}.{format}"));
            let drawn = if format == "svg" {
                draw_one(
                    SVGBackend::new(&path, size).into_drawing_area(),
                    stem,
                    &series,
                )
            } else {
                draw_one(
                    BitMapBackend::new(&path, size).into_drawing_area(),
                    stem,
                    &series,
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
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_keeps_extremes_in_time_order() {
        let n = 100_000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        let mut v: Vec<f64> = (0..n).map(|k| (k as f64 * 0.01).sin()).collect();
        v[54_321] = 7.0;
        v[12_345] = -9.0;
        v[999] = f64::NAN;
        let e = envelope(&t, &v);
        assert!(e.len() <= 2 * BUCKETS, "{} points", e.len());
        assert!(e.windows(2).all(|w| w[0].0 <= w[1].0), "not in time order");
        assert!(e.iter().any(|p| p.1 == 7.0) && e.iter().any(|p| p.1 == -9.0));
        assert!(e.iter().all(|p| p.1.is_finite()));
    }

    #[test]
    fn range_is_padded_and_never_empty() {
        assert_eq!(range([].into_iter()), (-1.0, 1.0));
        let (lo, hi) = range([1.0, 3.0, f64::NAN].into_iter());
        assert!((lo - 0.9).abs() < 1e-12 && (hi - 3.1).abs() < 1e-12);
        let (lo, hi) = range([2.0, 2.0].into_iter());
        assert!(lo < 2.0 && hi > 2.0);
    }
}
