//! The paper's printed Tables 3-5 (the one copy every comparison reads) and the one
//! renderer that sets measured values beside them, "ours | paper".

use std::fmt::Write as _;

use crate::LawKind;

/// Table 3, AATE per joint, mm.
pub fn printed_aate_mm(kind: LawKind) -> [f64; 2] {
    match kind {
        LawKind::Linear => [0.32, 0.26],
        LawKind::TdeLinear => [0.0197, 0.0192],
        LawKind::SynTdeLinear => [0.0197, 0.0192],
        LawKind::SynTdeSmc => [7.17e-3, 6.95e-3],
        LawKind::SynTdeNftsmc => [4.07e-3, 5.06e-3],
        // Not the paper's: nothing printed.
        LawKind::Custom => [f64::NAN; 2],
    }
}

/// Table 4, AASE per joint, mm (synchronized laws only).
pub fn printed_aase_mm(kind: LawKind) -> Option<[f64; 2]> {
    match kind {
        LawKind::SynTdeLinear => Some([0.0206, 0.0206]),
        LawKind::SynTdeSmc => Some([3.82e-3, 3.82e-3]),
        LawKind::SynTdeNftsmc => Some([2.16e-3, 2.16e-3]),
        LawKind::Linear | LawKind::TdeLinear | LawKind::Custom => None,
    }
}

/// Table 4, AACE per joint, mm (synchronized laws only).
pub fn printed_aace_mm(kind: LawKind) -> Option<[f64; 2]> {
    match kind {
        LawKind::SynTdeLinear => Some([0.028, 0.016]),
        LawKind::SynTdeSmc => Some([1.03e-2, 5.33e-3]),
        LawKind::SynTdeNftsmc => Some([9.07e-3, 4.99e-3]),
        LawKind::Linear | LawKind::TdeLinear | LawKind::Custom => None,
    }
}

/// Table 5, AAEE per joint, N (Syn-TDE-NFTSMC only; the paper prints "Nm" for a
/// prismatic joint's force).
pub fn printed_aaee_n(kind: LawKind) -> Option<[f64; 2]> {
    (kind == LawKind::SynTdeNftsmc).then_some([0.0177, 0.0172])
}

/// One law's measured values for the tables, per joint. An empty slice (or `None` for
/// AAEE) prints as "—".
#[derive(Clone, Copy, Debug)]
pub struct MeasuredTables<'a> {
    /// The law.
    pub kind: LawKind,
    /// AATE, mm.
    pub aate_mm: &'a [f64],
    /// AASE, mm.
    pub aase_mm: &'a [f64],
    /// AACE, mm.
    pub aace_mm: &'a [f64],
    /// AAEE, N.
    pub aaee_n: Option<&'a [f64]>,
}

/// Which value of a law a row shows: the measured one and the printed one, of one joint.
struct Row {
    label: &'static str,
    ours: for<'m> fn(&MeasuredTables<'m>) -> Option<&'m [f64]>,
    paper: fn(LawKind) -> Option<[f64; 2]>,
    joint: usize,
}

fn cell(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_owned(), |v| format!("{v:.3e}"))
}

fn write_table(
    out: &mut String,
    measured: &[MeasuredTables<'_>],
    title: &str,
    kinds: &[LawKind],
    rows: &[Row],
) {
    let _ = writeln!(out, "{title}  (each cell: ours | paper)");
    let _ = write!(out, "{:<12}", "");
    for k in kinds {
        let _ = write!(out, "{:^25}", k.paper_label());
    }
    let _ = writeln!(out);
    for row in rows {
        let _ = write!(out, "{:<12}", row.label);
        for k in kinds {
            let ours = measured
                .iter()
                .find(|m| m.kind == *k)
                .and_then(|m| (row.ours)(m))
                .and_then(|v| v.get(row.joint).copied());
            let paper = (row.paper)(*k).map(|p| p[row.joint]);
            let pair = format!("{:>10} | {:<10}", cell(ours), cell(paper));
            let _ = write!(out, "{pair:^25}");
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(out);
}

fn aate<'m>(m: &MeasuredTables<'m>) -> Option<&'m [f64]> {
    Some(m.aate_mm)
}

fn aase<'m>(m: &MeasuredTables<'m>) -> Option<&'m [f64]> {
    Some(m.aase_mm)
}

