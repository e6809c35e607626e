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
        crate::RunIdentity {
            run_id: String::from("run-9"),
            rig_id: String::from("sim0"),
            rig_kind: crate::RigKind::Simulated,
            controller_id: String::from("ctl-1"),
            clock: String::from("accelerated"),
            started_unix_s: 1_700_000_000.0,
        },
        ckcm_engine::RunRecipe {
            controller: paper_controller(LawKind::SynTdeNftsmc, &options),
            plant: ckcm_plant_sim::SimConfig {
                substeps: options.substeps,
                ..Default::default()
            },
            trajectory: ckcm_plant_sim::TrajectorySpec::Paper,
            duration_s: DURATION_S,
            force_limit_n: Some([100.0, 100.0]),
            safety: SafetyLimits::unlimited(),
            safe_state: SafeState::Hold {
                kp_n_per_m: 2000.0,
                kd_n_s_per_m: 200.0,
                ticks: 50,
            },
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
        law_modules: Default::default(),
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
    recording.manifest.identity.rig_kind = crate::RigKind::Remote;
    let n = recording.samples.len();
    for s in &mut recording.samples {
        s.link = Some(ckcm_plant_interface::LinkTick {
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
    assert_eq!(old.recipe.safety, SafetyLimits::unlimited());
    assert_eq!(old.recipe.safe_state, SafeState::ZeroForce);
    assert_eq!(old.identity.rig_kind, crate::RigKind::Simulated);
    assert_eq!(old.link, None);
    let written = serde_json::to_string(&manifest()).unwrap();
    assert!(written.contains(r#""leg_min_m":"-inf""#), "{written}");
    let back: Manifest = serde_json::from_str(&written).unwrap();
    assert_eq!(back, manifest());
}

/// The manifest of [`manifest`] as the build before `RunRecipe` wrote it (captured from
/// main at 483dd22 with the 14-argument `Manifest::new`).
const MANIFEST_V4_SIMULATED: &str = r#"{"format":"ckcm-recording","version":4,"software":"ckcmd 0.1.0","run_id":"run-9","rig_id":"sim0","rig_kind":"simulated","controller_id":"ctl-1","controller":{"law":{"kind":"syn-tde-nftsmc","mbar":[0.1,0.1],"p1":19,"q1":17,"p2":11,"q2":9,"k1":[25.0,25.0],"k2":[5.0,5.0],"k":[0.1,0.1],"ksw":[15.0,15.0],"alpha":[0.5,0.5],"switching":{"kind":"sign"}},"period_s":0.0009999,"sync":"cyclic","velocity":"measured","preload_n":null},"plant":{"model":{"m_kg":4.91,"m1_kg":0.59,"d_m":0.74,"ls_m":0.26,"viscous_n_s_per_m":[5.0,5.0],"coulomb_n":[5.0,5.0],"g_m_s2":9.81},"legs":{"min_m":0.26,"max_m":1.0},"substeps":10,"mass_scale":1.0,"disturbance":{"step":null,"sine":null,"noise":null},"sensor":{"measures_velocity":true,"position_resolution_m":0.0,"position_noise_std_m":0.0,"velocity_noise_std_m_s":0.0,"seed":0,"failure_at_s":null}},"trajectory":{"kind":"paper"},"clock":"accelerated","duration_s":2.0,"period_s":0.0009999,"total_ticks":2000,"force_limit_n":[100.0,100.0],"started_unix_s":1700000000.0,"safety":{"leg_min_m":"-inf","leg_max_m":"inf","velocity_max_m_s":"inf","workspace_m":["-inf","inf","-inf","inf"],"condition_number_max":"inf","tracking_error_max_m":"inf","surface_max":"inf"},"safe_state":{"policy":"hold","kp_n_per_m":2000.0,"kd_n_s_per_m":200.0,"ticks":50}}"#;

/// The same manifest through that build's `on_remote_rig` (lockstep terms, a rig that
/// measures no velocity, one joint unlimited).
const MANIFEST_V4_REMOTE: &str = r#"{"format":"ckcm-recording","version":4,"software":"ckcmd 0.1.0","run_id":"run-9","rig_id":"sim0","rig_kind":"remote","link":{"mode":"lockstep","period_ns":1000000,"max_missed_in_row":5,"rig_force_limit_n":[80.0,"inf"],"rig_measures_velocity":false,"velocity_source":"difference"},"controller_id":"ctl-1","controller":{"law":{"kind":"syn-tde-nftsmc","mbar":[0.1,0.1],"p1":19,"q1":17,"p2":11,"q2":9,"k1":[25.0,25.0],"k2":[5.0,5.0],"k":[0.1,0.1],"ksw":[15.0,15.0],"alpha":[0.5,0.5],"switching":{"kind":"sign"}},"period_s":0.0009999,"sync":"cyclic","velocity":"measured","preload_n":null},"plant":{"model":{"m_kg":4.91,"m1_kg":0.59,"d_m":0.74,"ls_m":0.26,"viscous_n_s_per_m":[5.0,5.0],"coulomb_n":[5.0,5.0],"g_m_s2":9.81},"legs":{"min_m":0.26,"max_m":1.0},"substeps":10,"mass_scale":1.0,"disturbance":{"step":null,"sine":null,"noise":null},"sensor":{"measures_velocity":false,"position_resolution_m":0.0,"position_noise_std_m":0.0,"velocity_noise_std_m_s":0.0,"seed":0,"failure_at_s":null}},"trajectory":{"kind":"paper"},"clock":"accelerated","duration_s":2.0,"period_s":0.0009999,"total_ticks":2000,"force_limit_n":[100.0,100.0],"started_unix_s":1700000000.0,"safety":{"leg_min_m":"-inf","leg_max_m":"inf","velocity_max_m_s":"inf","workspace_m":["-inf","inf","-inf","inf"],"condition_number_max":"inf","tracking_error_max_m":"inf","surface_max":"inf"},"safe_state":{"policy":"hold","kp_n_per_m":2000.0,"kd_n_s_per_m":200.0,"ticks":50}}"#;

fn remote_terms() -> crate::LinkTerms {
    crate::LinkTerms {
        mode: crate::outcome::LinkMode::Lockstep,
        period_ns: 1_000_000,
        max_missed_in_row: 5,
        rig_force_limit_n: [80.0, f64::INFINITY],
        rig_measures_velocity: false,
        velocity_source: ckcm_control::params::VelocitySource::Difference,
    }
}

fn remote_manifest() -> Manifest {
    let mut m = manifest();
    m.identity.rig_kind = crate::RigKind::Remote;
    m.with_link_terms(Some(remote_terms()))
}

#[test]
fn a_manifest_written_before_the_recipe_reads_back_and_replays() {
    let old: Manifest = serde_json::from_str(MANIFEST_V4_SIMULATED).unwrap();
    assert_eq!(old, manifest());
    assert_eq!(old.recipe.total_ticks(), old.total_ticks);
    // Written again, it is the same JSON object (same fields, same values).
    let again = serde_json::to_value(&old).unwrap();
    let before: serde_json::Value = serde_json::from_str(MANIFEST_V4_SIMULATED).unwrap();
    assert_eq!(again, before);
    let recording = simulate(old, &updates(), Some(1500));
    let report = replay(&recording).unwrap();
    assert_eq!(report.mismatch, None);
    assert_eq!(report.compared, 1551);
}

#[test]
fn a_remote_manifest_written_before_the_recipe_reads_back_the_same() {
    let old: Manifest = serde_json::from_str(MANIFEST_V4_REMOTE).unwrap();
    assert_eq!(old, remote_manifest());
    assert_eq!(old.identity.rig_kind, crate::RigKind::Remote);
    assert!(!old.recipe.plant.sensor.measures_velocity);
    let before: serde_json::Value = serde_json::from_str(MANIFEST_V4_REMOTE).unwrap();
    assert_eq!(serde_json::to_value(&old).unwrap(), before);
}

#[test]
fn the_rig_kind_is_the_identity_s_with_or_without_terms() {
    let mut m = manifest();
    m.identity.rig_kind = crate::RigKind::Remote;
    let without_terms = m.clone().with_link_terms(None);
    assert_eq!(without_terms.identity.rig_kind, crate::RigKind::Remote);
    assert_eq!(without_terms.link, None);
    let simulated = manifest().with_link_terms(Some(remote_terms()));
    assert_eq!(simulated.identity.rig_kind, crate::RigKind::Simulated);
    let json = serde_json::to_string(&without_terms).unwrap();
    assert!(json.contains(r#""rig_kind":"remote""#), "{json}");
}

#[test]
fn a_manifest_keeps_fields_a_recipe_alone_would_refuse() {
    // The recipe refuses unknown fields in a sweep plan; flattened in a manifest, the
    // manifest's own fields and a later build's additions are not the recipe's business.
    let mut json: serde_json::Value = serde_json::from_str(MANIFEST_V4_SIMULATED).unwrap();
    json.as_object_mut()
        .unwrap()
        .insert("added_by_a_later_build".into(), 7.into());
    let read: Manifest = serde_json::from_value(json).unwrap();
    assert_eq!(read, manifest());
}
