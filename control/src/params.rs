//! Typed parameter sets of the five laws, Table 2 presets, and their validation.
//!
//! Gains that the paper writes as diagonal matrices are given by their diagonals (one
//! entry per joint), so "diagonal" holds by construction; `validate` checks the rest.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::external::CustomLawParams;
use crate::field::FieldErrors;
use crate::power::Switching;
use crate::sync::{
    SyncKind, coupling_is_positive_definite, coupling_matrix, is_positive_definite, sync_matrix,
};
use crate::{Matrix, Vector};

/// The time-delay L (= the control period) used throughout Table 2, in seconds.
pub const PAPER_PERIOD_S: f64 = 9.999e-4;

/// The five control laws compared in the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LawKind {
    /// PD-based control (A1), no time-delay estimation.
    Linear,
    /// TDE plus PD on the joint errors (A2).
    TdeLinear,
    /// TDE plus PD on the cross-coupling errors (A3).
    SynTdeLinear,
    /// TDE plus sliding-mode control on the cross-coupling errors (A4).
    SynTdeSmc,
    /// The proposed law: TDE plus nonsingular fast terminal SMC, (15), (20), (21).
    SynTdeNftsmc,
    /// A user's law, a sandboxed module ([`crate::external`]); not one of the paper's
    /// (not in [`LawKind::ALL`]), with no preset and no printed figures.
    Custom,
}

impl LawKind {
    /// Every law, in the order of the paper's tables.
    pub const ALL: [LawKind; 5] = [
        LawKind::Linear,
        LawKind::TdeLinear,
        LawKind::SynTdeLinear,
        LawKind::SynTdeSmc,
        LawKind::SynTdeNftsmc,
    ];

    /// The machine name: `linear`, `tde-linear`, `syn-tde-linear`, `syn-tde-smc`, `syn-tde-nftsmc`.
    pub fn name(self) -> &'static str {
        match self {
            LawKind::Linear => "linear",
            LawKind::TdeLinear => "tde-linear",
            LawKind::SynTdeLinear => "syn-tde-linear",
            LawKind::SynTdeSmc => "syn-tde-smc",
            LawKind::SynTdeNftsmc => "syn-tde-nftsmc",
            LawKind::Custom => "custom",
        }
    }

    /// The name the paper prints in its tables.
    pub fn paper_label(self) -> &'static str {
        match self {
            LawKind::Linear => "LINEAR",
            LawKind::TdeLinear => "TDE-LINEAR",
            LawKind::SynTdeLinear => "Syn-TDE-LINEAR",
            LawKind::SynTdeSmc => "Syn-TDE-SMC",
            LawKind::SynTdeNftsmc => "Syn-TDE-NFTSMC",
            LawKind::Custom => "custom",
        }
    }

    /// Whether the controller computes the time-delay estimate Ĥ for the law (a custom
    /// law runs its own, if any).
    pub fn uses_tde(self) -> bool {
        !matches!(self, LawKind::Linear | LawKind::Custom)
    }
}

impl fmt::Display for LawKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for LawKind {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        LawKind::ALL
            .into_iter()
            .find(|k| k.name() == text)
            .ok_or_else(|| {
                format!(
                    "law: expected one of linear, tde-linear, syn-tde-linear, syn-tde-smc, syn-tde-nftsmc, got `{text}`"
                )
            })
    }
}

/// Gains of LINEAR (A1) and TDE-LINEAR (A2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearParams {
    /// Diagonal of M̄, kg.
    pub mbar: Vec<f64>,
    /// Diagonal of K_P, 1/s².
    pub kp: Vec<f64>,
    /// Diagonal of K_D, 1/s.
    pub kd: Vec<f64>,
}

/// Gains of Syn-TDE-LINEAR (A3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynLinearParams {
    /// Diagonal of M̄, kg.
    pub mbar: Vec<f64>,
    /// Diagonal of K_P, 1/s².
    pub kp: Vec<f64>,
    /// Diagonal of K_D, 1/s.
    pub kd: Vec<f64>,
    /// Diagonal of the coupling weight α of (14), dimensionless.
    pub alpha: Vec<f64>,
}

/// Gains of Syn-TDE-SMC (A4).
///
/// Table 2 prints K1, K and K_sw while (A4) names K_e, K_1 and K_sw: Table 2's K is the
/// K_e of (A4), the slope in s = ė_c + K_e e_c, and K1 is the gain on s.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmcParams {
    /// Diagonal of M̄, kg.
    pub mbar: Vec<f64>,
    /// Diagonal of K_1, the gain on s, 1/s.
    pub k1: Vec<f64>,
    /// Diagonal of K_e (Table 2's K), the slope of the surface, 1/s.
    pub ke: Vec<f64>,
    /// Diagonal of K_sw, the switching gain, m/s².
    pub ksw: Vec<f64>,
    /// Diagonal of α of (14), dimensionless.
    pub alpha: Vec<f64>,
    /// The switching function (sign as printed, or a boundary layer).
    #[serde(default)]
    pub switching: Switching,
}

