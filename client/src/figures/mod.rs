//! The equivalents of the paper's Figures 5-9 drawn from recorded samples with plotters,
//! each as SVG and PNG: the XY path against the desired one, tracking errors,
//! synchronization and cross-coupling errors, estimation errors, control forces. Every
//! law given is drawn on every figure, joints as panels ([`panels`]); long runs are
//! thinned first ([`points`]). The modules' order: this one → panels → {series,
//! points}; nothing imports back. [`sweep_plot`] draws sweep results (a metric against
//! an axis) from results files.

mod panels;
mod points;
mod series;
pub mod sweep_plot;

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;

use panels::draw_one;
pub use series::Series;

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

/// Width and height of a figure of one or two rows of panels, px.
const FIGURE_SIZE: (u32, u32) = (1600, 1000);
/// The XY figure is square.
const XY_FIGURE_SIZE: (u32, u32) = (1100, 1000);
/// Figure 7 has four rows (e_s, e_s zoomed, e_c, e_c zoomed).
const TALL_FIGURE_SIZE: (u32, u32) = (1600, 1800);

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

/// The five figures: file stem and size.
const FIGURES: [(&str, (u32, u32)); 5] = [
    ("fig5_xy_path", XY_FIGURE_SIZE),
    ("fig6_tracking_errors", FIGURE_SIZE),
    ("fig7_sync_coupling_errors", TALL_FIGURE_SIZE),
    ("fig8_estimation_errors", FIGURE_SIZE),
    ("fig9_control_forces", FIGURE_SIZE),
];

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
