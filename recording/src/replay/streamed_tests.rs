//! A streamed run's recording: written as the loop and the drain write it (each
//! accepted point before its tick's sample), read back whole, exported, and replayed
//! bit for bit — its points fed at their recorded ticks, its starvation recurring at the
//! same tick; a point moved by one tick is a mismatch.

use std::path::PathBuf;

use super::*;
use crate::outcome::{EndRecord, TimingStats};
use crate::{Manifest, RecordingItem, RecordingReader, RecordingWriter, push_jsonl_item, read};
use ckcm_control::LawKind;
use ckcm_engine::reproduction::{PaperOptions, paper_controller};
use ckcm_engine::setpoints::{Interpolation, SetpointGate};
use ckcm_engine::{
    EngineState, SafeState, SafetyLimits, Setpoint, SetpointEvent, StreamedSpec, setpoint_stream,
};
use ckcm_plant_sim::{Kinematics, TrajectorySpec};

fn manifest(interpolation: Interpolation) -> Manifest {
    let options = PaperOptions::default();
    Manifest::new(
        crate::RunIdentity {
            run_id: String::from("run-streamed"),
            rig_id: String::from("sim0"),
            rig_kind: crate::RigKind::Simulated,
            controller_id: String::from("ctl-1"),
            clock: String::from("realtime"),
            started_unix_s: 1_700_000_000.0,
        },
        ckcm_engine::RunRecipe {
            controller: paper_controller(LawKind::SynTdeNftsmc, &options),
            plant: ckcm_plant_sim::SimConfig {
                substeps: options.substeps,
                ..Default::default()
            },
            trajectory: TrajectorySpec::Streamed(StreamedSpec {
                lookahead_s: 0.02,
                max_gap_s: 0.05,
                interpolation,
                start_m: [0.37, -0.45],
                ..StreamedSpec::default()
            }),
            duration_s: 4.0,
            force_limit_n: Some([100.0, 100.0]),
            safety: SafetyLimits::unlimited(),
            safe_state: SafeState::ZeroForce,
        },
    )
}

/// A small deterministic generator (the arrival jitter).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        self.0 >> 33
    }
}

fn point(t_s: f64) -> Setpoint {
    Setpoint::at(
        t_s,
        [
            0.37 + 0.03 * (1.3 * t_s).sin(),
            -0.45 + 0.015 * (2.6 * t_s).sin(),
        ],
    )
}