/// Gains of Syn-TDE-NFTSMC, (15) and (20).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NftsmcParams {
    /// Diagonal of M̄, kg.
    pub mbar: Vec<f64>,
    /// Numerator of the exponent p1/q1 on e_c; a positive odd integer.
    pub p1: i64,
    /// Denominator of p1/q1; a positive odd integer.
    pub q1: i64,
    /// Numerator of the exponent p2/q2 on ė_c; a positive odd integer.
    pub p2: i64,
    /// Denominator of p2/q2; a positive odd integer.
    pub q2: i64,
    /// Diagonal of K_1 in (15).
    pub k1: Vec<f64>,
    /// Diagonal of K_2 in (15).
    pub k2: Vec<f64>,
    /// Diagonal of K, the linear reaching gain on s in (20).
    pub k: Vec<f64>,
    /// Diagonal of K_sw, the switching gain in (20), m/s².
    pub ksw: Vec<f64>,
    /// Diagonal of α of (14), dimensionless.
    pub alpha: Vec<f64>,
    /// The switching function (sign as printed, or a boundary layer).
    #[serde(default)]
    pub switching: Switching,
}

/// One law with its gains.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum LawParams {
    /// LINEAR (A1).
    Linear(LinearParams),
    /// TDE-LINEAR (A2).
    TdeLinear(LinearParams),
    /// Syn-TDE-LINEAR (A3).
    SynTdeLinear(SynLinearParams),
    /// Syn-TDE-SMC (A4).
    SynTdeSmc(SmcParams),
    /// Syn-TDE-NFTSMC (15), (20), (21).
    SynTdeNftsmc(NftsmcParams),
    /// A custom law: a module (by digest) and its parameter values.
    Custom(CustomLawParams),
}

impl LawParams {
    /// Which law these parameters are for.
    pub fn kind(&self) -> LawKind {
        match self {
            LawParams::Linear(_) => LawKind::Linear,
            LawParams::TdeLinear(_) => LawKind::TdeLinear,
            LawParams::SynTdeLinear(_) => LawKind::SynTdeLinear,
            LawParams::SynTdeSmc(_) => LawKind::SynTdeSmc,
            LawParams::SynTdeNftsmc(_) => LawKind::SynTdeNftsmc,
            LawParams::Custom(_) => LawKind::Custom,
        }
    }

    /// Table 2's gains for `kind`, each diagonal repeated over `n` joints.
    /// [`LawKind::Custom`] has no preset: it gives a custom law naming no module, which
    /// validation refuses.
    pub fn paper_preset(kind: LawKind, n: usize) -> LawParams {
        let d = |v: f64| vec![v; n];
        let linear = || LinearParams {
            mbar: d(0.1),
            kp: d(7.704e3),
            kd: d(200.0),
        };
        match kind {
            LawKind::Linear => LawParams::Linear(linear()),
            LawKind::TdeLinear => LawParams::TdeLinear(linear()),
            LawKind::SynTdeLinear => LawParams::SynTdeLinear(SynLinearParams {
                mbar: d(0.1),
                kp: d(7.704e3),
                kd: d(200.0),
                alpha: d(0.5),
            }),
            LawKind::SynTdeSmc => LawParams::SynTdeSmc(SmcParams {
                mbar: d(0.1),
                k1: d(0.1),
                ke: d(10.0),
                ksw: d(5.0),
                alpha: d(0.5),
                switching: Switching::Sign,
            }),
            LawKind::SynTdeNftsmc => LawParams::SynTdeNftsmc(NftsmcParams {
                mbar: d(0.1),
                p1: 19,
                q1: 17,
                p2: 11,
                q2: 9,
                k1: d(25.0),
                k2: d(5.0),
                k: d(0.1),
                ksw: d(15.0),
                alpha: d(0.5),
                switching: Switching::Sign,
            }),
            LawKind::Custom => LawParams::Custom(CustomLawParams::default()),
        }
    }

    /// The diagonal of M̄ (empty for a custom law: its M̄, if any, is its own parameter).
    pub fn mbar(&self) -> &[f64] {
        match self {
            LawParams::Linear(p) | LawParams::TdeLinear(p) => &p.mbar,
            LawParams::SynTdeLinear(p) => &p.mbar,
            LawParams::SynTdeSmc(p) => &p.mbar,
            LawParams::SynTdeNftsmc(p) => &p.mbar,
            LawParams::Custom(_) => &[],
        }
    }

