//! The offline reproduction of the paper's comparison: the five laws with Table 2's gains
//! on the simulated 2-DOF CKCM tracking (52), and Tables 3-5 next to the paper's values.

use std::fmt::Write as _;

use ckcm_control::paper::{self, MeasuredTables};
use ckcm_control::{ControllerConfig, LawKind, Switching, SyncKind, VelocitySource};
use ckcm_plant_sim::{SimConfig, TrajectorySpec};
use serde::{Deserialize, Serialize};

use crate::{
    EngineState, MetricsSummary, RunLimits, SetupError, SimulatedEngine, simulated_engine,
};

/// Which desired path to track.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PaperTrajectory {
    /// (52) as printed.
    #[default]
    Paper,
    /// The true circle the text describes (same centre, radius and x(t)).
    Circle,
}

impl std::str::FromStr for PaperTrajectory {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "paper" => Ok(PaperTrajectory::Paper),
            "circle" => Ok(PaperTrajectory::Circle),
            other => Err(format!(
                "trajectory: expected `paper` or `circle`, got `{other}`"
            )),
        }
    }
}

/// The modelling choices of a reproduction run; the defaults are the paper's setup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperOptions {
    /// Run length, s (20).
    pub duration_s: f64,
    /// Control period = TDE delay L, s (9.999e-4).
    pub period_s: f64,
    /// RK4 substeps per period (10).
    pub substeps: u32,
    /// Desired path.
    pub trajectory: PaperTrajectory,
    /// Synchronization matrix.
    pub sync: SyncKind,
    /// Source of ė.
    pub velocity: VelocitySource,
    /// Switching function of the two sliding-mode laws.
    pub switching: Switching,
}

impl Default for PaperOptions {
    fn default() -> Self {
        PaperOptions {
            duration_s: 20.0,
            period_s: ckcm_control::params::PAPER_PERIOD_S,
            substeps: 10,
            trajectory: PaperTrajectory::Paper,
            sync: SyncKind::Cyclic,
            velocity: VelocitySource::Measured,
            switching: Switching::Sign,
        }
    }
}

/// A reproduction could not be run.
#[derive(Debug, thiserror::Error)]
pub enum ReproductionError {
    /// The options give an invalid setup.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The plant faulted during the run.
    #[error("{scheme} faulted during the run: {fault}")]
    Faulted {
        /// The law.
        scheme: &'static str,
        /// What happened.
        fault: ckcm_plant_interface::PlantError,
    },
}

/// One law's figures, as printed by `--json`: its name, then the metrics' fields
/// (`aate_mm`, `aase_mm`, `aace_mm`, `aaee_n`, `rms_e_mm`, `max_abs_e_mm`,
/// `max_abs_force_n`, `chattering_n`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SchemeReport {
    /// The law's machine name.
    pub scheme: String,
    /// The run's metrics.
    #[serde(flatten)]
    pub metrics: MetricsSummary,
}

impl SchemeReport {
    /// The report of law `kind` from its run's metrics.
    pub fn new(kind: LawKind, metrics: MetricsSummary) -> Self {
        SchemeReport {
            scheme: kind.name().to_owned(),
            metrics,
        }
    }
}

/// The whole comparison, as printed by `--json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperReport {
    /// Run length, s.
    pub duration_s: f64,
    /// Control period, s.
    pub period_s: f64,
    /// One entry per law, in the paper's order.
    pub schemes: Vec<SchemeReport>,
}

/// The controller configuration of law `kind` under `options` (Table 2 gains).
pub fn paper_controller(kind: LawKind, options: &PaperOptions) -> ControllerConfig {
    let mut config = ControllerConfig::paper(kind, 2);
    config.period_s = options.period_s;
    config.sync = options.sync;
    config.velocity = options.velocity;
    config.law.set_switching(options.switching);
    config
}

