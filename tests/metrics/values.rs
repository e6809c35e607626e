//! The exposition's values against what the daemon did: an accelerated run and failing
//! calls counted exactly, a REALTIME run's every tick in the period-error histogram,
//! the gauges while a run goes, counters that never go down across runs, e-stops,
//! latches and heartbeat losses, and calls the auth layer refuses.

use ckcm_proto::v1 as pb;
use ckcm_testkit::exposition::{Exposition, scrape, scrape_until};
use ckcm_testkit::{Setup, grpc};
use tonic::Code;

use super::{SAMPLED_WITHIN, daemon, exclusive, handled, of_rig, start, until_ended};

const RUN: &str = "ckcm.v1.RunService";

#[tokio::test]
async fn an_accelerated_run_and_failing_calls_are_counted_exactly() {
    let (_daemon, ch, metrics) = daemon("metrics-exact", "").await;
    let before = scrape(metrics).await;
    assert_eq!(of_rig(&before, "ckcm_runs_started_total", "sim0"), 0.0);
    assert_eq!(
        of_rig(&before, "ckcm_loop_period_error_seconds_count", "sim0"),
        0.0
    );

    let run = start(&ch, "sim0", 1.0, pb::Clock::Accelerated).await;
    let ended = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(ended.end_reason(), pb::EndReason::Completed);
    for _ in 0..2 {
        let missing = grpc::get_run(&ch, "run-that-does-not-exist").await;
        assert_eq!(missing.unwrap_err().code(), Code::NotFound);
    }
    let controller = grpc::create_preset(&ch, "sim0", pb::Law::Linear).await;
    let bad = grpc::start_run(
        &ch,
        grpc::paper_run(&controller.id, -1.0, pb::Clock::Accelerated, 60.0),
    )
    .await;
    assert_eq!(bad.unwrap_err().code(), Code::InvalidArgument);
    // A path no service serves: labelled `unknown`, whatever the client sends.
    let mut raw = tonic::client::Grpc::new(ch.clone());
    raw.ready().await.unwrap();
    let codec = tonic_prost::ProstCodec::<(), ()>::default();
    let path = tonic::codegen::http::uri::PathAndQuery::from_static("/ckcm.v1.RunService/Nope");
    let unknown = raw.unary(tonic::Request::new(()), path, codec).await;
    assert_eq!(unknown.unwrap_err().code(), Code::Unimplemented);

    let e = until_ended(metrics, "sim0", 1.0).await;
    // The run.
    assert_eq!(of_rig(&e, "ckcm_runs_started_total", "sim0"), 1.0);
    assert_eq!(
        e.get(
            "ckcm_runs_ended_total",
            &[("rig", "sim0"), ("reason", "completed")]
        ),
        1.0
    );
    // Every end reason but INTERRUPTED (a run state found at start, never counted).
    assert_eq!(e.all("ckcm_runs_ended_total").count(), 16, "every reason");
    assert_eq!(of_rig(&e, "ckcm_runs_active", "sim0"), 0.0);
    assert_eq!(
        e.get("ckcm_rig_state", &[("rig", "sim0"), ("state", "idle")]),
        1.0
    );
    assert_eq!(of_rig(&e, "ckcm_rig_latches_total", "sim0"), 0.0);
    // ACCELERATED ticks have no deadline: nothing in the loop histogram.
    assert_eq!(
        of_rig(&e, "ckcm_loop_period_error_seconds_count", "sim0"),
        0.0
    );
    assert_eq!(
        of_rig(&e, "ckcm_recording_bytes_total", "sim0"),
        ended.recording_bytes as f64
    );
    assert!(ended.recording_bytes > 0);
    assert_eq!(of_rig(&e, "ckcm_recording_failures_total", "sim0"), 0.0);
    assert_eq!(
        of_rig(&e, "ckcm_telemetry_dropped_samples_total", "sim0"),
        0.0
    );
    // The calls, by method and code.
    assert_eq!(handled(&e, RUN, "StartRun", "OK"), 1.0);
    assert_eq!(handled(&e, RUN, "StartRun", "INVALID_ARGUMENT"), 1.0);
    assert_eq!(handled(&e, RUN, "GetRun", "NOT_FOUND"), 2.0);
    assert_eq!(handled(&e, RUN, "GetRun", "OK"), 0.0);
    assert_eq!(handled(&e, RUN, "WaitRun", "OK"), 1.0);
    assert_eq!(
        handled(&e, "ckcm.v1.ControllerService", "CreateController", "OK"),
        2.0
    );
    assert_eq!(handled(&e, "unknown", "unknown", "UNIMPLEMENTED"), 1.0);
    let started = |method| {
        e.get(
            "ckcm_rpc_started_total",
            &[("service", RUN), ("method", method)],
        )
    };
    assert_eq!(started("StartRun"), 2.0);
    assert_eq!(started("GetRun"), 2.0);
    let durations = e.get(
        "ckcm_rpc_duration_seconds_count",
        &[
            ("service", RUN),
            ("method", "GetRun"),
            ("code", "NOT_FOUND"),
        ],
    );
    assert_eq!(durations, 2.0);
    let took = e.get(
        "ckcm_rpc_duration_seconds_sum",
        &[
            ("service", RUN),
            ("method", "GetRun"),
            ("code", "NOT_FOUND"),
        ],
    );
    assert!(took > 0.0 && took.is_finite(), "{took}");
    // WaitRun lasted as long as the run, at least: its duration is the call's life.
    let wait = e.get(
        "ckcm_rpc_duration_seconds_sum",
        &[("service", RUN), ("method", "WaitRun"), ("code", "OK")],
    );
    assert!(wait > took / 2.0, "WaitRun {wait} s, two GetRuns {took} s");
}

