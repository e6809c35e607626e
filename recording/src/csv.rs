//! A recording's samples as CSV text: the header and one line per sample. A run on a
//! remote rig has five more columns, its link per tick.

use ckcm_control::Vector;
use ckcm_engine::Sample;

/// The CSV header of [`csv_line`] for a run on the simulated rig.
pub const CSV_HEADER: &str = "tick,t_s,q_d1_m,q_d2_m,q1_m,q2_m,e1_m,e2_m,e_s1_m,e_s2_m,e_c1_m,e_c2_m,s1,s2,force1_n,force2_n,h_hat1_n,h_hat2_n,estimation_error1_n,estimation_error2_n,x_m,y_m,x_d_m,y_d_m\n";

/// The CSV header of a run on a remote rig: [`CSV_HEADER`] and the link's columns.
pub const CSV_REMOTE_HEADER: &str = "tick,t_s,q_d1_m,q_d2_m,q1_m,q2_m,e1_m,e2_m,e_s1_m,e_s2_m,e_c1_m,e_c2_m,s1,s2,force1_n,force2_n,h_hat1_n,h_hat2_n,estimation_error1_n,estimation_error2_n,x_m,y_m,x_d_m,y_d_m,rtt_s,state_missing,rig_time_s,rig_force1_n,rig_force2_n\n";

/// The CSV header of a run on a rig of `kind`.
pub fn csv_header(kind: crate::RigKind) -> &'static str {
    match kind {
        crate::RigKind::Simulated => CSV_HEADER,
        crate::RigKind::Remote => CSV_REMOTE_HEADER,
    }
}

/// One CSV line (empty cells where a law has no s, Ĥ or estimation error). A remote
/// rig's tick (one with a link) adds `rtt_s` (empty without a new echo),
/// `state_missing` (1 or 0), `rig_time_s` and the rig's applied force.
pub fn csv_line(s: &Sample<2>) -> String {
    use std::fmt::Write as _;
    fn pair(out: &mut String, v: Option<&Vector<2>>) {
        match v {
            Some(v) => {
                let _ = write!(out, ",{},{}", v[0], v[1]);
            }
            None => out.push_str(",,"),
        }
    }
    let mut out = String::with_capacity(320);
    let _ = write!(out, "{},{}", s.tick, s.t_s);
    for v in [&s.q_d, &s.q, &s.e, &s.e_s, &s.e_c] {
        pair(&mut out, Some(v));
    }
    pair(&mut out, s.s.as_ref());
    pair(&mut out, Some(&s.force));
    pair(&mut out, s.h_hat.as_ref());
    pair(&mut out, s.estimation_error.as_ref());
    pair(&mut out, Some(&s.x));
    pair(&mut out, Some(&s.x_d));
    if let Some(l) = s.link {
        if l.rtt_s.is_nan() {
            out.push(',');
        } else {
            let _ = write!(out, ",{}", l.rtt_s);
        }
        let _ = write!(
            out,
            ",{},{},{},{}",
            u8::from(l.state_missing),
            l.rig_time_s,
            l.rig_force_n[0],
            l.rig_force_n[1]
        );
    }
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use ckcm_control::LawKind;
    use ckcm_engine::reproduction::{PaperOptions, paper_engine};

    #[test]
    fn csv_leaves_cells_empty_for_missing_signals() {
        let mut engine = paper_engine(
            LawKind::Linear,
            &PaperOptions {
                duration_s: 0.01,
                ..PaperOptions::default()
            },
        )
        .unwrap();
        let line = csv_line(&engine.step().unwrap());
        let cells: Vec<&str> = line.trim_end().split(',').collect();
        assert_eq!(cells.len(), 24);
        assert_eq!(
            CSV_HEADER.trim_end().split(',').count(),
            24,
            "one header per cell"
        );
        // s, Ĥ and H − Ĥ are empty for LINEAR; the force is not.
        assert_eq!(&cells[12..14], ["", ""]);
        assert!(!cells[14].is_empty());
        assert_eq!(&cells[16..20], ["", "", "", ""]);
        assert_eq!(cells[0], "0");
    }

    #[test]
    fn csv_carries_a_remote_rigs_link() {
        let mut engine = paper_engine(
            LawKind::Linear,
            &PaperOptions {
                duration_s: 0.01,
                ..PaperOptions::default()
            },
        )
        .unwrap();
        let mut sample = engine.step().unwrap();
        sample.link = Some(ckcm_plant_interface::LinkTick {
            rtt_s: 0.000125,
            state_missing: true,
            rig_time_s: 3.5,
            rig_force_n: [15.0, -15.0],
        });
        let line = csv_line(&sample);
        let cells: Vec<&str> = line.trim_end().split(',').collect();
        assert_eq!(cells.len(), 29);
        assert_eq!(
            csv_header(crate::RigKind::Remote)
                .trim_end()
                .split(',')
                .count(),
            29,
            "one header per cell"
        );
        assert!(CSV_REMOTE_HEADER.starts_with(CSV_HEADER.trim_end()));
        assert_eq!(&cells[24..29], ["0.000125", "1", "3.5", "15", "-15"]);
        sample.link.as_mut().unwrap().rtt_s = f64::NAN;
        let line = csv_line(&sample);
        let cells: Vec<&str> = line.trim_end().split(',').collect();
        assert_eq!(cells[24], "", "no new echo: no round trip");
    }
}
