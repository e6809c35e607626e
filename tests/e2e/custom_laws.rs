//! Custom laws through the server: modules that trap, overrun, write NaN, grab memory,
//! miss an export, speak another ABI or are too large are each refused at
//! CreateController with their reason and nothing is created; a module that passes the
//! dry run but traps later ends its run CONTROLLER_FAULT at that tick with the rig safe
//! and latched; the example Syn-TDE-NFTSMC module tracks the paper's path within 1 % of
//! the built-in law; a hot swap to the example PD module at a tick replays bit for bit;
//! 16 custom controllers created and deleted leave the daemon's memory bounded.
//!
//! The fault modules are WebAssembly text assembled here (`wat`): a PD law with the
//! gains of Table 2's LINEAR, τ = M̄ (q̈_d + K_D ė + K_P e), with one fault spliced in.

use ckcm_proto::v1 as pb;
use ckcm_testkit::{Setup, grpc};
use pb::controller_service_client::ControllerServiceClient;
use tonic::Code;
use tonic::transport::Channel;

/// Where the I/O block sits in the test modules' memory.
const IO: usize = 1024;
/// Where their parameter table sits.
const TABLE: usize = 4096;

/// One parameter table entry: name[24], default, min, max (f64, little-endian), as
/// WebAssembly text data.
fn param_entry(name: &str, default: f64, min: f64, max: f64) -> String {
    let mut bytes = name.as_bytes().to_vec();
    bytes.resize(24, 0);
    for v in [default, min, max] {
        bytes.extend(v.to_le_bytes());
    }
    bytes.iter().map(|b| format!("\\{b:02x}")).collect()
}

/// What to change in the test law.
#[derive(Clone, Copy, Default)]
struct Variant<'a> {
    /// The ABI version the module claims (0: 1).
    abi: i32,
    /// WebAssembly text run at the start of every `ckcm_step`.
    before_step: &'a str,
    /// Leave `ckcm_step` out.
    no_step: bool,
    /// A constant that makes the module's bytes (and digest) its own.
    salt: u32,
}