/// The `le` bucket counts of one histogram, cumulative, in the exposition's order.
fn buckets(e: &Exposition, name: &str, rig: &str) -> Vec<(f64, f64)> {
    e.all(name)
        .filter(|s| s.labels["rig"] == rig)
        .map(|s| {
            let le = match s.labels["le"].as_str() {
                "+Inf" => f64::INFINITY,
                v => v.parse().unwrap(),
            };
            (le, s.value)
        })
        .collect()
}

#[tokio::test]
async fn a_realtime_run_counts_every_tick_once_in_the_period_error_histogram() {
    let _one = exclusive().await;
    let (_daemon, ch, metrics) = daemon("metrics-realtime", "").await;
    let run = start(&ch, "sim0", 0.5, pb::Clock::Realtime).await;
    let ended = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(ended.end_reason(), pb::EndReason::Completed, "{ended:?}");
    let timing = ended.timing.expect("a REALTIME run has timing");
    let e = until_ended(metrics, "sim0", 1.0).await;

    let count = of_rig(&e, "ckcm_loop_period_error_seconds_count", "sim0");
    assert_eq!(count, timing.samples as f64);
    assert_eq!(count, ended.ticks_done as f64);
    assert_eq!(ended.ticks_done, 500);
    let cumulative = buckets(&e, "ckcm_loop_period_error_seconds_bucket", "sim0");
    assert_eq!(cumulative.len(), 16);
    assert!(
        cumulative
            .windows(2)
            .all(|w| w[0].0 < w[1].0 && w[0].1 <= w[1].1)
    );
    assert_eq!(cumulative.last().unwrap(), &(f64::INFINITY, count));
    // The loop's own p99 (its hdrhistogram, 1 % resolution) lies in or below the bucket
    // where 99 % of the ticks are counted: two independent counts of the same ticks.
    let p99 = timing.period_error_p99_s;
    let rank = (0.99 * count).ceil();
    let (first_le, _) = *cumulative.iter().find(|(_, c)| *c >= rank).unwrap();
    assert!(
        p99 <= first_le * 1.01,
        "p99 {p99} s above the bucket le={first_le} holding 99 % ({cumulative:?})"
    );
    let sum = of_rig(&e, "ckcm_loop_period_error_seconds_sum", "sim0");
    assert!(
        sum > 0.0 && sum / count <= timing.period_error_max_s,
        "{sum}"
    );
    assert_eq!(
        of_rig(&e, "ckcm_loop_overruns_total", "sim0"),
        timing.overruns as f64
    );
    assert_eq!(
        of_rig(&e, "ckcm_loop_missed_ticks_total", "sim0"),
        timing.missed_ticks as f64
    );
}