/// A ready-to-run engine for law `kind` under `options` (Table 1 plant, ideal sensors).
pub fn paper_engine(kind: LawKind, options: &PaperOptions) -> Result<SimulatedEngine, SetupError> {
    let sim = SimConfig {
        substeps: options.substeps,
        ..SimConfig::default()
    };
    let trajectory = match options.trajectory {
        PaperTrajectory::Paper => TrajectorySpec::Paper,
        PaperTrajectory::Circle => TrajectorySpec::paper_circle(),
    };
    simulated_engine(
        sim,
        &paper_controller(kind, options),
        trajectory,
        RunLimits::unsaturated(options.duration_s),
    )
}

/// Runs law `kind` to the end and returns its metrics.
pub fn run_scheme(
    kind: LawKind,
    options: &PaperOptions,
) -> Result<MetricsSummary, ReproductionError> {
    let mut engine = paper_engine(kind, options)?;
    match engine.run_to_end(|_| {}) {
        EngineState::Faulted(fault) => Err(ReproductionError::Faulted {
            scheme: kind.name(),
            fault,
        }),
        _ => Ok(engine.metrics().summary()),
    }
}

/// Runs all five laws, on every core ([`crate::pool`]).
pub fn run_paper(options: &PaperOptions) -> Result<PaperReport, ReproductionError> {
    run_paper_on(options, crate::pool::default_workers())
}

/// Runs all five laws on `workers` threads; the report is the same whatever their
/// number (each law is one engine, alone on its thread).
pub fn run_paper_on(
    options: &PaperOptions,
    workers: usize,
) -> Result<PaperReport, ReproductionError> {
    let mut schemes = Vec::with_capacity(LawKind::ALL.len());
    let mut first_error = None;
    crate::pool::run_ordered(
        0..LawKind::ALL.len() as u64,
        workers,
        LawKind::ALL.len(),
        &std::sync::atomic::AtomicBool::new(false),
        |i| {
            let kind = LawKind::ALL[i as usize];
            Some(run_scheme(kind, options).map(|m| SchemeReport::new(kind, m)))
        },
        |_, result| match result {
            Ok(report) => schemes.push(report),
            Err(e) => {
                first_error.get_or_insert(e);
            }
        },
    );
    if let Some(e) = first_error {
        return Err(e);
    }
    Ok(PaperReport {
        duration_s: options.duration_s,
        period_s: options.period_s,
        schemes,
    })
}

/// Tables 3-5 as text, ours next to the paper's ("ours | paper"), then the extra metrics.
pub fn render_tables(report: &PaperReport) -> String {
    let measured: Vec<MeasuredTables<'_>> = report
        .schemes
        .iter()
        .filter_map(|s| {
            let kind = LawKind::ALL.into_iter().find(|k| k.name() == s.scheme)?;
            Some(MeasuredTables {
                kind,
                aate_mm: &s.metrics.aate_mm,
                aase_mm: &s.metrics.aase_mm,
                aace_mm: &s.metrics.aace_mm,
                aaee_n: s.metrics.aaee_n.as_deref(),
            })
        })
        .collect();
    let mut out = paper::render_tables(report.duration_s, report.period_s, &measured);
    let _ = writeln!(out, "Also measured (not in the paper):");
    let _ = writeln!(
        out,
        "{:<16}{:>22}{:>22}{:>14}{:>22}",
        "scheme", "RMS e (mm)", "max |e| (mm)", "max |τ| (N)", "mean |Δτ| (N)"
    );
    for s in &report.schemes {
        let pair = |v: &[f64]| format!("{:.3e}, {:.3e}", v[0], v[1]);
        let m = &s.metrics;
        let _ = writeln!(
            out,
            "{:<16}{:>22}{:>22}{:>14.3}{:>22}",
            s.scheme,
            pair(&m.rms_e_mm),
            pair(&m.max_abs_e_mm),
            m.max_abs_force_n,
            pair(&m.chattering_n)
        );
    }
    out
}