/// The test law (a PD with LINEAR's gains, parameters `kp` and `kd` with Table 2's
/// defaults) with `v` applied, assembled.
fn law_module(v: Variant<'_>) -> Vec<u8> {
    // The I/O block's fields (docs/custom-laws.md), at IO.
    let (q, q_dot, q_d, q_dot_d, q_ddot_d, params, force) = (16, 144, 272, 400, 528, 784, 1040);
    let at = |field: usize| IO + field;
    let joint = |j: usize| {
        let o = 8 * j;
        format!(
            "(f64.store (i32.const {f})
               (f64.mul (f64.const 0.1)
                 (f64.add
                   (f64.add (f64.load (i32.const {qdd}))
                            (f64.mul (f64.load (i32.const {kd}))
                                     (f64.sub (f64.load (i32.const {qdd_d})) (f64.load (i32.const {qd})))))
                   (f64.mul (f64.load (i32.const {kp}))
                            (f64.sub (f64.load (i32.const {qdes})) (f64.load (i32.const {qq})))))))",
            f = at(force) + o,
            qdd = at(q_ddot_d) + o,
            kd = at(params) + 8,
            qdd_d = at(q_dot_d) + o,
            qd = at(q_dot) + o,
            kp = at(params),
            qdes = at(q_d) + o,
            qq = at(q) + o,
        )
    };
    let step = if v.no_step {
        String::new()
    } else {
        format!(
            "(func (export \"ckcm_step\") (result i32) {} {} {} (i32.const 0))",
            v.before_step,
            joint(0),
            joint(1)
        )
    };
    let text = format!(
        "(module
           (memory (export \"memory\") 1)
           (global $salt i32 (i32.const {salt}))
           (func (export \"ckcm_abi_version\") (result i32) (i32.const {abi}))
           (func (export \"ckcm_init\") (param i32 f64) (result i32) (i32.const 0))
           (func (export \"ckcm_io\") (result i32) (i32.const {IO}))
           (func (export \"ckcm_param_count\") (result i32) (i32.const 2))
           (func (export \"ckcm_param_table\") (result i32) (i32.const {TABLE}))
           (data (i32.const {TABLE}) \"{kp}{kd}\")
           {step})",
        salt = v.salt,
        abi = if v.abi == 0 { 1 } else { v.abi },
        kp = param_entry("kp", 7.704e3, 0.0, 1e6),
        kd = param_entry("kd", 200.0, 0.0, 1e4),
    );
    wat::parse_str(&text).unwrap_or_else(|e| panic!("the test module assembles: {e}\n{text}"))
}

/// The example module `name` (`target/custom-laws/NAME.wasm`, built by
/// `examples/custom-laws/build.sh`).
fn example_module(name: &str) -> Vec<u8> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../target/custom-laws")
        .join(format!("{name}.wasm"));
    std::fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}: the example modules are built by `scripts/test --setup-only` (examples/custom-laws/build.sh)",
            path.display()
        )
    })
}

/// A ControllerSpec of a custom law: `module` with `params`, Table 2's period.
fn custom_spec(module: Vec<u8>, params: &[(&str, f64)], fuel_per_tick: u64) -> pb::ControllerSpec {
    pb::ControllerSpec {
        gains: Some(pb::LawGains {
            gains: Some(pb::law_gains::Gains::Custom(pb::CustomLaw {
                module,
                params: params.iter().map(|(k, v)| ((*k).to_owned(), *v)).collect(),
                fuel_per_tick,
            })),
        }),
        period_s: ckcm_control::params::PAPER_PERIOD_S,
        ..Default::default()
    }
}

/// CreateController of `spec` on sim0.
async fn create(
    channel: &Channel,
    spec: pb::ControllerSpec,
) -> Result<pb::Controller, tonic::Status> {
    ControllerServiceClient::new(channel.clone())
        .create_controller(pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Spec(spec)),
            preset_switching: None,
        })
        .await
        .map(|r| r.into_inner())
}

async fn list(channel: &Channel) -> Vec<pb::Controller> {
    ControllerServiceClient::new(channel.clone())
        .list_controllers(pb::ListControllersRequest::default())
        .await
        .unwrap()
        .into_inner()
        .controllers
}

async fn delete(channel: &Channel, id: &str) {
    ControllerServiceClient::new(channel.clone())
        .delete_controller(pb::DeleteControllerRequest {
            controller_id: id.into(),
        })
        .await
        .unwrap();
}

/// The module files the daemon keeps.
fn module_files(daemon: &impl DataDir) -> Vec<String> {
    match std::fs::read_dir(daemon.data_dir().join("modules")) {
        Ok(entries) => entries
            .filter_map(Result::ok)
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => Vec::new(),
    }
}

/// A module refused at CreateController: its case, bytes, parameters, the status code
/// and words its message holds.
type Refusal<'a> = (&'a str, Vec<u8>, &'a [(&'a str, f64)], Code, &'a [&'a str]);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn broken_modules_are_refused_at_create_with_their_reason_and_nothing_is_created() {
    let daemon = Setup::new("custom-refused").start().await;
    let channel = daemon.channel().await;
    let mut oversized = law_module(Variant::default());
    // A custom section (id 0) of 1 MiB: a valid module past the cap.
    let payload = 1 << 20;
    oversized.push(0);
    let mut size = payload + 2;
    loop {
        let byte = (size & 0x7f) as u8;
        size >>= 7;
        oversized.push(if size == 0 { byte } else { byte | 0x80 });
        if size == 0 {
            break;
        }
    }
    oversized.extend([1, b'x']);
    oversized.resize(oversized.len() + payload, 0);
    let grab = "(drop (memory.grow (i32.const 64)))";
    let cases: Vec<Refusal> = vec![
        (
            "trap",
            law_module(Variant {
                before_step: "unreachable",
                ..Variant::default()
            }),
            &[],
            Code::FailedPrecondition,
            &["dry run", "halted at tick 0 (t = 0 s)", "custom law trap"],
        ),
        (
            "overrun",
            law_module(Variant {
                before_step: "(loop $forever (br $forever))",
                ..Variant::default()
            }),
            &[],
            Code::FailedPrecondition,
            &["halted at tick 0", "custom law budget_exceeded"],
        ),
        (
            "NaN force",
            law_module(Variant {
                before_step: "(f64.store (i32.const 2064) (f64.const nan)) (return (i32.const 0))",
                ..Variant::default()
            }),
            &[],
            Code::FailedPrecondition,
            &["halted at tick 0", "custom law non_finite", "force[0]"],
        ),
        (
            "memory grab",
            law_module(Variant {
                before_step: grab,
                ..Variant::default()
            }),
            &[],
            Code::FailedPrecondition,
            &["halted at tick 0", "custom law memory_limit"],
        ),
        (
            "missing export",
            law_module(Variant {
                no_step: true,
                ..Variant::default()
            }),
            &[],
            Code::InvalidArgument,
            &["spec.gains.custom.module: missing export `ckcm_step`"],
        ),
        (
            "wrong ABI version",
            law_module(Variant {
                abi: 2,
                ..Variant::default()
            }),
            &[],
            Code::InvalidArgument,
            &["spec.gains.custom.module: abi version 2, this daemon speaks 1"],
        ),
        (
            "oversized",
            oversized,
            &[],
            Code::InvalidArgument,
            &["spec.gains.custom.module: 1.0 MiB, the cap is 1 MiB"],
        ),
        (
            "undeclared parameter",
            law_module(Variant::default()),
            &[("kq", 1.0)],
            Code::InvalidArgument,
            &["spec.gains.custom.params.kq: not declared by the module (it declares: kp, kd)"],
        ),
        (
            "parameter out of range",
            law_module(Variant::default()),
            &[("kd", -5.0)],
            Code::InvalidArgument,
            &["spec.gains.custom.params.kd: must be in [0, 10000], got -5"],
        ),
    ];
    for (name, module, params, code, words) in cases {
        let refused = create(&channel, custom_spec(module, params, 0))
            .await
            .expect_err(name);
        assert_eq!(refused.code(), code, "{name}: {}", refused.message());
        for w in words {
            assert!(
                refused.message().contains(w),
                "{name}: `{w}` not in `{}`",
                refused.message()
            );
        }
        assert!(
            list(&channel).await.is_empty(),
            "{name}: nothing is created"
        );
        assert!(
            module_files(&daemon).is_empty(),
            "{name}: no module is kept"
        );
    }
    // The daemon is unharmed: the plain module is taken.
    let created = create(
        &channel,
        custom_spec(law_module(Variant::default()), &[], 0),
    )
    .await
    .unwrap();
    assert_eq!(created.law(), pb::Law::Custom);
    assert_eq!(list(&channel).await.len(), 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_custom_controller_shows_its_module_parameters_and_dry_run_never_its_bytes() {
    let daemon = Setup::new("custom-view").start().await;
    let channel = daemon.channel().await;
    let module = law_module(Variant::default());
    let sha = ckcm_custom_law::LawModule::compile(&module)
        .unwrap()
        .sha256()
        .to_owned();
    let created = create(
        &channel,
        custom_spec(module.clone(), &[("kd", 150.0)], 50_000),
    )
    .await
    .unwrap();
    let got = ControllerServiceClient::new(channel.clone())
        .get_controller(pb::GetControllerRequest {
            controller_id: created.id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(got, created);
    let custom = got.custom.clone().expect("a custom law's view");
    assert_eq!(custom.module_sha256, sha);
    assert_eq!(custom.module_size_bytes, module.len() as u64);
    let declared: Vec<_> = custom
        .declared_params
        .iter()
        .map(|d| (d.name.as_str(), d.default, d.min, d.max))
        .collect();
    assert_eq!(
        declared,
        [
            ("kp", Some(7.704e3), 0.0, 1e6),
            ("kd", Some(200.0), 0.0, 1e4)
        ]
    );
    assert_eq!(custom.params.len(), 2);
    assert_eq!((custom.params["kp"], custom.params["kd"]), (7.704e3, 150.0));
    assert_eq!(custom.fuel_per_tick, 50_000);
    let dry = custom.dry_run.expect("the dry run's result");
    assert_eq!((dry.ticks, dry.trajectory.as_str()), (1000, "paper"));
    assert_eq!(dry.duration_s, 1.0);
    assert!(
        dry.aate_mm.len() == 2 && dry.aate_mm.iter().all(|e| e.is_finite() && *e > 0.0),
        "{:?}",
        dry.aate_mm
    );
    let Some(pb::law_gains::Gains::Custom(law)) = got.spec.unwrap().gains.unwrap().gains else {
        panic!("a custom spec")
    };
    assert!(law.module.is_empty(), "the bytes are never echoed");
    assert_eq!(law.params.len(), 1, "the parameters given, as given");
    assert_eq!(law.fuel_per_tick, 50_000);
    assert_eq!(module_files(&daemon), [format!("{sha}.wasm")]);
    // An update to a module that fails its dry run changes nothing.
    let trap = law_module(Variant {
        before_step: "unreachable",
        ..Variant::default()
    });
    let refused = grpc::update_controller(&channel, None, &created.id, custom_spec(trap, &[], 0))
        .await
        .unwrap_err();
    assert_eq!(
        refused.code(),
        Code::FailedPrecondition,
        "{}",
        refused.message()
    );
    assert!(
        refused.message().contains("custom law trap"),
        "{}",
        refused.message()
    );
    let unchanged = ControllerServiceClient::new(channel.clone())
        .get_controller(pb::GetControllerRequest {
            controller_id: created.id.clone(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(unchanged, created);
    assert_eq!(
        module_files(&daemon),
        [format!("{sha}.wasm")],
        "the refused module is not kept"
    );
    // A second controller of the same module shares it; the module goes with the last.
    let second = create(&channel, custom_spec(module, &[], 0)).await.unwrap();
    assert_eq!(module_files(&daemon).len(), 1);
    delete(&channel, &created.id).await;
    assert_eq!(module_files(&daemon).len(), 1, "still named by the second");
    delete(&channel, &second.id).await;
    assert!(
        module_files(&daemon).is_empty(),
        "freed with the last controller"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_law_that_faults_after_its_dry_run_ends_its_run_controller_fault_at_that_tick_in_the_safe_state()
 {
    let daemon = Setup::new("custom-late-fault").start().await;
    let channel = daemon.channel().await;
    // Fine for the dry run's 1 s; traps at the first tick past t = 1.5 s.
    let late =
        format!("(if (f64.gt (f64.load (i32.const {IO})) (f64.const 1.5)) (then unreachable))");
    let controller = create(
        &channel,
        custom_spec(
            law_module(Variant {
                before_step: &late,
                ..Variant::default()
            }),
            &[],
            0,
        ),
    )
    .await
    .expect("the dry run passes");
    let run = grpc::start_run(
        &channel,
        grpc::paper_run(&controller.id, 3.0, pb::Clock::Accelerated, 60.0),
    )
    .await
    .unwrap();
    let ended = grpc::wait_run(&channel, &run.id).await;
    // t = tick · L: tick 1500 is t = 1.49985 s, tick 1501 the first past 1.5 s.
    let fault_tick = 1501;
    assert_eq!(
        ended.end_reason(),
        pb::EndReason::ControllerFault,
        "{}",
        ended.fault
    );
    let halt = ended.halt.clone().expect("the halt");
    assert_eq!(halt.rule(), pb::HaltRule::ControllerFault);
    assert_eq!((halt.tick, halt.trigger_tick), (fault_tick, fault_tick));
    assert!(
        ended.fault.contains(&format!("at tick {fault_tick}"))
            && ended.fault.contains("custom law trap"),
        "{}",
        ended.fault
    );
    assert_eq!(ended.ticks_done, fault_tick + 1);
    let samples = grpc::recording(&channel, &run.id).await;
    let last = samples.last().unwrap();
    assert_eq!(last.tick, fault_tick);
    assert_eq!(last.force_n, [0.0, 0.0], "the safe state: zero force");
    assert!(
        samples[..samples.len() - 1]
            .iter()
            .all(|s| s.force_n.iter().all(|f| f.is_finite()))
    );
    // Latched like a limit trip: nothing starts until ResetRig.
    let rig = grpc::get_rig(&channel, "sim0").await.unwrap();
    assert_eq!(rig.state(), pb::RigState::Faulted);
    let refused = grpc::start_run(
        &channel,
        grpc::paper_run(&controller.id, 1.0, pb::Clock::Accelerated, 60.0),
    )
    .await
    .unwrap_err();
    assert_eq!(
        refused.code(),
        Code::FailedPrecondition,
        "{}",
        refused.message()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_example_syn_tde_nftsmc_module_tracks_the_paper_path_within_1_percent_of_the_built_in()
{
    let daemon = Setup::new("custom-example").start().await;
    let channel = daemon.channel().await;
    let duration_s = 4.0;
    let custom = create(
        &channel,
        custom_spec(example_module("syn_tde_nftsmc"), &[], 0),
    )
    .await
    .unwrap();
    let run = grpc::start_run(
        &channel,
        grpc::paper_run(&custom.id, duration_s, pb::Clock::Accelerated, 60.0),
    )
    .await
    .unwrap();
    let custom_end = grpc::wait_run(&channel, &run.id).await;
    assert_eq!(
        custom_end.end_reason(),
        pb::EndReason::Completed,
        "{}",
        custom_end.fault
    );
    let builtin = grpc::create_preset(&channel, "sim0", pb::Law::SynTdeNftsmc).await;
    let run = grpc::start_run(
        &channel,
        grpc::paper_run(&builtin.id, duration_s, pb::Clock::Accelerated, 60.0),
    )
    .await
    .unwrap();
    let builtin_end = grpc::wait_run(&channel, &run.id).await;
    let (ours, theirs) = (
        custom_end.metrics.unwrap().aate_mm,
        builtin_end.metrics.unwrap().aate_mm,
    );
    println!(
        "AATE over {duration_s} s of the paper's path: module {ours:?} mm, built-in {theirs:?} mm"
    );
    for (a, b) in ours.iter().zip(&theirs) {
        assert!(
            (a - b).abs() <= 0.01 * b,
            "joint AATE {a} mm is not within 1 % of the built-in's {b} mm"
        );
    }
}

/// Where a daemon (in-process or the real binary) keeps its files.
trait DataDir {
    fn data_dir(&self) -> std::path::PathBuf;
}

impl DataDir for ckcm_testkit::Daemon {
    fn data_dir(&self) -> std::path::PathBuf {
        ckcm_testkit::Daemon::data_dir(self)
    }
}

impl DataDir for ckcm_testkit::Ckcmd {
    fn data_dir(&self) -> std::path::PathBuf {
        ckcm_testkit::Ckcmd::data_dir(self)
    }
}

// The real binary, so that its resident memory is the daemon's alone (an in-process
// daemon shares the test process with every other e2e test running beside it).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sixteen_custom_controllers_created_and_deleted_leave_memory_bounded() {
    let daemon = Setup::new("custom-memory")
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let pid = daemon.pid();
    let rss_mib = || ckcm_testkit::figures::rss_mib(pid);
    let channel = daemon.channel().await;
    let mut salt = 0;
    let mut round = async |channel: &Channel| {
        let mut ids = Vec::new();
        for _ in 0..16 {
            salt += 1;
            let module = law_module(Variant {
                salt,
                ..Variant::default()
            });
            ids.push(
                create(channel, custom_spec(module, &[], 0))
                    .await
                    .unwrap()
                    .id,
            );
        }
        for id in ids {
            delete(channel, &id).await;
        }
    };
    // The first round warms the runtime (its engine, code memory, thread pools).
    round(&channel).await;
    let before = rss_mib();
    for _ in 0..3 {
        round(&channel).await;
        assert!(list(&channel).await.is_empty());
        assert!(module_files(&daemon).is_empty(), "every module is freed");
    }
    let after = rss_mib();
    println!(
        "RSS after 16 custom controllers created and deleted once {before:.1} MiB, after 3 more rounds of 16 {after:.1} MiB (+{:.1})",
        after - before
    );
    // 48 modules held at once would be several MiB of compiled code and instances; the
    // margin is well under that, and over the allocator's noise.
    assert!(
        after - before < 4.0,
        "RSS grew {:.1} MiB over 48 created and deleted custom controllers",
        after - before
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_hot_swap_to_the_pd_module_at_a_tick_is_recorded_with_the_module_and_replays_bit_for_bit()
{
    let daemon = Setup::new("custom-swap").start().await;
    let channel = daemon.channel().await;
    let first = law_module(Variant::default());
    let pd = example_module("pd");
    let controller = create(&channel, custom_spec(first, &[], 0)).await.unwrap();
    let first_sha = controller.custom.clone().unwrap().module_sha256;
    // 2,000 RK4 substeps a tick: the accelerated run lasts long enough for the swap
    // (its compile and dry run included) to reach it mid-run.
    let mut start = grpc::paper_run(&controller.id, 4.0, pb::Clock::Accelerated, 60.0);
    start.simulation = Some(pb::SimulationOptions {
        substeps: 2000,
        ..Default::default()
    });
    let run = grpc::start_run(&channel, start).await.unwrap();
    let reply = grpc::update_controller(
        &channel,
        None,
        &controller.id,
        custom_spec(pd.clone(), &[("kd", 30.0)], 0),
    )
    .await
    .unwrap();
    assert!(reply.applied_to_run, "the run ended before the swap");
    let swapped = reply.controller.unwrap().custom.unwrap();
    assert_ne!(swapped.module_sha256, first_sha);
    assert_eq!(swapped.params["kd"], 30.0);
    let ended = grpc::wait_run(&channel, &run.id).await;
    assert_eq!(
        ended.end_reason(),
        pb::EndReason::Completed,
        "{}",
        ended.fault
    );
    assert_eq!(ended.updates, 1);
    assert!(reply.effective_tick > 0 && reply.effective_tick < ended.ticks_done);

    let path = daemon
        .data_dir()
        .join("runs")
        .join(format!("{}.mcap", run.id));
    let recording = ckcm_recording::read(&path).unwrap();
    let shas: Vec<&String> = recording.law_modules.keys().collect();
    let mut want = vec![&first_sha, &swapped.module_sha256];
    want.sort();
    assert_eq!(shas, want, "both modules are in the recording");
    assert_eq!(recording.law_modules[&swapped.module_sha256], pd);
    let update = recording.updates().next().expect("the swap's event");
    assert_eq!(update.tick, reply.effective_tick);
    let report = ckcm_recording::replay::replay(&recording).unwrap();
    assert_eq!(report.mismatch, None);
    assert_eq!((report.compared, report.updates), (ended.ticks_done, 1));
    // Not vacuous: without the swap the run is not reproduced from its tick on.
    let mut without = recording.clone();
    without.events.clear();
    let mismatch = ckcm_recording::replay::replay(&without)
        .unwrap()
        .mismatch
        .expect("a mismatch");
    assert_eq!(mismatch.tick, reply.effective_tick, "{mismatch}");
    // The first module is named by no controller now: it left the store and the disk.
    assert_eq!(
        module_files(&daemon),
        [format!("{}.wasm", swapped.module_sha256)]
    );
}