fn aace<'m>(m: &MeasuredTables<'m>) -> Option<&'m [f64]> {
    Some(m.aace_mm)
}

fn aaee<'m>(m: &MeasuredTables<'m>) -> Option<&'m [f64]> {
    m.aaee_n
}

fn printed_aate(kind: LawKind) -> Option<[f64; 2]> {
    Some(printed_aate_mm(kind))
}

/// Tables 3-5 as text: a column per law (a law missing from `measured` shows "—" as
/// ours), each cell "ours | paper", for a run of `duration_s` at period `period_s`.
pub fn render_tables(duration_s: f64, period_s: f64, measured: &[MeasuredTables<'_>]) -> String {
    let mut out = String::new();
    write_table(
        &mut out,
        measured,
        &format!("Table 3. AATE, mm ({duration_s} s, L = {period_s} s)"),
        &LawKind::ALL,
        &[
            Row {
                label: "e1 (mm)",
                ours: aate,
                paper: printed_aate,
                joint: 0,
            },
            Row {
                label: "e2 (mm)",
                ours: aate,
                paper: printed_aate,
                joint: 1,
            },
        ],
    );
    write_table(
        &mut out,
        measured,
        "Table 4. AASE and AACE, mm",
        &LawKind::ALL[2..],
        &[
            Row {
                label: "es1 (mm)",
                ours: aase,
                paper: printed_aase_mm,
                joint: 0,
            },
            Row {
                label: "es2 (mm)",
                ours: aase,
                paper: printed_aase_mm,
                joint: 1,
            },
            Row {
                label: "ec1 (mm)",
                ours: aace,
                paper: printed_aace_mm,
                joint: 0,
            },
            Row {
                label: "ec2 (mm)",
                ours: aace,
                paper: printed_aace_mm,
                joint: 1,
            },
        ],
    );
    write_table(
        &mut out,
        measured,
        "Table 5. AAEE, N (the paper gives it for Syn-TDE-NFTSMC only)",
        &LawKind::ALL[1..],
        &[
            Row {
                label: "eest1 (N)",
                ours: aaee,
                paper: printed_aaee_n,
                joint: 0,
            },
            Row {
                label: "eest2 (N)",
                ours: aaee,
                paper: printed_aaee_n,
                joint: 1,
            },
        ],
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_law_has_its_printed_aate_and_only_synchronized_laws_table_4() {
        for k in LawKind::ALL {
            assert!(printed_aate_mm(k).iter().all(|v| *v > 0.0));
            let synced = matches!(
                k,
                LawKind::SynTdeLinear | LawKind::SynTdeSmc | LawKind::SynTdeNftsmc
            );
            assert_eq!(printed_aase_mm(k).is_some(), synced, "{k:?}");
            assert_eq!(printed_aace_mm(k).is_some(), synced, "{k:?}");
        }
        assert_eq!(
            printed_aaee_n(LawKind::SynTdeNftsmc),
            Some([0.0177, 0.0172])
        );
        assert_eq!(printed_aaee_n(LawKind::SynTdeSmc), None);
    }

    #[test]
    fn tables_set_measured_values_beside_printed_ones_and_dash_the_missing() {
        let aate = [1.5e-2, 2.5e-2];
        let measured = [MeasuredTables {
            kind: LawKind::TdeLinear,
            aate_mm: &aate,
            aase_mm: &[],
            aace_mm: &[],
            aaee_n: None,
        }];
        let text = render_tables(20.0, 9.999e-4, &measured);
        assert!(
            text.contains("Table 3. AATE, mm (20 s, L = 0.0009999 s)"),
            "{text}"
        );
        assert!(text.contains("1.500e-2 | 1.970e-2"), "{text}");
        assert!(text.contains("2.500e-2 | 1.920e-2"), "{text}");
        // LINEAR was not measured: its cell is "— | 3.200e-1".
        assert!(text.contains("— | 3.200e-1"), "{text}");
        // NFTSMC's AAEE is printed, ours missing.
        assert!(text.contains("— | 1.770e-2"), "{text}");
        for label in [
            "Table 4",
            "Table 5",
            "Syn-TDE-NFTSMC",
            "eest2 (N)",
            "ec2 (mm)",
        ] {
            assert!(text.contains(label), "{label} missing:\n{text}");
        }
    }
}
