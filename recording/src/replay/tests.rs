//! Replay against runs simulated here as the run loop does them (updates swapped in at a
//! tick boundary, an outside halt injected): the untouched recording matches bit for bit,
//! through a file too; a flipped bit, a moved update or a missing halt is a mismatch that
//! names its tick.

use super::*;
use crate::outcome::{EndRecord, TimingStats};
use crate::{Event, Manifest, RecordingError, read, write};
use ckcm_control::LawKind;
use ckcm_engine::reproduction::{PaperOptions, paper_controller};
use ckcm_engine::{EngineState, HaltRule, SafeState, SafetyLimits};

const DURATION_S: f64 = 2.0;

fn manifest() -> Manifest {
    let options = PaperOptions::default();
    Manifest::new(
        "run-9",
        "sim0",
        "ctl-1",
        paper_controller(LawKind::SynTdeNftsmc, &options),
        ckcm_plant_sim::SimConfig {
            substeps: options.substeps,
            ..Default::default()
        },
        ckcm_plant_sim::TrajectorySpec::Paper,
        "accelerated",
        DURATION_S,
        options.period_s,
        (DURATION_S / options.period_s).round() as u64,
        Some([100.0, 100.0]),
        1_700_000_000.0,
        SafetyLimits::unlimited(),
        SafeState::Hold {
            kp_n_per_m: 2000.0,
            kd_n_s_per_m: 200.0,
            ticks: 50,
        },
    )
}

/// Three updates (TDE-LINEAR, SMC, back to Syn-TDE-NFTSMC) at ticks 300, 900 and 901.
fn updates() -> Vec<UpdateEvent> {
    let options = PaperOptions::default();
    [
        (300, LawKind::TdeLinear),
        (900, LawKind::SynTdeSmc),
        (901, LawKind::SynTdeNftsmc),
    ]
    .into_iter()
    .enumerate()
    .map(|(i, (tick, kind))| UpdateEvent {
        tick,
        caller: "alice".into(),
        controller: paper_controller(kind, &options),
        sequence: i as u64 + 1,
    })
    .collect()
}

/// Runs `manifest`'s engine as the loop does, with `updates` and a stop asked at
/// `stop_at`; the recording it would leave.
fn simulate(manifest: Manifest, updates: &[UpdateEvent], stop_at: Option<u64>) -> Recording {
    let mut engine = manifest.engine().expect("valid setup");
    let mut samples = Vec::new();
    let mut events = Vec::new();
    loop {
        let tick = engine.tick();
        for update in updates.iter().filter(|u| u.tick == tick) {
            let mut incoming = Controller::<2>::new(&update.controller).unwrap();
            assert_eq!(engine.swap_controller_parameters(&mut incoming), Some(tick));
            events.push(Event::Update(update.clone()));
        }
        let external = (stop_at == Some(tick)).then(|| ExternalHalt {
            rule: HaltRule::Stopped,
            trigger_tick: tick - 1,
            value: f64::NAN,
            bound: f64::NAN,
            requested_unix_s: f64::NAN,
        });
        match engine.step_with(external) {
            Some(sample) => samples.push(sample),
            None => break,
        }
    }
    let halt = match engine.state() {
        EngineState::Halted(h) => Some(h),
        _ => None,
    };
    if let Some(halt) = halt {
        events.push(Event::Halt {
            tick: halt.tick,
            halt,
        });
    }
    let end = EndRecord {
        reason: halt.map_or(EndReason::Completed, |_| EndReason::Stopped),
        fault: None,
        ticks: engine.tick(),
        metrics: engine.metrics().summary(),
        timing: TimingStats::default(),
        halt,
        saturated_ticks: engine.saturated_ticks(),
        updates: updates.len() as u64,
        controller: updates.last().map(|u| u.controller.clone()),
        link: None,
        recording_error: None,
    };
    Recording {
        manifest,
        samples,
        events,
        end: Some(end),
    }
}

#[test]
fn a_run_with_three_updates_replays_bit_for_bit() {
    let recording = simulate(manifest(), &updates(), None);
    assert_eq!(recording.samples.len(), 2000);
    let report = replay(&recording).unwrap();
    assert_eq!(report.mismatch, None);
    assert!(report.matches() && report.complete);
    assert_eq!(
        (report.recorded, report.compared, report.updates),
        (2000, 2000, 3)
    );
}

#[test]
fn a_flipped_bit_is_a_mismatch_at_its_tick_and_field() {
    let mut recording = simulate(manifest(), &updates(), None);
    let force = &mut recording.samples[1234].force[1];
    *force = f64::from_bits(force.to_bits() ^ 1);
    let report = replay(&recording).unwrap();
    let mismatch = report.mismatch.expect("a mismatch");
    assert_eq!(
        (mismatch.tick, mismatch.field.as_str()),
        (1234, "force_n[1]")
    );
    assert_eq!(report.compared, 1234);
    assert_ne!(mismatch.recorded, mismatch.replayed);
    assert!(
        mismatch
            .to_string()
            .starts_with("tick 1234: force_n[1] recorded ")
    );
}

#[test]
fn an_update_moved_by_one_tick_is_a_mismatch_at_the_earlier_tick() {
    let mut recording = simulate(manifest(), &updates(), None);
    for event in &mut recording.events {
        if let Event::Update(u) = event
            && u.sequence == 1
        {
            u.tick += 1;
        }
    }
    let report = replay(&recording).unwrap();
    let mismatch = report.mismatch.expect("a mismatch");
    assert_eq!(mismatch.tick, 300, "{mismatch}");
    assert_eq!(report.compared, 300);
}

