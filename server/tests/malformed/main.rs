//! Throws at least 10,000 random and malformed requests at the daemon's conversion and
//! validation layer through the gRPC service traits, called directly (no network).
//!
//! Properties, for every request:
//! - nothing panics, on the calling thread or any other (a panic hook counts them);
//! - a rejection is INVALID_ARGUMENT, NOT_FOUND, FAILED_PRECONDITION, RESOURCE_EXHAUSTED
//!   or OUT_OF_RANGE;
//! - an INVALID_ARGUMENT message is `field: rule` parts joined by `; `, each field a real
//!   field path of that request (the lists below are derived from proto/ckcm/v1/*.proto);
//! - a rejection changes nothing: rigs, controllers (ids and specs) and runs (ids and
//!   configuration) listed before and after are the same;
//! - an accepted request holds no NaN or infinity.
//!
//! A fraction of the requests is valid, so the accepted path (and requests against a
//! running run) is exercised too; every run started is stopped and waited for. The
//! safety requests (Heartbeat, EStop, ResetRig, the lease RPCs) are among them; an
//! accepted e-stop or a run that tripped is reset, an acquired lease released, so that
//! later cases are not refused for a latch or a lease.
//!
//! `CKCM_PROPTEST_SEED=N` changes the (otherwise fixed) seed.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::future::Future;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use ckcm_proto::v1 as pb;
use ckcm_server::config::{DaemonConfig, Overrides};
use ckcm_server::daemon::{Daemon, SimulationOverrides};
use ckcm_server::router::Api;
use ckcm_testkit::ScratchDir;
use pb::controller_service_server::ControllerService;
use pb::recording_service_server::RecordingService;
use pb::rig_service_server::RigService;
use pb::run_service_server::RunService;
use pb::safety_service_server::SafetyService;
use pb::telemetry_service_server::TelemetryService;
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::sample::select;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use tonic::{Code, Request, Status};

/// Cases of each of the four properties.
const CASES_PER_PROPERTY: u32 = 2_500;
/// A valid run longer than this many ticks is shortened, to keep the test fast (a
/// controller may validly have a tiny period).
const MAX_TEST_TICKS: f64 = 5_000.0;
/// Longest any one call may take.
const CALL_TIMEOUT: Duration = Duration::from_secs(30);

static PANICS: AtomicUsize = AtomicUsize::new(0);

mod cases;
mod fields;
mod harness;
mod strategy_requests;
mod strategy_runs;

use fields::*;
use harness::*;
use strategy_requests::*;
use strategy_runs::*;

fn runner(seed: u64) -> TestRunner {
    TestRunner::new(Config {
        cases: CASES_PER_PROPERTY,
        // Nothing is written into the repository.
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(seed),
        max_shrink_iters: 256,
        ..Config::default()
    })
}

/// Runs one property from `seed`; its failure, if any, as text.
fn check<T: std::fmt::Debug>(
    seed: u64,
    strategy: BoxedStrategy<T>,
    test: impl Fn(T) -> CaseResult,
) -> Result<(), String> {
    runner(seed).run(&strategy, test).map_err(|e| e.to_string())
}

#[test]
fn malformed_requests_are_refused_by_name_and_change_nothing() {
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        PANICS.fetch_add(1, Ordering::SeqCst);
        default_hook(info);
    }));
    let seed = std::env::var("CKCM_PROPTEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x636b_636d);
    let dir = ScratchDir::new("malformed-requests");
    let mut config = DaemonConfig::load(
        None,
        std::iter::empty(),
        &Overrides {
            data_dir: Some(dir.path().to_path_buf()),
            ..Overrides::default()
        },
    )
    .expect("default configuration");
    // No SCHED_FIFO spinning on a shared machine; a second rig for the accelerated cap.
    config.server.realtime_priority = 0;
    config.server.max_accelerated_runs = 1;
    let sim0 = config.rigs["sim0"].clone();
    config.rigs.insert("sim1".into(), sim0);
    let h = Harness {
        rt: tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .expect("runtime"),
        api: Api::new(Daemon::new(config)),
        book: RefCell::new(Book::default()),
    };
    let started = Instant::now();
    let results = [
        (
            "CreateController",
            check(seed, create_request(), |r| h.create(r)),
        ),
        (
            "UpdateController",
            check(seed + 1, update_case(), |c| h.update(c)),
        ),
        ("StartRun", check(seed + 2, start_case(), |c| h.start(c))),
        ("others", check(seed + 3, other(), |o| h.other(o))),
    ];
    let elapsed = started.elapsed();
    let book = h.book.borrow();
    let total: usize = book.cases.values().sum();
    println!(
        "malformed_requests: {total} requests in {:.1} s (seed {seed}); cases {:?}; outcomes {:?}",
        elapsed.as_secs_f64(),
        book.cases,
        book.outcomes
    );
    let failed: Vec<String> = results
        .iter()
        .filter_map(|(name, r)| {
            r.as_ref()
                .err()
                .map(|e| format!("property {name} failed: {e}"))
        })
        .collect();
    assert!(failed.is_empty(), "{}", failed.join("\n\n"));
    let runs = h
        .call(RunService::list_runs(
            &h.api,
            Request::new(pb::ListRunsRequest::default()),
        ))
        .expect("list runs")
        .runs;
    assert!(runs.iter().all(|r| r.state == pb::RunState::Ended as i32));
    assert_eq!(
        PANICS.load(Ordering::SeqCst),
        0,
        "panics (see the output above)"
    );
    assert!(total >= 10_000, "only {total} cases ran");
    drop(book);
    drop(h);
    drop(dir);
}
