//! The recording round trip: bit for bit, cut short at any byte, never over a file.

use std::path::PathBuf;
use std::time::Duration;

use super::*;
use crate::outcome::{EndReason, TimingStats};
use ckcm_control::{LawKind, Vector};
use ckcm_engine::SimulatedEngine;
use ckcm_engine::reproduction::{PaperOptions, paper_controller, paper_engine};

/// A paper engine of `kind` for `duration_s`, its manifest (an accelerated run on a
/// default plant), and a recording path in a fresh scratch folder named after `test`.
pub(crate) fn paper_run(
    kind: LawKind,
    duration_s: f64,
    test: &str,
) -> (SimulatedEngine, Manifest, PathBuf) {
    let options = PaperOptions {
        duration_s,
        ..PaperOptions::default()
    };
    let engine = paper_engine(kind, &options).unwrap();
    let manifest = Manifest::new(
        crate::RunIdentity {
            run_id: String::from("r1"),
            rig_id: String::from("sim0"),
            rig_kind: crate::RigKind::Simulated,
            controller_id: String::from("c1"),
            clock: String::from("accelerated"),
            started_unix_s: 1_700_000_000.25,
        },
        ckcm_engine::RunRecipe {
            controller: paper_controller(kind, &options),
            plant: ckcm_plant_sim::SimConfig::default(),
            trajectory: ckcm_plant_sim::TrajectorySpec::Paper,
            duration_s,
            force_limit_n: None,
            safety: ckcm_engine::SafetyLimits::unlimited(),
            safe_state: ckcm_engine::SafeState::ZeroForce,
        },
    );
    let dir = std::env::temp_dir().join(format!("ckcm-recorder-{test}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    (engine, manifest, dir.join("run.mcap"))
}

/// Writes a whole paper run (Syn-TDE-NFTSMC, `duration_s`) ending a chunk at least every
/// `flush`; returns the file, its samples and the file's length before the first sample.
pub(crate) fn record(
    duration_s: f64,
    test: &str,
    flush: Duration,
) -> (PathBuf, Vec<Sample<2>>, usize) {
    let (mut engine, manifest, path) = paper_run(LawKind::SynTdeNftsmc, duration_s, test);
    let mut writer = RecordingWriter::create_with_flush_interval(&path, &manifest, flush).unwrap();
    let header_len = std::fs::metadata(&path).unwrap().len() as usize;
    let mut samples = Vec::new();
    engine.run_to_end(|s| {
        writer.sample(s).unwrap();
        samples.push(*s);
    });
    writer
        .finish(&end_record(&engine, samples.len() as u64))
        .unwrap();
    (path, samples, header_len)
}

pub(crate) fn end_record(engine: &SimulatedEngine, ticks: u64) -> EndRecord {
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

/// Samples as bit patterns, so NaN compares equal to itself and -0.0 differs from 0.0.
fn bits(samples: &[Sample<2>]) -> Vec<Vec<u64>> {
    samples
        .iter()
        .map(|s| {
            let p = sample_to_proto(s);
            let mut out = vec![p.tick, p.t_s.to_bits()];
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
                out.push(field.len() as u64);
                out.extend(field.iter().map(|v| v.to_bits()));
            }
            out
        })
        .collect()
}

#[test]
fn a_recording_reads_back_bit_for_bit_with_its_manifest_and_end() {
    let (mut engine, manifest, path) = paper_run(LawKind::SynTdeNftsmc, 0.5, "roundtrip");
    let mut writer = RecordingWriter::create(&path, &manifest).unwrap();
    let mut samples = Vec::new();
    engine.run_to_end(|s| {
        writer.sample(s).unwrap();
        samples.push(*s);
    });
    assert_eq!(samples.len(), 500);
    assert_eq!(writer.written(), samples.len() as u64);
    let end = end_record(&engine, samples.len() as u64);
    assert_eq!(writer.finish(&end).unwrap(), path);
    let back = read(&path).unwrap();
    assert_eq!(back.manifest, manifest);
    assert_eq!(back.manifest.version, FORMAT_VERSION);
    assert_eq!(back.samples, samples, "bit-for-bit");
    assert_eq!(bits(&back.samples), bits(&samples));
    assert_eq!(back.end, Some(end));
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn non_finite_values_read_back_exactly_and_non_finite_metrics_as_nan() {
    // A faulted run's last samples, and x where q has no forward kinematics, are not
    // finite. Protobuf doubles keep them as they are (JSON Lines made them all NaN); the
    // end event's metrics are JSON, where they are null and read back as NaN.
    let (mut engine, manifest, path) = paper_run(LawKind::SynTdeSmc, 0.01, "nan");
    let mut writer = RecordingWriter::create(&path, &manifest).unwrap();
    let mut sample = engine.step().unwrap();
    sample.x = Vector::<2>::new(f64::NAN, f64::INFINITY);
    sample.force[1] = f64::NEG_INFINITY;
    sample.s = Some(Vector::<2>::new(-0.0, f64::NAN));
    writer.sample(&sample).unwrap();
    let mut end = end_record(&engine, 1);
    end.reason = EndReason::Fault;
    end.fault = Some("diverged".into());
    end.metrics.aate_mm[0] = f64::INFINITY;
    end.metrics.max_abs_force_n = f64::NAN;
    writer.finish(&end).unwrap();
    let back = read(&path).unwrap();
    assert_eq!(bits(&back.samples), bits(&[sample]));
    let s = &back.samples[0];
    assert!(s.x[0].is_nan() && s.x[1] == f64::INFINITY && s.force[1] == f64::NEG_INFINITY);
    assert!(s.s.unwrap()[0].is_sign_negative());
    let end_back = back.end.unwrap();
    assert!(end_back.metrics.aate_mm[0].is_nan() && end_back.metrics.max_abs_force_n.is_nan());
    assert_eq!(end_back.metrics.aate_mm[1], end.metrics.aate_mm[1]);
    assert_eq!(end_back.fault.as_deref(), Some("diverged"));
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn a_file_cut_at_any_offset_reads_as_a_prefix_of_whole_chunks_without_an_end() {
    // A writer that flushes after every sample: each sample is its own chunk, so every
    // cut is a chunk boundary or inside one, and each whole chunk must come back.
    // The smallest cut that still holds the manifest: the file before any sample.
    let (path, samples, header_len) = record(0.2, "cut", Duration::ZERO);
    let manifest = read(&path).unwrap().manifest;
    let whole = std::fs::read(&path).unwrap();
    let cut = path.with_file_name("cut.mcap");
    let mut counts = Vec::new();
    let offsets =
        (header_len..whole.len())
            .step_by(97)
            .chain([header_len, whole.len() / 2, whole.len() - 1]);
    for offset in offsets {
        std::fs::write(&cut, &whole[..offset]).unwrap();
        let back = read(&cut).unwrap_or_else(|e| panic!("cut at {offset}: {e}"));
        assert_eq!(back.manifest, manifest, "cut at {offset}");
        let n = back.samples.len();
        // The end event is the last chunk: only a cut in the summary after it keeps it.
        assert!(
            back.end.is_none() || n == samples.len(),
            "cut at {offset}: an end event after {n} samples"
        );
        assert_eq!(back.samples[..], samples[..n], "cut at {offset}: a prefix");
        counts.push((offset, n));
    }
    counts.sort();
    assert!(
        counts.windows(2).all(|w| w[0].1 <= w[1].1),
        "more bytes never give fewer samples"
    );
    assert_eq!(counts[0].1, 0, "the cut at the header has no sample");
    assert!(counts.last().unwrap().1 >= samples.len() - 1, "{counts:?}");
    // Before the first chunk the file is not a recording yet: an error naming that.
    std::fs::write(&cut, &whole[..header_len / 2]).unwrap();
    let e = read(&cut).unwrap_err().to_string();
    assert!(e.contains("no manifest event"), "{e}");
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn a_writer_ends_a_chunk_once_the_flush_interval_has_passed() {
    let (mut engine, manifest, path) = paper_run(LawKind::SynTdeNftsmc, 0.1, "flush");
    let interval = Duration::from_millis(30);
    let mut writer =
        RecordingWriter::create_with_flush_interval(&path, &manifest, interval).unwrap();
    let first = engine.step().unwrap();
    writer.sample(&first).unwrap();
    // Within the interval the sample waits in memory; the file holds none yet.
    assert!(read(&path).unwrap().samples.is_empty());
    std::thread::sleep(interval);
    let second = engine.step().unwrap();
    writer.sample(&second).unwrap();
    // The next sample after the interval ends the chunk: both are on disk, unfinished.
    let back = read(&path).unwrap();
    assert_eq!(back.samples, [first, second]);
    assert!(back.end.is_none());
    drop(writer);
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn an_existing_file_is_never_overwritten() {
    let (_, manifest, path) = paper_run(LawKind::Linear, 0.01, "exists");
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(&path, b"an earlier run").unwrap();
    let e = RecordingWriter::create(&path, &manifest)
        .err()
        .expect("refused");
    match &e {
        RecordingError::Io { source, .. } => {
            assert_eq!(source.kind(), std::io::ErrorKind::AlreadyExists)
        }
        other => panic!("{other}"),
    }
    assert!(e.to_string().contains("run.mcap"), "{e}");
    assert_eq!(std::fs::read(&path).unwrap(), b"an earlier run");
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn a_file_that_is_not_mcap_is_a_format_error() {
    let (_, _, path) = paper_run(LawKind::Linear, 0.01, "garbage");
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(&path, b"{\"manifest\":{}}\n").unwrap();
    assert!(matches!(read(&path), Err(RecordingError::Format { .. })));
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn a_twenty_second_paper_run_costs_at_most_220_bytes_a_sample() {
    // JSON Lines cost about 590 B a sample. Protobuf doubles are exact and barely
    // compress: 23 doubles are 184 of a sample's ~260 bytes before zstd (with the MCAP
    // message header and index entry); 213.3 B is what this run measures at zstd level 1
    // (205.0 at level 3).
    let (mut engine, manifest, path) = paper_run(LawKind::SynTdeNftsmc, 20.0, "size");
    let mut writer = RecordingWriter::create(&path, &manifest).unwrap();
    let mut n = 0u64;
    engine.run_to_end(|s| {
        writer.sample(s).unwrap();
        n += 1;
    });
    writer.finish(&end_record(&engine, n)).unwrap();
    let bytes = std::fs::metadata(&path).unwrap().len();
    assert_eq!(n, engine.total_ticks());
    let per_sample = bytes as f64 / n as f64;
    assert!(
        per_sample <= 220.0,
        "{per_sample:.1} B a sample ({bytes} B)"
    );
    assert_eq!(read(&path).unwrap().samples.len() as u64, n);
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}