    /// The diagonal of α, for the synchronized laws.
    pub fn alpha(&self) -> Option<&[f64]> {
        match self {
            LawParams::Linear(_) | LawParams::TdeLinear(_) | LawParams::Custom(_) => None,
            LawParams::SynTdeLinear(p) => Some(&p.alpha),
            LawParams::SynTdeSmc(p) => Some(&p.alpha),
            LawParams::SynTdeNftsmc(p) => Some(&p.alpha),
        }
    }

    /// Replaces the switching function of a sliding-mode law; other laws have none.
    pub fn set_switching(&mut self, switching: Switching) {
        match self {
            LawParams::SynTdeSmc(p) => p.switching = switching,
            LawParams::SynTdeNftsmc(p) => p.switching = switching,
            _ => {}
        }
    }
}

/// Where the error velocity ė comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocitySource {
    /// The plant's measured joint velocity (the default; a plant without a velocity
    /// sensor falls back to the backward difference).
    #[default]
    Measured,
    /// The backward difference (q_k − q_(k−1)) / L of measured positions.
    Difference,
}

impl std::str::FromStr for VelocitySource {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "measured" => Ok(VelocitySource::Measured),
            "difference" => Ok(VelocitySource::Difference),
            other => Err(format!(
                "velocity: expected `measured` or `difference`, got `{other}`"
            )),
        }
    }
}

/// Everything a [`crate::Controller`] is built from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// The law and its gains.
    pub law: LawParams,
    /// The control period, which is also the TDE delay L of (16)-(18), in seconds.
    pub period_s: f64,
    /// The synchronization matrix C of (13).
    #[serde(default)]
    pub sync: SyncKind,
    /// Where ė comes from.
    #[serde(default)]
    pub velocity: VelocitySource,
    /// τ(−L), the force taken as applied before t = 0, in N (default: zero).
    #[serde(default)]
    pub preload_n: Option<Vec<f64>>,
}

impl ControllerConfig {
    /// Table 2's preset for `kind` on `n` joints at L = 9.999e-4 s, cyclic C, measured ė.
    pub fn paper(kind: LawKind, n: usize) -> ControllerConfig {
        ControllerConfig {
            law: LawParams::paper_preset(kind, n),
            period_s: PAPER_PERIOD_S,
            sync: SyncKind::Cyclic,
            velocity: VelocitySource::Measured,
            preload_n: None,
        }
    }

    /// Checks every rule for a controller of `n` joints and lists every violation.
    pub fn validate(&self, n: usize) -> Result<(), FieldErrors> {
        let mut errs = Checker {
            n,
            errors: FieldErrors::none(),
        };
        if n < 2 {
            errs.push(
                "n",
                format!("a CKCM controller needs at least 2 joints, got {n}"),
            );
        }
        if !(self.period_s.is_finite() && self.period_s > 0.0) {
            errs.push(
                "period_s",
                format!("must be finite and > 0, got {}", short(self.period_s)),
            );
        }
        if let Some(preload) = &self.preload_n
            && errs.dimension("preload_n", preload)
        {
            for (i, v) in preload.iter().enumerate() {
                if !v.is_finite() {
                    errs.push(
                        format!("preload_n[{i}]"),
                        format!("must be finite, got {}", short(*v)),
                    );
                }
            }
        }
        match &self.law {
            LawParams::Linear(p) | LawParams::TdeLinear(p) => {
                errs.positive("mbar", &p.mbar);
                errs.positive("kp", &p.kp);
                errs.positive("kd", &p.kd);
            }
            LawParams::SynTdeLinear(p) => {
                errs.positive("mbar", &p.mbar);
                errs.positive("kp", &p.kp);
                errs.positive("kd", &p.kd);
                errs.alpha(&p.alpha, self.sync);
            }
            LawParams::SynTdeSmc(p) => {
                errs.positive("mbar", &p.mbar);
                errs.positive("k1", &p.k1);
                errs.positive("ke", &p.ke);
                errs.positive("ksw", &p.ksw);
                errs.alpha(&p.alpha, self.sync);
                errs.switching(p.switching);
            }
            LawParams::SynTdeNftsmc(p) => {
                errs.positive("mbar", &p.mbar);
                errs.exponent(("p1", p.p1), ("q1", p.q1));
                errs.exponent(("p2", p.p2), ("q2", p.q2));
                errs.positive("k1", &p.k1);
                errs.positive("k2", &p.k2);
                errs.positive("k", &p.k);
                errs.positive("ksw", &p.ksw);
                errs.alpha(&p.alpha, self.sync);
                errs.switching(p.switching);
            }
            LawParams::Custom(p) => {
                if let Err(errors) = p.validate() {
                    errs.errors.append(errors.at("law.custom"));
                }
                if n > crate::external::MAX_JOINTS {
                    errs.push(
                        "n",
                        format!(
                            "a custom law runs on at most {} joints, got {n}",
                            crate::external::MAX_JOINTS
                        ),
                    );
                }
            }
        }
        errs.errors.into_result()
    }
}

