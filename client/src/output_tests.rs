//! Tests of the CLI's output formatting.

use super::*;

#[test]
fn enum_values_are_named_as_the_proto_does() {
    assert_eq!(law_name(pb::Law::SynTdeSmc as i32), "LAW_SYN_TDE_SMC");
    assert_eq!(law_name(99), "UNKNOWN");
    assert_eq!(law_label(pb::Law::SynTdeNftsmc as i32), "Syn-TDE-NFTSMC");
    assert_eq!(law_label(99), "UNKNOWN");
    assert_eq!(clause(", running ", "run-3"), ", running run-3");
    assert_eq!(clause(", running ", ""), "");
    let state = pb::RunState::Ended as i32;
    assert_eq!(
        short_name(state, pb::RunState::as_str_name, "RUN_STATE_"),
        "ended"
    );
    let kind = pb::RigKind::Simulated as i32;
    assert_eq!(
        short_name(kind, pb::RigKind::as_str_name, "RIG_KIND_"),
        "simulated"
    );
}

#[test]
fn tables_align_their_columns() {
    let text = table(
        &["A", "LONG"],
        &[
            vec!["wide cell".into(), "x".into()],
            vec!["b".into(), String::new()],
        ],
    );
    assert_eq!(text, "A          LONG\nwide cell  x\nb\n");
}
