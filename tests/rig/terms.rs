//! A session's terms, as a rig announces them in its WELCOME, are the run's: the rig's
//! force limit (the smaller one applied, the rig's applied force recorded next to the
//! commanded one), its N, its periods, whether it measures velocities; and the
//! recording of a remote run says `remote`, so replay refuses it and checks the file.

use super::*;
use ckcm_recording::RigKind;
use ckcm_recording::replay::replay;

/// The recording of run `run_id` of `daemon`, read back.
fn recording_of(daemon: &Daemon, run_id: &str) -> ckcm_recording::Recording {
    let path = daemon
        .data_dir()
        .join("runs")
        .join(format!("{run_id}.{}", ckcm_recording::FILE_EXTENSION));
    ckcm_recording::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Run `run_id`'s recording exported as CSV, or as JSON Lines.
async fn export(ch: &Channel, run_id: &str, jsonl: bool) -> String {
    let mut client = pb::recording_service_client::RecordingServiceClient::new(ch.clone());
    let mut text = Vec::new();
    if jsonl {
        let mut stream = client
            .export_jsonl(pb::ExportJsonlRequest {
                run_id: run_id.into(),
            })
            .await
            .unwrap()
            .into_inner();
        while let Some(chunk) = stream.message().await.unwrap() {
            text.extend_from_slice(&chunk.data);
        }
    } else {
        let mut stream = client
            .export_csv(pb::ExportCsvRequest {
                run_id: run_id.into(),
            })
            .await
            .unwrap()
            .into_inner();
        while let Some(chunk) = stream.message().await.unwrap() {
            text.extend_from_slice(&chunk.data);
        }
    }
    String::from_utf8(text).unwrap()
}

/// A controller of `spec` on `lab`.
async fn create_controller(ch: &Channel, spec: pb::ControllerSpec) -> pb::Controller {
    pb::controller_service_client::ControllerServiceClient::new(ch.clone())
        .create_controller(pb::CreateControllerRequest {
            rig_id: "lab".into(),
            source: Some(pb::create_controller_request::Source::Spec(spec)),
            preset_switching: None,
        })
        .await
        .expect("the controller is created")
        .into_inner()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_rigs_force_limit_is_the_runs_and_its_applied_force_is_recorded() {
    // The rig clips at 15 N; the daemon's own limit is the default 100 N. The paper's
    // Syn-TDE-NFTSMC run asks for about 26 N at its peak.
    let rig = rig_with(RigOptions {
        force_limit_n: [15.0, 15.0],
        ..RigOptions::default()
    });
    let (daemon, ch) = daemon(
        "rig-force-limit",
        &lab_toml(rig.local_addr(), "lockstep", ""),
    )
    .await;
    let l = grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    assert_eq!(l.rig_force_limit_n, [15.0, 15.0], "{l:?}");
    assert_eq!(
        l.force_limit_n,
        [15.0, 15.0],
        "the smaller of 100 N and the rig's"
    );
    let run = paper(
        &ch,
        "lab",
        pb::Law::SynTdeNftsmc,
        2.0,
        pb::Clock::Accelerated,
    )
    .await
    .unwrap();
    let end = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(end.end_reason(), pb::EndReason::Completed, "{}", end.fault);
    assert!(
        end.saturated_ticks.iter().all(|&n| n > 0),
        "saturation is counted against 15 N: {:?}",
        end.saturated_ticks
    );
    let samples = grpc::recording(&ch, &run.id).await;
    assert_eq!(samples.len(), 2_000);
    let peak = samples
        .iter()
        .flat_map(|s| s.force_n.iter())
        .fold(0.0f64, |m, f| m.max(f.abs()));
    assert_eq!(peak, 15.0, "commanded within the rig's limit, and up to it");
    for s in &samples {
        // The rig applied exactly what was commanded: nothing beyond its limit was asked.
        assert_eq!(s.rig_force_n, s.force_n, "tick {}", s.tick);
    }
    // The exports carry the link: CSV's five more columns, JSON Lines' fields.
    let csv = export(&ch, &run.id, false).await;
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[24..],
        [
            "rtt_s",
            "state_missing",
            "rig_time_s",
            "rig_force1_n",
            "rig_force2_n"
        ]
    );
    for (line, s) in lines.zip(&samples) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), 29, "{line}");
        assert_eq!(cells[26].parse::<f64>().unwrap(), s.rig_time_s.unwrap());
        assert_eq!(cells[27].parse::<f64>().unwrap(), s.rig_force_n[0]);
        assert_eq!(cells[25], if s.state_missing { "1" } else { "0" });
    }
    let jsonl = export(&ch, &run.id, true).await;
    let tick_7: serde_json::Value = jsonl
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .find(|v| v["kind"] == "sample" && v["tick"] == 7)
        .unwrap();
    assert_eq!(tick_7["rig_time_s"].as_f64(), samples[7].rig_time_s);
    assert_eq!(tick_7["state_missing"], false);
    assert_eq!(
        tick_7["rig_force_n"][1].as_f64(),
        Some(samples[7].rig_force_n[1])
    );
    assert_eq!(tick_7["rtt_s"].as_f64(), samples[7].rtt_s);
    // The recording: a remote rig's run with its terms, the limit the run applied.
    let recording = recording_of(&daemon, &run.id);
    let m = &recording.manifest;
    assert_eq!(m.identity.rig_kind, RigKind::Remote);
    assert_eq!(m.recipe.force_limit_n, Some([15.0, 15.0]));
    let terms = m.link.expect("a remote run's terms");
    assert_eq!(terms.rig_force_limit_n, [15.0, 15.0]);
    assert_eq!(terms.max_missed_in_row, 20);
    assert_eq!(terms.period_ns, 999_900, "the preset's period");
    // Replay refuses it (its plant is not in the file) and checks the file.
    let refused = replay(&recording).unwrap_err().to_string();
    assert_eq!(
        refused,
        format!(
            "run `{}` ran on a `remote` rig: only runs on a simulated rig can be re-simulated; its file is intact: 2000 samples, ticks 0-1999 in order, and its end record",
            run.id
        )
    );
    rig.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_welcomes_n_is_applied_on_both_sides() {
    let _realtime = exclusive().await;
    let rig = rig_with(RigOptions {
        max_missed_in_row_cap: 5,
        realtime_priority: 70,
        ..RigOptions::default()
    });
    let (_daemon, ch) = daemon(
        "rig-agreed-n",
        &lab_toml(
            rig.local_addr(),
            "rig_clocked",
            "max_missed_in_row = 20\nlockstep_timeout_ms = 200",
        ),
    )
    .await;
    let l = grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    assert_eq!(
        l.max_missed_in_row,
        Some(5),
        "the rig's N, not the HELLO's 20: {l:?}"
    );
    let run = paper(&ch, "lab", pb::Law::Linear, 10.0, pb::Clock::Realtime)
        .await
        .unwrap();
    grpc::follow_until_tick(&ch, &run.id, 300).await;
    rig.stall_for(Duration::from_millis(1_500));
    let end = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(
        end.end_reason(),
        pb::EndReason::PlantLinkLost,
        "{}",
        end.fault
    );
    assert!(
        end.fault.contains("5 states in a row missing"),
        "the daemon ends the run at the rig's N: {}",
        end.fault
    );
    rig.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_idle_link_handshakes_at_a_period_the_rig_accepts() {
    // The rig takes 2 ms to 10 ms only: the idle HELLO at 1 ms is refused, the next asks
    // for 2 ms.
    let rig = rig_with(RigOptions {
        period_range_ns: [2_000_000, 10_000_000],
        ..RigOptions::default()
    });
    let (_daemon, ch) = daemon(
        "rig-idle-period",
        &lab_toml(rig.local_addr(), "lockstep", "period_range_ms = [0.5, 8.0]"),
    )
    .await;
    let l = grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    assert_eq!(
        (l.period_min_s, l.period_max_s, l.period_s),
        (0.5e-3, 8e-3, 2e-3),
        "{l:?}"
    );
    // The preset's 0.9999 ms: refused by the rig, with its reason; the idle session is
    // opened again at the period the rig took. A 4 ms controller runs.
    let refused = paper(&ch, "lab", pb::Law::Linear, 0.5, pb::Clock::Accelerated)
        .await
        .unwrap_err();
    assert!(
        refused
            .message()
            .contains("period not supported: the HELLO asked for 999900 ns"),
        "{}",
        refused.message()
    );
    let l = grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    assert_eq!(l.period_s, 2e-3, "{l:?}");
    let mut spec = grpc::preset_spec(&ch, "lab", pb::Law::Linear).await;
    spec.period_s = 4e-3;
    let controller = create_controller(&ch, spec).await;
    let run = grpc::start_run(
        &ch,
        grpc::paper_run(&controller.id, 0.5, pb::Clock::Accelerated, 60.0),
    )
    .await
    .unwrap();
    let end = grpc::wait_run(&ch, &run.id).await;
    assert_eq!(end.end_reason(), pb::EndReason::Completed, "{}", end.fault);
    assert_eq!(grpc::rig_link(&ch, "lab").await.period_s, 4e-3);
    // 10 ms is the rig's, but not in the configured range: refused before any HELLO.
    let mut spec = grpc::preset_spec(&ch, "lab", pb::Law::Linear).await;
    spec.period_s = 10e-3;
    let controller = create_controller(&ch, spec).await;
    let refused = grpc::start_run(
        &ch,
        grpc::paper_run(&controller.id, 0.5, pb::Clock::Accelerated, 60.0),
    )
    .await
    .unwrap_err();
    assert!(
        refused.message().contains(
            "the controller's period 10 ms is outside the periods the rig accepts (remote.period_range_ms = [0.5, 8] ms)"
        ),
        "{}",
        refused.message()
    );
    rig.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_rig_without_velocities_is_said_and_recorded_so() {
    let mut sim = ckcm_plant_sim::SimConfig::default();
    sim.sensor.measures_velocity = false;
    let blind = rig_with(RigOptions {
        sim,
        ..RigOptions::default()
    });
    let (lab, ch) = daemon(
        "rig-no-velocity",
        &lab_toml(blind.local_addr(), "lockstep", ""),
    )
    .await;
    let l = grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    assert_eq!(
        (l.measures_velocity, l.velocity_source.as_str()),
        (Some(false), "difference"),
        "{l:?}"
    );
    let run = paper(&ch, "lab", pb::Law::Linear, 0.2, pb::Clock::Accelerated)
        .await
        .unwrap();
    grpc::wait_run(&ch, &run.id).await;
    let m = recording_of(&lab, &run.id).manifest;
    let terms = m.link.expect("terms");
    assert!(!terms.rig_measures_velocity);
    assert_eq!(
        terms.velocity_source,
        ckcm_control::params::VelocitySource::Difference
    );
    assert!(
        !m.recipe.plant.sensor.measures_velocity,
        "the manifest's sensor is the rig's"
    );
    blind.stop();

    // A rig that measures them: `measured`.
    let rig = rig();
    let (_daemon, ch) = daemon("rig-velocity", &lab_toml(rig.local_addr(), "lockstep", "")).await;
    let l = grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    assert_eq!(
        (l.measures_velocity, l.velocity_source.as_str()),
        (Some(true), "measured")
    );
    rig.stop();
}