/// Every counter and histogram series of `e` (by name and labels).
fn monotonic_series(e: &Exposition) -> Vec<(String, String, f64)> {
    e.series
        .iter()
        .filter(|s| {
            e.types.iter().any(|(family, kind)| {
                (kind == "counter" && s.name == *family)
                    || (kind == "histogram" && s.name.starts_with(family.as_str()))
            })
        })
        .map(|s| (s.name.clone(), format!("{:?}", s.labels), s.value))
        .collect()
}

#[tokio::test]
async fn gauges_show_a_going_run_and_no_counter_goes_down_across_runs() {
    let _one = exclusive().await;
    let (_daemon, ch, metrics) = daemon("metrics-going", "").await;
    let run = start(&ch, "sim0", 3.0, pb::Clock::Realtime).await;
    // A live subscriber, reading.
    let mut follow = grpc::follow_until_tick(&ch, &run.id, 10).await;
    let reader = tokio::spawn(async move { while let Ok(Some(_)) = follow.message().await {} });
    let during = scrape_until(
        metrics,
        "the run going with its subscriber",
        SAMPLED_WITHIN,
        |e| {
            of_rig(e, "ckcm_runs_active", "sim0") == 1.0
                && of_rig(e, "ckcm_telemetry_subscribers", "sim0") == 1.0
                && of_rig(e, "ckcm_run_ticks_done", "sim0") > 0.0
        },
    )
    .await;
    assert_eq!(
        during.get("ckcm_rig_state", &[("rig", "sim0"), ("state", "running")]),
        1.0
    );
    assert_eq!(of_rig(&during, "ckcm_run_ticks_planned", "sim0"), 3000.0);
    assert!(of_rig(&during, "ckcm_loop_period_error_seconds_count", "sim0") > 0.0);
    assert!(of_rig(&during, "ckcm_recording_bytes_total", "sim0") > 0.0);

    // Scrape through this run's end and a second run: nothing counted ever goes down.
    let mut last = monotonic_series(&during);
    let mut check = |e: &Exposition| {
        let now = monotonic_series(e);
        for (name, labels, before) in &last {
            let after = now
                .iter()
                .find(|(n, l, _)| n == name && l == labels)
                .map(|(_, _, v)| *v)
                .unwrap_or_else(|| panic!("{name} {labels} disappeared"));
            assert!(
                after >= *before,
                "{name} {labels} went from {before} to {after}"
            );
        }
        last = now;
    };
    let mut second = None;
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    loop {
        assert!(
            std::time::Instant::now() < deadline,
            "two runs not ended in 60 s"
        );
        let e = scrape(metrics).await;
        check(&e);
        let completed = e.get(
            "ckcm_runs_ended_total",
            &[("rig", "sim0"), ("reason", "completed")],
        );
        if completed == 1.0 && second.is_none() {
            second = Some(start(&ch, "sim0", 0.3, pb::Clock::Realtime).await);
        }
        if completed == 2.0 {
            assert_eq!(of_rig(&e, "ckcm_runs_started_total", "sim0"), 2.0);
            assert_eq!(of_rig(&e, "ckcm_runs_active", "sim0"), 0.0);
            assert_eq!(of_rig(&e, "ckcm_telemetry_subscribers", "sim0"), 0.0);
            let first = grpc::get_run(&ch, &run.id).await.unwrap();
            let second = grpc::get_run(&ch, &second.unwrap().id).await.unwrap();
            let ticks = first.timing.unwrap().samples + second.timing.unwrap().samples;
            assert_eq!(
                of_rig(&e, "ckcm_loop_period_error_seconds_count", "sim0"),
                ticks as f64,
                "both runs' ticks, once each"
            );
            assert_eq!(
                of_rig(&e, "ckcm_recording_bytes_total", "sim0"),
                (first.recording_bytes + second.recording_bytes) as f64
            );
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
    reader.await.unwrap();
}

#[tokio::test]
async fn estops_latches_and_heartbeat_losses_are_counted_and_cleared_by_a_reset() {
    let _one = exclusive().await;
    let (_daemon, ch, metrics) = daemon("metrics-safety", "").await;
    let run = start(&ch, "sim0", 30.0, pb::Clock::Realtime).await;
    grpc::follow_until_tick(&ch, &run.id, 50).await;
    grpc::e_stop(&ch, "sim0", "metrics-test").await.unwrap();
    // A second press while latched is not a second latch.
    grpc::e_stop(&ch, "sim0", "metrics-test").await.unwrap();
    let ended = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(ended.end_reason(), pb::EndReason::Estop);
    let e = until_ended(metrics, "sim0", 1.0).await;
    assert_eq!(
        e.get(
            "ckcm_runs_ended_total",
            &[("rig", "sim0"), ("reason", "estop")]
        ),
        1.0
    );
    assert_eq!(of_rig(&e, "ckcm_rig_estops_total", "sim0"), 1.0);
    assert_eq!(of_rig(&e, "ckcm_rig_latches_total", "sim0"), 1.0);
    assert_eq!(of_rig(&e, "ckcm_rig_estop_latched", "sim0"), 1.0);
    assert_eq!(
        e.get("ckcm_rig_state", &[("rig", "sim0"), ("state", "estopped")]),
        1.0
    );

    grpc::reset_rig(&ch, "sim0", "metrics-test").await.unwrap();
    // A REALTIME run whose client never beats its 50 ms heartbeat.
    let controller = grpc::create_preset(&ch, "sim0", pb::Law::SynTdeNftsmc).await;
    let lost = grpc::start_run(
        &ch,
        grpc::paper_run(&controller.id, 30.0, pb::Clock::Realtime, 0.05),
    )
    .await
    .unwrap();
    let lost = grpc::wait_run(&ch, &lost.id).await;
    assert_eq!(lost.end_reason(), pb::EndReason::HeartbeatLost);
    let e = until_ended(metrics, "sim0", 2.0).await;
    assert_eq!(of_rig(&e, "ckcm_heartbeat_losses_total", "sim0"), 1.0);
    assert_eq!(of_rig(&e, "ckcm_rig_latches_total", "sim0"), 2.0);
    assert_eq!(of_rig(&e, "ckcm_rig_estop_latched", "sim0"), 0.0, "reset");
    assert_eq!(of_rig(&e, "ckcm_rig_fault_latched", "sim0"), 1.0);
    assert_eq!(
        e.get("ckcm_rig_state", &[("rig", "sim0"), ("state", "faulted")]),
        1.0
    );
    grpc::reset_rig(&ch, "sim0", "metrics-test").await.unwrap();
    let e = scrape_until(metrics, "the reset seen", SAMPLED_WITHIN, |e| {
        of_rig(e, "ckcm_rig_fault_latched", "sim0") == 0.0
    })
    .await;
    assert_eq!(
        e.get("ckcm_rig_state", &[("rig", "sim0"), ("state", "idle")]),
        1.0
    );
    assert_eq!(
        of_rig(&e, "ckcm_rig_estops_total", "sim0"),
        1.0,
        "a counter"
    );
}

#[tokio::test]
async fn calls_the_auth_layer_refuses_are_counted_by_their_code() {
    let toml = "[[auth.tokens]]\nname = \"alice\"\nrole = \"operator\"\ntoken = \"operator-token-0123456789abcdef\"\n";
    // Readiness is the open health service: no token needed.
    let daemon = Setup::new("metrics-auth").toml(toml).start().await;
    let ch = daemon.channel().await;
    let metrics = daemon.metrics_addr().unwrap();
    for _ in 0..3 {
        let refused = grpc::get_rig(&ch, "sim0").await.unwrap_err();
        assert_eq!(refused.code(), Code::Unauthenticated);
    }
    let e = scrape(metrics).await;
    assert_eq!(
        super::handled(&e, "ckcm.v1.RigService", "GetRig", "UNAUTHENTICATED"),
        3.0
    );
    assert_eq!(
        super::handled(&e, "ckcm.v1.RigService", "GetRig", "OK"),
        0.0
    );
}

#[tokio::test]
async fn a_remote_rigs_link_counts_are_its_runs_counts() {
    use ckcm_plant_sim::rig::{RigOptions, RigServer};
    let rig = RigServer::bind("127.0.0.1:0".parse().unwrap(), RigOptions::default())
        .expect("bind the rig")
        .spawn();
    let lab = format!(
        "[rigs.lab]\nkind = \"remote\"\n[rigs.lab.remote]\naddress = \"{}\"\nmode = \"lockstep\"\n",
        rig.local_addr()
    );
    let (_daemon, ch, metrics) = daemon("metrics-link", &lab).await;
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    let e = scrape_until(metrics, "the link connected", SAMPLED_WITHIN, |e| {
        e.value("ckcm_link_state", &[("rig", "lab"), ("state", "connected")]) == Some(1.0)
    })
    .await;
    assert!(of_rig(&e, "ckcm_link_sessions_total", "lab") >= 1.0);
    assert!(
        of_rig(&e, "ckcm_link_rtt_p50_seconds", "lab").is_nan(),
        "no run yet"
    );
    assert!(
        e.value("ckcm_link_state", &[("rig", "sim0")]).is_none(),
        "simulated"
    );

    let mut links = Vec::new();
    for _ in 0..2 {
        let run = start(&ch, "lab", 0.3, pb::Clock::Accelerated).await;
        let ended = grpc::wait_run(&ch, &run.id).await;
        assert_eq!(ended.end_reason(), pb::EndReason::Completed, "{ended:?}");
        links.push(ended.link.expect("a remote run has link statistics"));
        grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    }
    let e = until_ended(metrics, "lab", 2.0).await;
    let sum = |f: fn(&pb::RunLink) -> u64| links.iter().map(f).sum::<u64>() as f64;
    assert_eq!(
        of_rig(&e, "ckcm_link_states_received_total", "lab"),
        sum(|l| l.states_received)
    );
    assert!(sum(|l| l.states_received) >= 600.0);
    assert_eq!(
        of_rig(&e, "ckcm_link_missing_states_total", "lab"),
        sum(|l| l.missing_states)
    );
    assert_eq!(of_rig(&e, "ckcm_link_lost_total", "lab"), sum(|l| l.lost));
    assert_eq!(
        of_rig(&e, "ckcm_link_resent_commands_total", "lab"),
        sum(|l| l.resent_commands)
    );
    // The gauges are the last run's.
    let last = links.last().unwrap();
    assert_eq!(
        of_rig(&e, "ckcm_link_rtt_p99_seconds", "lab"),
        last.rtt_p99_s
    );
    assert_eq!(
        of_rig(&e, "ckcm_link_rtt_max_seconds", "lab"),
        last.rtt_max_s
    );
    assert!(last.rtt_p50_s > 0.0 && last.rtt_p50_s < 0.1, "{last:?}");
}
