//! deploy/grafana/ckcm.json against the daemon: it parses as a dashboard, every PromQL
//! query in it (panels and variables) names at least one series and only series that a
//! live daemon with a simulated and a remote rig exports, and every query parses as
//! PromQL (`promtool check rules` on them as recording rules, Grafana's variables
//! filled in).

use std::collections::BTreeSet;
use std::io::Write as _;
use std::process::Command;

use ckcm_proto::v1 as pb;
use ckcm_testkit::exposition::scrape;
use ckcm_testkit::{ScratchDir, grpc};
use serde_json::Value;

use super::{daemon, start, until_ended};

const DASHBOARD: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/grafana/ckcm.json");

/// Every PromQL query of the dashboard: panel targets (rows' nested panels too) and
/// query variables.
fn queries(dashboard: &Value) -> Vec<String> {
    fn panels(list: &Value, out: &mut Vec<String>) {
        for panel in list.as_array().into_iter().flatten() {
            for target in panel["targets"].as_array().into_iter().flatten() {
                out.push(
                    target["expr"]
                        .as_str()
                        .expect("a target has an expr")
                        .to_owned(),
                );
            }
            panels(&panel["panels"], out);
        }
    }
    let mut out = Vec::new();
    panels(&dashboard["panels"], &mut out);
    for variable in dashboard["templating"]["list"].as_array().unwrap() {
        if variable["type"] == "query" {
            let query = &variable["query"];
            let text = query["query"].as_str().or(query.as_str()).unwrap();
            out.push(text.to_owned());
        }
    }
    out
}

/// The metric names a query reads: identifiers starting `ckcm_`, outside quotes.
fn metric_names(query: &str) -> BTreeSet<String> {
    let mut names = BTreeSet::new();
    let mut chars = query.chars().peekable();
    let mut word = String::new();
    let mut quote = None;
    while let Some(c) = chars.next() {
        if let Some(q) = quote {
            if c == '\\' {
                chars.next();
            } else if c == q {
                quote = None;
            }
            continue;
        }
        if c.is_ascii_alphanumeric() || c == '_' || c == ':' {
            word.push(c);
            continue;
        }
        if word.starts_with("ckcm_") {
            names.insert(std::mem::take(&mut word));
        }
        word.clear();
        if c == '"' || c == '\'' || c == '`' {
            quote = Some(c);
        }
    }
    if word.starts_with("ckcm_") {
        names.insert(word);
    }
    names
}

#[test]
fn names_are_read_outside_quotes() {
    assert_eq!(
        metric_names("rate(ckcm_a_total{rig=~\"ckcm_not\"}[1m]) / ckcm_b"),
        BTreeSet::from(["ckcm_a_total".to_owned(), "ckcm_b".to_owned()])
    );
}

#[tokio::test]
async fn every_dashboard_query_parses_and_names_only_exported_series() {
    let text = std::fs::read_to_string(DASHBOARD).unwrap();
    let dashboard: Value = serde_json::from_str(&text).expect("the dashboard is JSON");
    assert!(dashboard["title"].as_str().is_some_and(|t| !t.is_empty()));
    assert!(dashboard["panels"].as_array().is_some_and(|p| p.len() > 10));
    let queries = queries(&dashboard);
    assert!(queries.len() > 20, "{queries:?}");

    // A simulated and a remote rig (its link idle: no rig answers), a run, calls.
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let lab = format!(
        "[rigs.lab]\nkind = \"remote\"\n[rigs.lab.remote]\naddress = \"{port}\"\nmode = \"lockstep\"\n"
    );
    let (_daemon, ch, metrics) = daemon("metrics-dashboard", &lab).await;
    let run = start(&ch, "sim0", 0.2, pb::Clock::Accelerated).await;
    grpc::wait_run(&ch, &run.id).await;
    until_ended(metrics, "sim0", 1.0).await;
    let exposition = scrape(metrics).await;
    let exported = exposition.names();

    for query in &queries {
        let names = metric_names(query);
        assert!(!names.is_empty(), "names no ckcm series: {query}");
        for name in &names {
            assert!(
                exported.contains(name.as_str()),
                "{name} (in {query}) is not exported; the daemon exports {exported:#?}"
            );
        }
    }

    // Each as a recording rule, Grafana's variables as Grafana fills them in.
    let mut rules = String::from("groups:\n  - name: dashboard\n    rules:\n");
    for (i, query) in queries.iter().enumerate() {
        // A variable's `label_values(SERIES, label)` is Grafana's, not PromQL: its series.
        let promql = match query.strip_prefix("label_values(") {
            Some(rest) => rest.split(',').next().unwrap().trim(),
            None => query.as_str(),
        };
        let filled = promql
            .replace("$__rate_interval", "1m")
            .replace("$__range", "1h")
            .replace("$rig", ".*");
        let quoted = serde_json::to_string(&filled).unwrap();
        rules.push_str(&format!(
            "      - record: dashboard:query_{i}\n        expr: {quoted}\n"
        ));
    }
    let dir = ScratchDir::new("metrics-dashboard-rules");
    let file = dir.path().join("rules.yml");
    std::fs::File::create(&file)
        .unwrap()
        .write_all(rules.as_bytes())
        .unwrap();
    let out = Command::new(crate::prometheus_tool("promtool"))
        .args(["check", "rules"])
        .arg(&file)
        .output()
        .expect("promtool runs (`scripts/test --setup-only` installs it)");
    assert!(
        out.status.success(),
        "promtool check rules:\n{}{}\n{rules}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
