//! The offline reproduction of the paper's comparison: the five laws with Table 2's gains
//! on the simulated 2-DOF CKCM tracking (52), and Tables 3-5 next to the paper's values.

use std::fmt::Write as _;

use ckcm_control::{ControllerConfig, LawKind, Switching, SyncKind, VelocitySource};
use ckcm_plant_sim::{SimConfig, TrajectorySpec};
use serde::{Deserialize, Serialize};

use crate::engine::{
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
        fault: ckcm_plant_sim::PlantError,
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

/// Runs all five laws.
pub fn run_paper(options: &PaperOptions) -> Result<PaperReport, ReproductionError> {
    let mut schemes = Vec::with_capacity(LawKind::ALL.len());
    for kind in LawKind::ALL {
        schemes.push(SchemeReport::new(kind, run_scheme(kind, options)?));
    }
    Ok(PaperReport {
        duration_s: options.duration_s,
        period_s: options.period_s,
        schemes,
    })
}

/// The paper's printed values: (table row, law, joint) → value. Rows: AATE mm, AASE mm,
/// AACE mm, AAEE N.
pub mod printed {
    use ckcm_control::LawKind;

    /// Table 3, AATE per joint, mm.
    pub fn aate_mm(kind: LawKind) -> [f64; 2] {
        match kind {
            LawKind::Linear => [0.32, 0.26],
            LawKind::TdeLinear => [0.0197, 0.0192],
            LawKind::SynTdeLinear => [0.0197, 0.0192],
            LawKind::SynTdeSmc => [7.17e-3, 6.95e-3],
            LawKind::SynTdeNftsmc => [4.07e-3, 5.06e-3],
        }
    }

    /// Table 4, AASE per joint, mm (synchronized laws only).
    pub fn aase_mm(kind: LawKind) -> Option<[f64; 2]> {
        match kind {
            LawKind::SynTdeLinear => Some([0.0206, 0.0206]),
            LawKind::SynTdeSmc => Some([3.82e-3, 3.82e-3]),
            LawKind::SynTdeNftsmc => Some([2.16e-3, 2.16e-3]),
            _ => None,
        }
    }

    /// Table 4, AACE per joint, mm (synchronized laws only).
    pub fn aace_mm(kind: LawKind) -> Option<[f64; 2]> {
        match kind {
            LawKind::SynTdeLinear => Some([0.028, 0.016]),
            LawKind::SynTdeSmc => Some([1.03e-2, 5.33e-3]),
            LawKind::SynTdeNftsmc => Some([9.07e-3, 4.99e-3]),
            _ => None,
        }
    }

    /// Table 5, AAEE per joint, N (Syn-TDE-NFTSMC only; the paper prints "Nm").
    pub fn aaee_n(kind: LawKind) -> Option<[f64; 2]> {
        (kind == LawKind::SynTdeNftsmc).then_some([0.0177, 0.0172])
    }
}

/// One row of a printed table: a label, our value, the paper's value.
struct Row {
    label: &'static str,
    ours: fn(&MetricsSummary) -> Option<f64>,
    paper: fn(LawKind) -> Option<f64>,
}

fn write_table(
    out: &mut String,
    report: &PaperReport,
    title: &str,
    kinds: &[LawKind],
    rows: &[Row],
) {
    let fmt = |v: Option<f64>| v.map_or_else(|| "—".to_owned(), |v| format!("{v:.3e}"));
    let _ = writeln!(out, "{title}  (each cell: ours | paper)");
    let _ = write!(out, "{:<12}", "");
    for k in kinds {
        let _ = write!(out, "{:^25}", k.paper_label());
    }
    let _ = writeln!(out);
    for row in rows {
        let _ = write!(out, "{:<12}", row.label);
        for k in kinds {
            let ours = report
                .schemes
                .iter()
                .find(|s| s.scheme == k.name())
                .and_then(|s| (row.ours)(&s.metrics));
            let cell = format!("{:>10} | {:<10}", fmt(ours), fmt((row.paper)(*k)));
            let _ = write!(out, "{cell:^25}");
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(out);
}

/// Tables 3-5 as text, ours next to the paper's ("ours | paper"), then the extra metrics.
pub fn render_tables(report: &PaperReport) -> String {
    let mut out = String::new();
    let title = format!(
        "Table 3. AATE, mm ({} s, L = {} s)",
        report.duration_s, report.period_s
    );
    write_table(
        &mut out,
        report,
        &title,
        &LawKind::ALL,
        &[
            Row {
                label: "e1 (mm)",
                ours: |s| s.aate_mm.first().copied(),
                paper: |k| Some(printed::aate_mm(k)[0]),
            },
            Row {
                label: "e2 (mm)",
                ours: |s| s.aate_mm.get(1).copied(),
                paper: |k| Some(printed::aate_mm(k)[1]),
            },
        ],
    );
    write_table(
        &mut out,
        report,
        "Table 4. AASE and AACE, mm",
        &[
            LawKind::SynTdeLinear,
            LawKind::SynTdeSmc,
            LawKind::SynTdeNftsmc,
        ],
        &[
            Row {
                label: "es1 (mm)",
                ours: |s| s.aase_mm.first().copied(),
                paper: |k| printed::aase_mm(k).map(|v| v[0]),
            },
            Row {
                label: "es2 (mm)",
                ours: |s| s.aase_mm.get(1).copied(),
                paper: |k| printed::aase_mm(k).map(|v| v[1]),
            },
            Row {
                label: "ec1 (mm)",
                ours: |s| s.aace_mm.first().copied(),
                paper: |k| printed::aace_mm(k).map(|v| v[0]),
            },
            Row {
                label: "ec2 (mm)",
                ours: |s| s.aace_mm.get(1).copied(),
                paper: |k| printed::aace_mm(k).map(|v| v[1]),
            },
        ],
    );
    write_table(
        &mut out,
        report,
        "Table 5. AAEE, N (the paper gives it for Syn-TDE-NFTSMC only)",
        &LawKind::ALL[1..],
        &[
            Row {
                label: "eest1 (N)",
                ours: |s| s.aaee_n.as_ref().map(|v| v[0]),
                paper: |k| printed::aaee_n(k).map(|v| v[0]),
            },
            Row {
                label: "eest2 (N)",
                ours: |s| s.aaee_n.as_ref().map(|v| v[1]),
                paper: |k| printed::aaee_n(k).map(|v| v[1]),
            },
        ],
    );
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
