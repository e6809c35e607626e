//! What recording costs, side by side in one run: (a) the in-process engine running the
//! 20 s paper run (Syn-TDE-NFTSMC) with no recording, the baseline; (b) the same engine
//! writing every sample to an MCAP file with `RecordingWriter` on the same thread, and
//! the writer alone on samples computed beforehand (the drain thread's work); (c) the
//! release `ckcmd` over gRPC on loopback, StartRun (paper trajectory, 20 s, ACCELERATED,
//! recording on) → WaitRun. Each as median and p90 of `REPS` repetitions (default 12),
//! the ratios (b)/(a) and (c)/(a), bytes per sample of the files, and how far the
//! doubles themselves could compress (an XOR-with-previous bound).
//!
//! `cargo bench -j 1 -p ckcm-server --bench recording` (`REPS=20` for more).

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use ckcm_control::LawKind;
use ckcm_engine::reproduction::{PaperOptions, paper_controller, paper_engine};
use ckcm_engine::{Sample, SimulatedEngine};
use ckcm_proto::v1 as pb;
use ckcm_recording::outcome::{EndReason, EndRecord, TimingStats};
use ckcm_recording::{Manifest, RecordingWriter, sample_to_proto};
use ckcm_testkit::{Setup, grpc};

const LAW: LawKind = LawKind::SynTdeNftsmc;
const DURATION_S: f64 = 20.0;

fn engine() -> SimulatedEngine {
    let options = PaperOptions {
        duration_s: DURATION_S,
        ..PaperOptions::default()
    };
    paper_engine(LAW, &options).expect("the paper engine builds")
}

fn manifest() -> Manifest {
    let options = PaperOptions::default();
    Manifest::new(
        ckcm_recording::RunIdentity {
            run_id: String::from("bench"),
            rig_id: String::from("sim0"),
            rig_kind: ckcm_recording::RigKind::Simulated,
            controller_id: String::from("c1"),
            clock: String::from("accelerated"),
            started_unix_s: 1_700_000_000.25,
        },
        ckcm_engine::RunRecipe {
            controller: paper_controller(LAW, &options),
            plant: ckcm_plant_sim::SimConfig::default(),
            trajectory: ckcm_plant_sim::TrajectorySpec::Paper,
            duration_s: DURATION_S,
            force_limit_n: None,
            safety: ckcm_engine::SafetyLimits::unlimited(),
            safe_state: ckcm_engine::SafeState::ZeroForce,
        },
    )
}

fn end_record(engine: &SimulatedEngine, ticks: u64) -> EndRecord {
    EndRecord {
        reason: EndReason::Completed,
        fault: None,
        ticks,
        metrics: engine.metrics().summary(),
        timing: TimingStats::default(),
        halt: None,
        saturated_ticks: [0, 0],
        updates: 0,
        controller: None,
        link: None,
        recording_error: None,
    }
}

/// Median and p90 of `times`, ms.
fn summary(times: &mut [Duration]) -> (f64, f64) {
    times.sort();
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize].as_secs_f64() * 1e3;
    (at(0.5), at(0.9))
}

fn line(name: &str, times: &mut [Duration]) -> f64 {
    let (median, p90) = summary(times);
    println!("{name:<58} median {median:7.2} ms   p90 {p90:7.2} ms");
    median
}

/// Writes `samples` to a new recording at `path`; returns the time and the file's size.
fn write_all(
    path: &Path,
    manifest: &Manifest,
    samples: &[Sample<2>],
    end: &EndRecord,
) -> (Duration, u64) {
    let t0 = Instant::now();
    let mut writer = RecordingWriter::create(path, manifest).expect("create");
    for s in samples {
        writer.sample(s).expect("sample");
    }
    writer.finish(end).expect("finish");
    let elapsed = t0.elapsed();
    let bytes = std::fs::metadata(path).expect("the file").len();
    std::fs::remove_file(path).expect("remove");
    (elapsed, bytes)
}

/// Bits a Gorilla-style float codec would keep per sample: each double XORed with the
/// same field of the previous sample, minus its leading and trailing zero bits (the
/// bits that carry information; the codec's own control bits not counted), plus the
/// tick's varint. A bound on what exact doubles leave once their smoothness is used.
fn xor_bound_bytes(samples: &[Sample<2>]) -> f64 {
    let values = |s: &Sample<2>| {
        let p = sample_to_proto(s);
        let mut out = vec![p.t_s];
        for field in [
            &p.q_d_m,
            &p.q_m,
            &p.e_m,
            &p.e_s_m,
            &p.e_c_m,
            &p.s,
            &p.force_n,
            &p.h_hat_n,
            &p.estimation_error_n,
            &p.x_m,
            &p.x_d_m,
        ] {
            out.extend(field.iter().copied());
        }
        out
    };
    let mut previous: Vec<f64> = Vec::new();
    let mut bits = 0u64;
    for s in samples {
        let now = values(s);
        for (i, v) in now.iter().enumerate() {
            let x = v.to_bits() ^ previous.get(i).map_or(0, |p| p.to_bits());
            if x != 0 {
                bits += u64::from(64 - x.leading_zeros() - x.trailing_zeros());
            }
        }
        previous = now;
    }
    bits as f64 / 8.0 / samples.len() as f64
}

