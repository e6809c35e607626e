//! `ckcmctl sweep plot`: a metric against an axis drawn from stored results files (no
//! daemon), with [`crate::figures::sweep_plot`].

use std::path::Path;

use serde_json::json;

use crate::failure::Failure;
use crate::output::print_json;
use crate::stdout::outln;

/// What `ckcmctl sweep plot` draws (its arguments).
pub struct PlotRequest<'a> {
    /// Results files.
    pub files: &'a [std::path::PathBuf],
    /// The axis on x.
    pub x: &'a str,
    /// The metric on y.
    pub metric: &'a str,
    /// Only these rows.
    pub rows: Option<std::ops::Range<u64>>,
    /// The figure's title.
    pub title: &'a str,
    /// OUT.svg and OUT.png.
    pub out: &'a Path,
    /// x in log whatever its spacing.
    pub log_x: bool,
}

/// `ckcmctl sweep plot`: a metric against axis `x`, a line per results file.
pub fn plot(
    PlotRequest {
        files,
        x,
        metric,
        rows,
        title,
        out,
        log_x,
    }: PlotRequest,
    json: bool,
) -> Result<(), Failure> {
    use crate::figures::sweep_plot;
    let (y_label, _) = sweep_plot::metric_axis(metric).ok_or_else(|| {
        Failure::Usage(format!(
            "--metric: expected aate_mm, aase_mm, aace_mm, aaee_n, rms_e_mm, max_abs_e_mm or chattering_n, got `{metric}`"
        ))
    })?;
    let rows = rows.unwrap_or(0..u64::MAX);
    let mut lines = Vec::new();
    for f in files {
        lines.extend(sweep_plot::read_lines(f, x, metric, rows.clone()).map_err(Failure::Other)?);
    }
    let log_x =
        log_x || sweep_plot::log_spaced(lines.iter().flat_map(|l| l.points.iter().map(|p| p.0)));
    let dir = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let stem = out
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".into());
    let axes = sweep_plot::Axes {
        title,
        x,
        y: y_label,
        log_x,
    };
    let written =
        sweep_plot::write(dir, &stem, &axes, &lines).map_err(|e| Failure::Other(e.to_string()))?;
    if json {
        print_json(&json!({
            "files": written.iter().map(|f| f.path.display().to_string()).collect::<Vec<_>>(),
            "log_x": log_x,
            "lines": lines.iter().map(|l| json!({"label": l.label, "points": l.points.len(), "left_out": l.left_out.iter().map(|(i, w)| json!({"index": i, "outcome": w})).collect::<Vec<_>>()})).collect::<Vec<_>>(),
        }));
    } else {
        for f in &written {
            outln!("wrote {}", f.path.display());
        }
        for l in &lines {
            for (i, w) in &l.left_out {
                outln!("{}: point {i} left out ({w})", l.label);
            }
        }
    }
    Ok(())
}