#[test]
fn a_stopped_run_replays_with_its_halt_and_not_without() {
    let recording = simulate(manifest(), &updates(), Some(1500));
    // The halt tick, then 50 ticks of hold.
    assert_eq!(recording.samples.len(), 1551);
    let report = replay(&recording).unwrap();
    assert_eq!(report.mismatch, None);
    assert_eq!((report.compared, report.halts_injected), (1551, 1));

    let mut without = recording.clone();
    without.events.retain(|e| !matches!(e, Event::Halt { .. }));
    let mismatch = replay(&without).unwrap().mismatch.expect("a mismatch");
    assert_eq!(mismatch.tick, 1500, "{mismatch}");
}

#[test]
fn an_interrupted_recording_replays_up_to_its_last_sample() {
    let mut recording = simulate(manifest(), &updates(), None);
    recording.samples.truncate(1000);
    recording.end = None;
    let report = replay(&recording).unwrap();
    assert!(report.matches() && !report.complete);
    assert_eq!(report.compared, 1000);
}

#[test]
fn a_recording_that_ends_early_is_a_mismatch_at_its_end() {
    let mut recording = simulate(manifest(), &[], None);
    recording.samples.truncate(1000);
    let mismatch = replay(&recording).unwrap().mismatch.expect("a mismatch");
    assert_eq!((mismatch.tick, mismatch.field.as_str()), (1000, "end"));
}

#[test]
fn a_rig_that_is_not_simulated_is_refused_and_its_file_checked() {
    let mut recording = simulate(manifest(), &[], None);
    recording.manifest.rig_kind = crate::RigKind::Remote;
    let n = recording.samples.len();
    for s in &mut recording.samples {
        s.link = Some(ckcm_plant_sim::LinkTick {
            rtt_s: 1e-4,
            state_missing: false,
            rig_time_s: s.t_s + 5.0,
            rig_force_n: [s.force[0], s.force[1]],
        });
    }
    let error = replay(&recording).unwrap_err().to_string();
    assert_eq!(
        error,
        format!(
            "run `run-9` ran on a `remote` rig: only runs on a simulated rig can be re-simulated; its file is intact: {n} samples, ticks 0-{} in order, and its end record",
            n - 1
        )
    );
    // A sample lost from the middle, a sample without the rig's time, an end record
    // that disagrees: each named.
    let mut gap = recording.clone();
    gap.samples.remove(10);
    let error = replay(&gap).unwrap_err().to_string();
    assert!(
        error.ends_with("its file is damaged: sample 10 has tick 11, expected 10 (ticks must follow one another)"),
        "{error}"
    );
    let mut bare = recording.clone();
    bare.samples[3].link = None;
    let error = replay(&bare).unwrap_err().to_string();
    assert!(
        error.ends_with("tick 3: a remote rig's sample without the rig's time (rig_time_s)"),
        "{error}"
    );
    let mut short = recording.clone();
    short.samples.truncate(n - 1);
    let error = replay(&short).unwrap_err().to_string();
    assert!(
        error.ends_with(&format!(
            "the end record says {n} ticks, the file holds samples up to tick {}",
            n - 1
        )),
        "{error}"
    );
    let mut cut = recording.clone();
    cut.end = None;
    let error = replay(&cut).unwrap_err().to_string();
    assert!(
        error.ends_with("in order, no end record (interrupted)"),
        "{error}"
    );
}

#[test]
fn updates_and_halts_written_to_a_file_read_back_and_replay() {
    let simulated = simulate(manifest(), &updates(), Some(1500));
    let dir = std::env::temp_dir().join(format!("ckcm-replay-file-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let path = dir.join("run-9.mcap");
    write(&path, &simulated).unwrap();
    assert!(
        matches!(write(&path, &simulated), Err(RecordingError::Io { .. })),
        "never over a file"
    );
    let read_back = read(&path).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    // Debug text: the halt's NaN value never equals itself.
    assert_eq!(
        format!("{:?}", read_back.events),
        format!("{:?}", simulated.events)
    );
    assert_eq!(read_back.manifest, simulated.manifest);
    assert_eq!(read_back.manifest.version, crate::FORMAT_VERSION);
    let report = replay(&read_back).unwrap();
    assert_eq!(report.mismatch, None);
    assert_eq!(report.compared, 1551);
}

#[test]
fn a_version_2_manifest_reads_with_no_limits_and_zero_force() {
    let mut json = serde_json::to_value(manifest()).unwrap();
    let object = json.as_object_mut().unwrap();
    for field in ["safety", "safe_state", "rig_kind"] {
        object.remove(field);
    }
    object.insert("version".into(), 2.into());
    let old: Manifest = serde_json::from_value(json).unwrap();
    assert_eq!(old.safety, SafetyLimits::unlimited());
    assert_eq!(old.safe_state, SafeState::ZeroForce);
    assert_eq!(old.rig_kind, crate::RigKind::Simulated);
    assert_eq!(old.link, None);
    let written = serde_json::to_string(&manifest()).unwrap();
    assert!(written.contains(r#""leg_min_m":"-inf""#), "{written}");
    let back: Manifest = serde_json::from_str(&written).unwrap();
    assert_eq!(back, manifest());
}
