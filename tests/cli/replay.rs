//! `ckcmctl replay`: an ACCELERATED run with three updates of different laws (made
//! through the API) replays bit for bit from the daemon and from `--file`; the same file
//! with its first update moved by one tick is a mismatch at that tick (exit 1).

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_recording::Event;
use ckcm_testkit::grpc;

use crate::{ctl, failing, json, start};

/// Starts a 3 s ACCELERATED run (2,000 RK4 substeps a tick, so it lasts long enough) of
/// Syn-TDE-NFTSMC and switches it to TDE-LINEAR, Syn-TDE-SMC and Syn-TDE-LINEAR gains
/// while it runs; returns the run id and the three effective ticks once it has ended.
async fn run_with_three_updates(url: &str) -> (String, Vec<u64>) {
    let channel = tonic::transport::Channel::from_shared(url.to_owned())
        .unwrap()
        .connect()
        .await
        .unwrap();
    let controller = grpc::create_preset(&channel, "sim0", grpc::law(LawKind::SynTdeNftsmc)).await;
    let mut specs = Vec::new();
    for kind in [
        LawKind::TdeLinear,
        LawKind::SynTdeSmc,
        LawKind::SynTdeLinear,
    ] {
        specs.push(grpc::preset_spec(&channel, "sim0", grpc::law(kind)).await);
    }
    let mut start = grpc::paper_run(&controller.id, 3.0, pb::Clock::Accelerated, 60.0);
    start.simulation = Some(pb::SimulationOptions {
        substeps: 2000,
        ..Default::default()
    });
    let run = grpc::start_run(&channel, start).await.unwrap();
    let mut ticks = Vec::new();
    for spec in specs {
        let reply = grpc::update_controller(&channel, None, &controller.id, spec)
            .await
            .unwrap();
        assert!(reply.applied_to_run);
        ticks.push(reply.effective_tick);
    }
    let ended = grpc::wait_run(&channel, &run.id).await;
    assert_eq!(ended.updates, 3);
    (run.id, ticks)
}

#[test]
fn replay_reproduces_a_run_with_three_updates_and_names_a_tampered_tick() {
    let d = start("replay");
    let url = d.url();
    let (run, ticks) = tokio::runtime::Runtime::new()
        .unwrap()
        .block_on(run_with_three_updates(&url));

    let out = ctl(&url, &["replay", &run]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    assert_eq!(
        stdout.trim(),
        format!("replay {run}: 3000 samples, all match")
    );
    let report = json(&url, &["replay", &run]);
    assert_eq!(report["match"], true);
    assert_eq!(
        (report["samples"].as_u64(), report["updates"].as_u64()),
        (Some(3000), Some(3))
    );
    assert_eq!(report["mismatch"], serde_json::Value::Null);

    // The downloaded file replays the same, with no daemon involved.
    let dir = d.dir().join("replay-files");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("run.mcap");
    let file_arg = file.to_str().unwrap();
    assert!(
        ctl(&url, &["recordings", "download", &run, "--out", file_arg])
            .status
            .success()
    );
    let offline = ctl("http://127.0.0.1:9", &["replay", &run, "--file", file_arg]);
    assert_eq!(offline.status.code(), Some(0));
    assert_eq!(offline.stdout, out.stdout);
    let stderr = failing(&url, &["replay", "run-999", "--file", file_arg], 1);
    assert!(
        stderr.contains(&format!("holds run `{run}`, not `run-999`")),
        "{stderr}"
    );

    // The last update moved one tick later: the samples differ from its recorded tick
    // (the last: on a loaded machine the loop may take all three at one tick, and then
    // moving an earlier one changes nothing there).
    let mut tampered = ckcm_recording::read(&file).unwrap();
    for event in &mut tampered.events {
        if let Event::Update(u) = event
            && u.sequence == 3
        {
            u.tick += 1;
        }
    }
    let moved = dir.join("moved.mcap");
    ckcm_recording::write(&moved, &tampered).unwrap();
    let moved_arg = moved.to_str().unwrap();
    let out = ctl(&url, &["replay", &run, "--file", moved_arg]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.starts_with(&format!("replay {run}: mismatch at tick {}, ", ticks[2])),
        "{stdout}"
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("is not reproduced"), "{stderr}");
    let out = ctl(
        &url,
        &["--output", "json", "replay", &run, "--file", moved_arg],
    );
    assert_eq!(out.status.code(), Some(1));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["match"], false);
    assert_eq!(report["mismatch"]["tick"].as_u64(), Some(ticks[2]));
    assert_eq!(report["compared"].as_u64(), Some(ticks[2]));
    std::fs::remove_dir_all(&dir).ok();
}
