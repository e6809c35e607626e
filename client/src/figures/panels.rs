//! How each figure is laid out and drawn: panels of time series (one per quantity and
//! joint, zoomed past a dominant law where one hides the others) and the XY path.

use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;

use super::points::{envelope, range, thin};
use super::series::Series;

/// Colours of the five laws in the paper's order (docs/cli.md: LINEAR red, TDE-LINEAR
/// orange, Syn-TDE-LINEAR green, Syn-TDE-SMC blue, Syn-TDE-NFTSMC purple), then those of
/// laws the client does not know.
const COLOURS: [RGBColor; 8] = [
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// The colour of the law at `law` in the paper's order.
fn colour(law: usize) -> RGBColor {
    COLOURS[law.min(COLOURS.len() - 1)]
}

/// A tick label with `decimals` decimals; a value that rounds to zero is `0.000`, never
/// `-0.000` (plotters' ticks land a rounding error below zero).
pub(super) fn tick(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_owned(),
        _ => text,
    }
}

/// One panel's lines: (label, law, points), in drawing order: the paper's order of the
/// laws, so the proposed law is drawn last, on top (stable for runs of one law).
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
        .y_label_formatter(&|v| tick(*v, 3))
        .draw()
        .map_err(|e| e.to_string())?;
    // In the paper's order, the proposed law last, on top; one-pixel lines, because
    // plotters joins wider ones with mitres that spike out of the panel where a force
    // turns back every tick.
    for (_, c, points) in lines {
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
    draw_legend(&mut chart)
}

/// The legend box, top right, over the lines.
pub(super) fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())
}

/// The legend's swatch of a colour.
pub(super) fn legend_mark(x: i32, y: i32, c: RGBColor) -> Rectangle<(i32, i32)> {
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
        let mut lines: Lines = series
            .iter()
            .enumerate()
            .filter(|(i, _)| Some(*i) != skip)
            .filter_map(|(_, s)| {
                let column = self.columns(s).get(joint)?;
                let scaled: Vec<f64> = column.iter().map(|v| v * scale).collect();
                Some((s.label.clone(), s.law, envelope(&s.t, &scaled)))
            })
            .collect();
        lines.sort_by_key(|(_, law, _)| *law);
        lines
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
    // In the paper's order, the proposed law last, on top.
    let mut order: Vec<usize> = (0..series.len()).collect();
    order.sort_by_key(|&i| series[i].law);
    for (s, path) in order.iter().map(|&i| (&series[i], &paths[i])) {
        let c = colour(s.law);
        chart
            .draw_series(LineSeries::new(path.iter().map(mm), c.stroke_width(1)))
            .map_err(|e| e.to_string())?
            .label(s.label.as_str())
            .legend(move |(x, y)| legend_mark(x, y, c));
    }
    draw_legend(&mut chart)?;
    root.present().map_err(|e| e.to_string())
}

pub(super) fn draw_one<DB: DrawingBackend>(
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tick_that_rounds_to_zero_has_no_minus_sign() {
        assert_eq!(tick(-1e-17, 3), "0.000");
        assert_eq!(tick(-0.0, 3), "0.000");
        assert_eq!(tick(-0.0004, 3), "0.000");
        assert_eq!(tick(-0.0005001, 3), "-0.001");
        assert_eq!(tick(-2.5, 1), "-2.5");
        assert_eq!(tick(12.0, 3), "12.000");
    }

    #[test]
    fn lines_are_coloured_and_ordered_by_law_not_by_argument() {
        let mut proposed = Series::new("Syn-TDE-NFTSMC", 4);
        let mut linear = Series::new("LINEAR", 0);
        for (s, e) in [(&mut proposed, 0.001), (&mut linear, 0.002)] {
            s.push(&ckcm_proto::v1::Sample {
                t_s: 0.0,
                e_m: vec![e, e],
                ..Default::default()
            });
        }
        let lines = Quantity::Tracking.lines(&[proposed, linear], 0, None);
        let order: Vec<(&str, usize)> = lines.iter().map(|(l, c, _)| (l.as_str(), *c)).collect();
        assert_eq!(order, [("LINEAR", 0), ("Syn-TDE-NFTSMC", 4)]);
        assert_eq!(colour(4), RGBColor(148, 103, 189), "purple");
        assert_eq!(colour(0), RGBColor(214, 39, 40), "red");
    }
}
