//! Streams read the recording as the client consumes: the exports and the download of an
//! ended run, a live `from_start` subscriber on a run longer than the hub's ring, and
//! the daemon's memory with 16 unread streams on a 1-hour recording (the real binary).

use std::time::{Duration, Instant};

use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use ckcm_testkit::{Setup, grpc};
use pb::recording_service_client::RecordingServiceClient;
use pb::telemetry_service_client::TelemetryServiceClient;
use tonic::transport::Channel;

use super::{assert_contiguous, follow, start_preset};

/// The run's recording file on disk.
fn recording_path(data_dir: &std::path::Path, run_id: &str) -> std::path::PathBuf {
    data_dir.join("runs").join(format!("{run_id}.mcap"))
}

/// A double of a JSON Lines sample line: a number or one of the three strings.
fn float(v: &serde_json::Value) -> f64 {
    match v.as_str() {
        Some("NaN") => f64::NAN,
        Some("inf") => f64::INFINITY,
        Some("-inf") => f64::NEG_INFINITY,
        _ => v.as_f64().expect("a number"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn jsonl_export_and_download_of_an_ended_run_match_its_recording() {
    let daemon = Setup::new("exports").start().await;
    let channel = daemon.channel().await;
    let run = start_preset(&channel, LawKind::SynTdeNftsmc, 3.0, pb::Clock::Accelerated).await;
    let ended = grpc::wait_run(&channel, &run.id).await;
    let samples = grpc::recording(&channel, &run.id).await;
    assert_eq!(samples.len() as u64, ended.ticks_done);
    let mut client = RecordingServiceClient::new(channel.clone());

    let mut stream = client
        .export_jsonl(pb::ExportJsonlRequest {
            run_id: run.id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    let mut text = Vec::new();
    let mut chunks = 0;
    while let Some(chunk) = stream.message().await.unwrap() {
        assert!(chunk.data.ends_with(b"\n"), "chunks hold whole lines");
        text.extend(chunk.data);
        chunks += 1;
    }
    assert!(chunks > 1, "streamed in chunks");
    let lines: Vec<serde_json::Value> = String::from_utf8(text)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        lines.len(),
        1 + samples.len() + 1,
        "manifest + samples + end"
    );
    assert_eq!(lines[0]["kind"], "manifest");
    assert_eq!(lines[0]["manifest"]["run_id"], run.id.as_str());
    let end = lines.last().unwrap();
    assert_eq!(
        (end["kind"].as_str(), end["tick"].as_u64()),
        (Some("end"), Some(ended.ticks_done))
    );
    for (line, s) in lines[1..lines.len() - 1].iter().zip(&samples) {
        assert_eq!(line["kind"], "sample");
        assert_eq!(line["tick"].as_u64(), Some(s.tick));
        assert_eq!(float(&line["t_s"]).to_bits(), s.t_s.to_bits());
        for (field, values) in [
            ("q_d_m", &s.q_d_m),
            ("q_m", &s.q_m),
            ("e_m", &s.e_m),
            ("e_s_m", &s.e_s_m),
            ("e_c_m", &s.e_c_m),
            ("s", &s.s),
            ("force_n", &s.force_n),
            ("h_hat_n", &s.h_hat_n),
            ("estimation_error_n", &s.estimation_error_n),
            ("x_m", &s.x_m),
            ("x_d_m", &s.x_d_m),
        ] {
            let got: Vec<u64> = line[field]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| float(v).to_bits())
                .collect();
            let want: Vec<u64> = values.iter().map(|v| v.to_bits()).collect();
            assert_eq!(got, want, "tick {} {field}", s.tick);
        }
    }

    let mut stream = client
        .download_recording(pb::DownloadRecordingRequest {
            run_id: run.id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    let mut bytes = Vec::new();
    while let Some(piece) = stream.message().await.unwrap() {
        assert_eq!(piece.offset, bytes.len() as u64);
        bytes.extend(piece.data);
    }
    let on_disk = std::fs::read(recording_path(&daemon.data_dir(), &run.id)).unwrap();
    assert_eq!(bytes.len(), on_disk.len());
    assert!(bytes == on_disk, "the download is the file, byte for byte");

    let refused = client
        .export_jsonl(pb::ExportJsonlRequest {
            run_id: "run-999".into(),
        })
        .await
        .unwrap_err();
    assert_eq!(refused.code(), tonic::Code::NotFound, "{refused:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_live_subscriber_from_tick_zero_on_a_run_longer_than_the_ring_gets_every_tick_once() {
    // The ring holds 0.2 s; the subscriber comes 0.9 s in: ticks 0..~700 are only in the
    // recording file (flushed every 20 ms), the rest in the ring, then live.
    let daemon = Setup::new("ring")
        .toml("[server]\nlive_history_s = 0.2\n[recording]\nflush_interval_ms = 20\n")
        .start()
        .await;
    let channel = daemon.channel().await;
    let run = start_preset(&channel, LawKind::SynTdeSmc, 1.5, pb::Clock::Realtime).await;
    let _live = grpc::follow_until_tick(&channel, &run.id, 900).await;
    let late = follow(&channel, &run.id, true, None).await;
    assert_contiguous(&late.samples, 0, run.total_ticks);
    assert_eq!(
        (late.end.delivered, late.end.lost_total),
        (run.total_ticks, 0)
    );
    // A slow reader falls behind the ring and is served from the file again.
    let run = start_preset(&channel, LawKind::SynTdeSmc, 1.0, pb::Clock::Realtime).await;
    let _live = grpc::follow_until_tick(&channel, &run.id, 300).await;
    let mut stream = grpc::subscribe(&channel, &run.id, true).await;
    let (mut ticks, mut batches) = (Vec::new(), 0);
    let end = loop {
        match stream.message().await.unwrap().unwrap().message.unwrap() {
            pb::telemetry_message::Message::Batch(b) => {
                ticks.extend(b.samples.iter().map(|s| s.tick));
                batches += 1;
                if batches <= 3 {
                    // Longer than the ring: the next ticks are gone from it.
                    tokio::time::sleep(Duration::from_millis(300)).await;
                }
            }
            pb::telemetry_message::Message::End(end) => break end,
        }
    };
    assert_eq!(ticks, (0..run.total_ticks).collect::<Vec<_>>());
    assert_eq!((end.delivered, end.lost_total), (run.total_ticks, 0));
}

/// The daemon's resident memory, bytes (VmRSS of /proc/PID/status).
fn rss(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    let kib: u64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    kib * 1024
}

const MIB: f64 = 1024.0 * 1024.0;

/// One open stream that has read one message and then stops reading (held, never read
/// again: dropping it is what closes it).
#[allow(dead_code)]
enum Unread {
    Read(tonic::Streaming<pb::SampleBatch>),
    Subscribe(tonic::Streaming<pb::TelemetryMessage>),
    Csv(tonic::Streaming<pb::CsvChunk>),
}

async fn open_unread(channel: Channel, run_id: &str, k: usize) -> Unread {
    let run_id = run_id.to_owned();
    match k % 3 {
        0 => {
            let mut s = RecordingServiceClient::new(channel)
                .read_recording(pb::ReadRecordingRequest { run_id })
                .await
                .unwrap()
                .into_inner();
            assert!(s.message().await.unwrap().is_some());
            Unread::Read(s)
        }
        1 => {
            let mut s = TelemetryServiceClient::new(channel)
                .subscribe(pb::SubscribeRequest {
                    run_id,
                    decimation: 1,
                    fields: vec![],
                    from_start: true,
                })
                .await
                .unwrap()
                .into_inner();
            assert!(s.message().await.unwrap().is_some());
            Unread::Subscribe(s)
        }
        _ => {
            let mut s = RecordingServiceClient::new(channel)
                .export_csv(pb::ExportCsvRequest { run_id })
                .await
                .unwrap()
                .into_inner();
            assert!(s.message().await.unwrap().is_some());
            Unread::Csv(s)
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sixteen_unread_streams_on_a_one_hour_recording_hold_bounded_memory_and_give_it_back() {
    let daemon = Setup::new("memory")
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let pid = daemon.pid();
    let channel = daemon.channel().await;
    // One hour at 1 kHz, accelerated: 3.6 M ticks, about 740 MB of recording.
    let run = start_preset(
        &channel,
        LawKind::SynTdeNftsmc,
        3600.0,
        pb::Clock::Accelerated,
    )
    .await;
    // Longer than a call's timeout: poll the run (by its state, never a sleep's length).
    let started = Instant::now();
    let ended = loop {
        let now = grpc::get_run(&channel, &run.id).await.unwrap();
        if now.state != pb::RunState::Running as i32 {
            break now;
        }
        assert!(
            started.elapsed() < Duration::from_secs(1200),
            "the run did not end"
        );
        tokio::time::sleep(Duration::from_millis(500)).await;
    };
    println!(
        "the 1-hour accelerated run took {:.1} s",
        started.elapsed().as_secs_f64()
    );
    assert!(ended.ticks_done >= 3_600_000 && ended.ticks_done == ended.total_ticks);
    let path = recording_path(&daemon.data_dir(), &run.id);
    let file_bytes = std::fs::metadata(&path).unwrap().len();
    let idle = rss(pid);

    let mut streams = Vec::new();
    for k in 0..16 {
        // A connection each: every stream gets its own HTTP/2 windows, the worst case.
        let channel = daemon.channel().await;
        streams.push((open_unread(channel.clone(), &run.id, k).await, channel));
    }
    // The producers fill their channels and the HTTP/2 windows, then wait.
    let mut held = 0;
    for _ in 0..20 {
        held = held.max(rss(pid));
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    drop(streams);
    let closed_at = Instant::now();
    let mut after = rss(pid);
    while after > idle + 4 * 1024 * 1024 && closed_at.elapsed() < Duration::from_secs(2) {
        tokio::time::sleep(Duration::from_millis(50)).await;
        after = rss(pid);
    }
    println!(
        "recording {:.0} MiB; RSS idle {:.1} MiB, with 16 unread streams {:.1} MiB (+{:.1}), {:.0} ms after closing them {:.1} MiB",
        file_bytes as f64 / MIB,
        idle as f64 / MIB,
        held as f64 / MIB,
        (held - idle) as f64 / MIB,
        closed_at.elapsed().as_secs_f64() * 1e3,
        after as f64 / MIB
    );
    std::fs::remove_file(&path).ok();
    assert!(
        held < idle + 64 * 1024 * 1024,
        "16 unread streams: {:.1} MiB above idle",
        (held - idle) as f64 / MIB
    );
    // ckcmd allocates from one arena and trims it when the last stream ends
    // (server/src/memory.rs): with glibc's arena per thread RSS stayed +35 to +47 MiB
    // above idle (mimalloc and jemalloc at their defaults did no better).
    assert!(
        after <= idle + 8 * 1024 * 1024,
        "2 s after closing 16 streams RSS is {:.1} MiB above idle",
        (after as f64 - idle as f64) / MIB
    );
}