struct Checker {
    n: usize,
    errors: FieldErrors,
}

impl Checker {
    fn push(&mut self, field: impl Into<String>, rule: impl Into<String>) {
        self.errors.push(field, rule);
    }

    /// Checks the length; returns whether it is right.
    fn dimension(&mut self, field: &str, values: &[f64]) -> bool {
        if values.len() == self.n {
            return true;
        }
        self.push(
            field,
            format!(
                "must have {} entries (one per joint), got {}",
                self.n,
                values.len()
            ),
        );
        false
    }

    fn positive(&mut self, field: &str, values: &[f64]) {
        if !self.dimension(field, values) {
            return;
        }
        for (i, v) in values.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0) {
                self.push(
                    format!("{field}[{i}]"),
                    format!("must be finite and > 0, got {}", short(*v)),
                );
            }
        }
    }

    fn alpha(&mut self, values: &[f64], sync: SyncKind) {
        let before = self.errors.len();
        self.positive("alpha", values);
        if self.errors.len() != before || self.n < 2 {
            return;
        }
        if !coupling_is_positive_definite(values, sync) {
            self.push(
                "alpha",
                format!(
                    "I + αC ({} C) must be positive definite, and is not for α = {values:?}",
                    sync.name()
                ),
            );
        }
    }

    fn exponent(&mut self, (p_name, p): (&str, i64), (q_name, q): (&str, i64)) {
        let mut ok = true;
        for (name, v) in [(p_name, p), (q_name, q)] {
            if v <= 0 || v % 2 == 0 {
                self.push(name, format!("must be a positive odd integer, got {v}"));
                ok = false;
            }
        }
        // In i128, as 2q overflows i64 for q > i64::MAX / 2; and the ratio the law uses,
        // p as f64 / q as f64, must be in range too (it rounds to 1 for huge p and q).
        let gamma = p as f64 / q as f64;
        if ok && !(q < p && i128::from(p) < 2 * i128::from(q) && 1.0 < gamma && gamma < 2.0) {
            self.push(
                format!("{p_name}/{q_name}"),
                format!("must satisfy 1 < {p_name}/{q_name} < 2, got {p}/{q}"),
            );
        }
    }

    fn switching(&mut self, switching: Switching) {
        if let Some(phi) = switching.phi()
            && !(phi.is_finite() && phi > 0.0)
        {
            self.push(
                "switching.phi",
                format!("must be finite and > 0, got {}", short(phi)),
            );
        }
    }
}

/// A number for a message, in short form: as `{}` prints it for ordinary magnitudes
/// (`18`, `0.5`), in exponent form for huge and tiny ones (`1e308`, not 309 digits).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Short(pub f64);

/// `v` in short form, for messages that quote a value (`got {}`).
pub fn short(v: f64) -> Short {
    Short(v)
}

impl fmt::Display for Short {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let magnitude = self.0.abs();
        // The bounds where `{:?}` of an f64 switches to exponent form, too.
        if magnitude.is_finite() && magnitude != 0.0 && !(1e-4..1e16).contains(&magnitude) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// Copies a validated slice into a fixed-size vector.
pub(crate) fn to_vector<const N: usize>(values: &[f64]) -> Vector<N> {
    Vector::<N>::from_column_slice(values)
}

/// I + αC for a validated α (zero α for laws without synchronization).
pub(crate) fn coupling_for<const N: usize>(
    alpha: Option<&[f64]>,
    sync: SyncKind,
) -> (Matrix<N>, Matrix<N>) {
    let c = sync_matrix::<N>(sync);
    let alpha = alpha.map(to_vector::<N>).unwrap_or_else(Vector::<N>::zeros);
    let coupling = coupling_matrix(&alpha, &c);
    debug_assert!(is_positive_definite(&coupling));
    (c, coupling)
}

#[cfg(test)]
mod short_tests {
    use super::short;

    #[test]
    fn numbers_in_messages_are_short() {
        let shown = |v: f64| short(v).to_string();
        assert_eq!(shown(18.0), "18");
        assert_eq!(shown(-0.5), "-0.5");
        assert_eq!(shown(0.0), "0");
        assert_eq!(shown(f64::NAN), "NaN");
        assert_eq!(shown(f64::NEG_INFINITY), "-inf");
        assert_eq!(shown(1e308), "1e308");
        assert_eq!(shown(-2.5e-300), "-2.5e-300");
        assert_eq!(shown(f64::MAX).len(), "1.7976931348623157e308".len());
    }
}