fn in_process(reps: usize, scratch: &Path) -> (f64, f64) {
    // (a) the baseline.
    let mut times: Vec<Duration> = (0..reps)
        .map(|_| {
            let mut e = engine();
            let t0 = Instant::now();
            e.run_to_end(|s| {
                black_box(s);
            });
            t0.elapsed()
        })
        .collect();
    let baseline = line("(a) engine alone, no recording", &mut times);
    // What StartRun does before the first tick, besides the file: the engine is built
    // (it checks the whole desired path).
    let mut times: Vec<Duration> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            black_box(engine());
            t0.elapsed()
        })
        .collect();
    line(
        "    building the engine (paper_engine), not in (a)",
        &mut times,
    );

    // (b) engine + writer on the same thread.
    let path = scratch.join("b.mcap");
    let mut bytes_per_sample = 0.0;
    let mut times: Vec<Duration> = (0..reps)
        .map(|_| {
            let mut e = engine();
            let m = manifest();
            let t0 = Instant::now();
            let mut writer = RecordingWriter::create(&path, &m).expect("create");
            let mut n = 0u64;
            e.run_to_end(|s| {
                writer.sample(s).expect("sample");
                n += 1;
            });
            writer.finish(&end_record(&e, n)).expect("finish");
            let elapsed = t0.elapsed();
            let bytes = std::fs::metadata(&path).expect("the file").len();
            bytes_per_sample = bytes as f64 / n as f64;
            std::fs::remove_file(&path).expect("remove");
            elapsed
        })
        .collect();
    let recorded = line("(b) engine + RecordingWriter, same thread", &mut times);

    // The writer alone, on the run's samples computed first: the drain thread's work.
    let mut e = engine();
    let mut samples = Vec::with_capacity(e.total_ticks() as usize);
    e.run_to_end(|s| samples.push(*s));
    let (m, end) = (manifest(), end_record(&e, samples.len() as u64));
    let mut times: Vec<Duration> = (0..reps)
        .map(|_| write_all(&path, &m, &samples, &end).0)
        .collect();
    let writer_alone = line(
        "    RecordingWriter alone (create → samples → finish)",
        &mut times,
    );
    println!(
        "    writer per sample: {:.0} ns; (b) − (a) = {:.2} ms",
        writer_alone * 1e6 / samples.len() as f64,
        recorded - baseline
    );
    println!(
        "    file: {bytes_per_sample:.1} B/sample ({} samples); XOR-with-previous bound of the 23 doubles + tick: {:.1} B/sample",
        samples.len(),
        xor_bound_bytes(&samples) + 3.0
    );
    (baseline, recorded)
}

fn through_api(reps: usize) -> (Vec<Duration>, Vec<Duration>, Vec<Duration>, f64) {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("a runtime");
    runtime.block_on(async {
        let daemon = Setup::new("bench-recording")
            .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
            .await;
        let ch = daemon.channel().await;
        let controller = grpc::create_preset(&ch, "sim0", pb::Law::SynTdeNftsmc).await;
        let (mut total, mut start, mut wait) = (Vec::new(), Vec::new(), Vec::new());
        let mut bytes_per_sample = 0.0;
        // One warm-up run (first connection, page cache), not counted.
        for rep in 0..=reps {
            let request = grpc::paper_run(&controller.id, DURATION_S, pb::Clock::Accelerated, 60.0);
            let t0 = Instant::now();
            let run = grpc::start_run(&ch, request).await.expect("StartRun");
            let t1 = Instant::now();
            let ended = grpc::wait_run(&ch, &run.id).await;
            let t2 = Instant::now();
            assert_eq!(ended.state(), pb::RunState::Ended, "{ended:?}");
            assert_eq!(ended.end_reason(), pb::EndReason::Completed, "{ended:?}");
            let path = PathBuf::from(&ended.recording_path);
            let path = if path.is_absolute() {
                path
            } else {
                daemon.data_dir().join(path)
            };
            let bytes = std::fs::metadata(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
                .len();
            bytes_per_sample = bytes as f64 / ended.ticks_done as f64;
            std::fs::remove_file(&path).expect("remove the run's file");
            if rep > 0 {
                total.push(t2 - t0);
                start.push(t1 - t0);
                wait.push(t2 - t1);
            }
        }
        (total, start, wait, bytes_per_sample)
    })
}

fn main() {
    let reps: usize = std::env::var("REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(12)
        .max(10);
    let scratch = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/bench-recording");
    std::fs::create_dir_all(&scratch).expect("scratch dir");
    println!("accelerated 20 s paper run, Syn-TDE-NFTSMC, {reps} repetitions each");
    let (baseline, recorded) = in_process(reps, &scratch);
    let (mut total, mut start, mut wait, bytes) = through_api(reps);
    let api = line(
        "(c) ckcmd over gRPC: StartRun → WaitRun, recording on",
        &mut total,
    );
    line("    StartRun call (request → reply)", &mut start);
    line("    StartRun reply → WaitRun reply", &mut wait);
    println!("    file: {bytes:.1} B/sample");
    println!(
        "ratios of the medians: (b)/(a) = {:.2}×   (c)/(a) = {:.2}×",
        recorded / baseline,
        api / baseline
    );
    std::fs::remove_dir_all(&scratch).ok();
}