/// Runs the manifest's streamed engine as the daemon's loop and drain would: a client
/// whose 100 Hz points arrive in jittered bursts through the gate until `stop_s` (then
/// it closes the stream if `close`, or goes silent), every logged setpoint written
/// before its tick's sample. Returns the file and the samples.
fn record(manifest: &Manifest, stop_s: f64, close: bool, test: &str) -> (PathBuf, Vec<Sample<2>>) {
    let dir = std::env::temp_dir().join(format!("ckcm-streamed-{test}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let path = dir.join("run.mcap");
    let recipe = &manifest.recipe;
    let TrajectorySpec::Streamed(spec) = recipe.trajectory else {
        unreachable!()
    };
    let (sender, feed) = setpoint_stream(256);
    let log = feed.log();
    let mut engine = recipe.streamed_engine(feed).unwrap();
    let mut gate = SetpointGate::new(
        &spec,
        recipe.safety,
        Kinematics::new(recipe.plant.model.d_m, recipe.plant.legs),
        recipe.period_s(),
    );
    let mut writer = RecordingWriter::create(&path, manifest).unwrap();
    let mut rng = Lcg(7);
    let mut next_point = 1u32;
    let mut samples = Vec::new();
    loop {
        let tick = engine.tick();
        let now = tick as f64 * recipe.period_s();
        // The client sends what it has produced by now, in bursts of up to 4 ms of
        // jitter; each point 30 ms ahead of its production time.
        if now < stop_s && rng.next().is_multiple_of(4) {
            while f64::from(next_point) * 0.01 <= now + 0.03 {
                let p = point(f64::from(next_point) * 0.01);
                sender.submit(&mut gate, &p).unwrap();
                next_point += 1;
            }
        }
        if now >= stop_s && close {
            sender.close();
        }
        let Some(sample) = engine.step() else {
            break;
        };
        while let Some(event) = log.pop() {
            writer.setpoint(&event).unwrap();
        }
        writer.sample(&sample).unwrap();
        samples.push(sample);
    }
    let halt = match engine.state() {
        EngineState::Halted(h) => {
            writer.event_halt(&h).unwrap();
            Some(h)
        }
        _ => None,
    };
    let end = EndRecord {
        reason: halt.map_or(EndReason::Completed, |_| EndReason::SetpointsStarved),
        fault: None,
        ticks: engine.tick(),
        metrics: engine.metrics().summary(),
        timing: TimingStats::default(),
        halt,
        saturated_ticks: engine.saturated_ticks(),
        updates: 0,
        controller: None,
        link: None,
        recording_error: None,
    };
    writer.finish(&end).unwrap();
    (path, samples)
}

#[test]
fn a_starved_streamed_run_reads_back_and_replays_bit_for_bit() {
    let manifest = manifest(Interpolation::Cubic);
    let (path, samples) = record(&manifest, 1.5, false, "starved");
    let recording = read(&path).unwrap();
    assert_eq!(recording.samples, samples);
    let accepted = recording
        .setpoints
        .iter()
        .filter(|e| matches!(e, SetpointEvent::Accepted(_)))
        .count();
    assert!(accepted > 140, "{accepted} points recorded");
    let halt = recording.halt().expect("starved");
    assert_eq!(halt.rule, HaltRule::SetpointsStarved);
    // Every tick carries the buffer's depth and newest age.
    assert!(recording.samples.iter().all(|s| s.setpoints.is_some()));
    let report = replay(&recording).unwrap();
    assert_eq!(report.mismatch, None, "{report:?}");
    assert_eq!(report.compared, samples.len() as u64);
    assert_eq!(report.setpoints, accepted as u64);
    assert_eq!(report.halts_injected, 0, "the starvation recurs by itself");
    // A point that entered one tick later in the file is a mismatch.
    let mut moved = recording.clone();
    let victim = moved
        .setpoints
        .iter_mut()
        .filter_map(|e| match e {
            SetpointEvent::Accepted(a) if a.tick > 500 => Some(a),
            _ => None,
        })
        .next()
        .unwrap();
    victim.tick += 1;
    let moved_tick = victim.tick - 1;
    let report = replay(&moved).unwrap();
    let mismatch = report.mismatch.expect("a mismatch");
    assert!(mismatch.tick >= moved_tick, "{mismatch}");
    // Without its points the run starves early: the replay says so.
    let mut none = recording.clone();
    none.setpoints.clear();
    assert!(replay(&none).unwrap().mismatch.is_some());
}

#[test]
fn a_closed_streamed_run_replays_and_exports_its_setpoints() {
    let manifest = manifest(Interpolation::Linear);
    let (path, samples) = record(&manifest, 1.0, true, "closed");
    let recording = read(&path).unwrap();
    assert_eq!(recording.end.as_ref().unwrap().reason, EndReason::Completed);
    assert!(matches!(
        recording.setpoints.last(),
        Some(SetpointEvent::Closed { .. })
    ));
    let report = replay(&recording).unwrap();
    assert_eq!(report.mismatch, None, "{report:?}");
    assert_eq!(report.compared, samples.len() as u64);
    // Without the close, the replay starves where the run finished.
    let mut open = recording.clone();
    open.setpoints.pop();
    assert!(replay(&open).unwrap().mismatch.is_some());
    // The reader yields them in file order, each before its tick's sample; the JSONL
    // export has a line for each.
    let mut last_sample_tick = None;
    let mut jsonl = String::new();
    for item in RecordingReader::open(&path).unwrap() {
        let item = item.unwrap();
        match &item {
            RecordingItem::Sample(s) => last_sample_tick = Some(s.tick),
            RecordingItem::Setpoint(p) => {
                assert!(last_sample_tick.is_none_or(|t| t < p.tick()), "{p:?}");
            }
            RecordingItem::Event(_) => {}
        }
        push_jsonl_item(&mut jsonl, &item);
    }
    let lines: Vec<&str> = jsonl
        .lines()
        .filter(|l| l.starts_with(r#"{"kind":"setpoint"#))
        .collect();
    assert_eq!(lines.len(), recording.setpoints.len());
    assert!(
        lines[0].starts_with(r#"{"kind":"setpoint","tick":"#),
        "{}",
        lines[0]
    );
    assert!(
        lines
            .last()
            .unwrap()
            .starts_with(r#"{"kind":"setpoints_closed","tick":"#)
    );
    let sample_line = jsonl
        .lines()
        .find(|l| l.starts_with(r#"{"kind":"sample""#))
        .unwrap();
    assert!(
        sample_line.contains(r#""setpoint_depth":"#),
        "{sample_line}"
    );
}

#[test]
fn a_setpoint_for_a_run_that_is_not_streamed_is_refused_by_the_writer() {
    let mut manifest = manifest(Interpolation::Cubic);
    manifest.recipe.trajectory = TrajectorySpec::Paper;
    let dir = std::env::temp_dir().join(format!("ckcm-streamed-refused-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let mut writer = RecordingWriter::create(&dir.join("run.mcap"), &manifest).unwrap();
    let error = writer
        .setpoint(&SetpointEvent::Closed { tick: 3 })
        .unwrap_err();
    assert!(error.to_string().contains("not streamed"), "{error}");
}
