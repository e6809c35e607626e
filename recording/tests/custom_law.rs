//! A custom-law run in its recording: the module's bytes and SHA-256 are attached when
//! the run starts (and when a swap brings a module in), read back, and the replay runs
//! the same module bit for bit.

use std::path::PathBuf;

use ckcm_control::{Controller, CustomLawParams, LawKind, LawParams};
use ckcm_custom_law::{LawModule, ModuleStore, sha256_hex};
use ckcm_engine::{EngineState, RunRecipe};
use ckcm_recording::outcome::{EndReason, EndRecord};
use ckcm_recording::replay::replay;
use ckcm_recording::{Manifest, RecordingWriter, RigKind, RunIdentity, UpdateEvent, read};

fn example(name: &str) -> Vec<u8> {
    let path = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target"))
        .join("custom-laws")
        .join(format!("{name}.wasm"));
    std::fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "example module {} missing ({e}): run scripts/test --setup-only",
            path.display()
        )
    })
}

fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ckcm-custom-law-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("run.mcap")
}

fn manifest(recipe: RunRecipe) -> Manifest {
    Manifest::new(
        RunIdentity {
            run_id: "run-custom".into(),
            rig_id: "sim0".into(),
            rig_kind: RigKind::Simulated,
            controller_id: "ctl-custom".into(),
            clock: "accelerated".into(),
            started_unix_s: 1_700_000_000.0,
        },
        recipe,
    )
}

fn custom_law(module: &LawModule) -> LawParams {
    LawParams::Custom(CustomLawParams {
        module_sha256: module.sha256().to_owned(),
        params: Default::default(),
        fuel_per_tick: None,
    })
}

/// Runs `manifest` as the daemon's loop would, recording to `path`: the run's own module
/// (if any) after the manifest, `swap`'s module and update event at its tick.
fn record(
    path: &std::path::Path,
    manifest: &Manifest,
    start_module: Option<&LawModule>,
    swap: Option<(u64, &LawModule, ckcm_control::ControllerConfig)>,
) -> u64 {
    let mut store = ModuleStore::new();
    for module in start_module.into_iter().chain(swap.as_ref().map(|s| s.1)) {
        store.insert(module.clone()).unwrap();
    }
    let mut engine = manifest.engine_with(&store).unwrap();
    let mut writer = RecordingWriter::create(path, manifest).unwrap();
    if let Some(module) = start_module {
        writer
            .law_module(0, module.sha256(), module.bytes())
            .unwrap();
    }
    let mut incoming = swap
        .as_ref()
        .map(|(_, _, config)| Controller::<2>::with_laws(config, &store).unwrap());
    loop {
        let tick = engine.tick();
        if let Some((at, module, config)) = &swap
            && *at == tick
        {
            writer
                .law_module(tick, module.sha256(), module.bytes())
                .unwrap();
            assert_eq!(
                engine.swap_controller_parameters(incoming.as_mut().unwrap()),
                Some(tick)
            );
            writer
                .event_update(&UpdateEvent {
                    tick,
                    caller: "alice".into(),
                    controller: config.clone(),
                    sequence: 1,
                })
                .unwrap();
        }
        match engine.step() {
            Some(sample) => writer.sample(&sample).unwrap(),
            None => break,
        }
    }
    assert_eq!(engine.state(), EngineState::Finished);
    let mut end = EndRecord::new(EndReason::Completed, None, None);
    end.ticks = engine.tick();
    end.metrics = engine.metrics().summary();
    end.updates = u64::from(swap.is_some());
    writer.finish(&end).unwrap();
    engine.tick()
}

#[test]
fn a_custom_law_run_replays_bit_for_bit_from_its_recording() {
    let bytes = example("syn_tde_nftsmc");
    let module = LawModule::compile(&bytes).unwrap();
    let mut recipe = RunRecipe::paper(LawKind::SynTdeNftsmc, 1.0);
    recipe.controller.law = custom_law(&module);
    let manifest = manifest(recipe);
    let path = scratch("start");
    assert_eq!(record(&path, &manifest, Some(&module), None), 1000);
    let recording = read(&path).unwrap();
    assert_eq!(recording.law_modules.len(), 1);
    assert_eq!(recording.law_modules[module.sha256()], bytes);
    assert_eq!(sha256_hex(&bytes), module.sha256());
    let report = replay(&recording).unwrap();
    assert_eq!(report.mismatch, None);
    assert_eq!((report.recorded, report.compared), (1000, 1000));
    // Without the module the run cannot be rebuilt, and says why.
    let mut stripped = recording.clone();
    stripped.law_modules.clear();
    let error = replay(&stripped).unwrap_err().to_string();
    assert!(
        error.contains("law.custom.module_sha256: no module"),
        "{error}"
    );
}

#[test]
fn a_module_swapped_in_at_a_tick_replays_bit_for_bit() {
    let module = LawModule::compile(&example("pd")).unwrap();
    let recipe = RunRecipe::paper(LawKind::SynTdeNftsmc, 1.0);
    let mut config = recipe.controller.clone();
    config.law = custom_law(&module);
    let manifest = manifest(recipe);
    let path = scratch("swap");
    record(&path, &manifest, None, Some((400, &module, config)));
    let recording = read(&path).unwrap();
    assert_eq!(recording.law_modules.len(), 1);
    let report = replay(&recording).unwrap();
    assert_eq!(report.mismatch, None);
    assert_eq!((report.compared, report.updates), (1000, 1));
    // A flipped bit after the swap is found at its tick.
    let mut flipped = recording.clone();
    let force = &mut flipped.samples[700].force[0];
    *force = f64::from_bits(force.to_bits() ^ 1);
    let mismatch = replay(&flipped).unwrap().mismatch.expect("a mismatch");
    assert_eq!(
        (mismatch.tick, mismatch.field.as_str()),
        (700, "force_n[0]")
    );
}

#[test]
fn a_module_attachment_whose_bytes_do_not_match_its_digest_is_refused() {
    let module = LawModule::compile(&example("pd")).unwrap();
    let manifest = manifest(RunRecipe::paper(LawKind::SynTdeNftsmc, 0.01));
    let path = scratch("digest");
    let mut writer = RecordingWriter::create(&path, &manifest).unwrap();
    writer
        .law_module(0, &"0".repeat(64), module.bytes())
        .unwrap();
    writer
        .finish(&EndRecord::new(EndReason::Completed, None, None))
        .unwrap();
    let error = read(&path).unwrap_err().to_string();
    assert!(
        error.contains(&format!(
            "law module attachment `ckcm.law_module/{}`: its bytes' SHA-256 is {}",
            "0".repeat(64),
            module.sha256()
        )),
        "{error}"
    );
}
