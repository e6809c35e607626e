//! A custom law's cost to the REALTIME loop, side by side in one run: the period error
//! (p50, p99, max) of REALTIME runs of the built-in Syn-TDE-NFTSMC and of the example
//! Syn-TDE-NFTSMC WebAssembly module (`target/custom-laws/syn_tde_nftsmc.wasm`) on the
//! paper's path, on the release `ckcmd`, the two arms interleaved round by round so the
//! machine's drift falls on both; the machine's own spin-loop jitter as the baseline.
//!
//! `cargo bench -p ckcm-server --bench custom_law` (add `-- --quick` for 5 s runs and 2
//! rounds). The example modules come from `examples/custom-laws/build.sh`.

use ckcm_proto::v1 as pb;
use ckcm_testkit::figures::{machine_jitter, print_timing, quantile, us};
use ckcm_testkit::{Setup, grpc};
use pb::controller_service_client::ControllerServiceClient;
use tonic::transport::Channel;

/// The example Syn-TDE-NFTSMC module's bytes.
fn example_module() -> Vec<u8> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../target/custom-laws/syn_tde_nftsmc.wasm");
    std::fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}: build the example modules with examples/custom-laws/build.sh (scripts/test --setup-only)",
            path.display()
        )
    })
}

/// A controller of the example module on sim0, its parameters at their defaults.
async fn custom_controller(ch: &Channel, module: Vec<u8>) -> pb::Controller {
    let spec = pb::ControllerSpec {
        gains: Some(pb::LawGains {
            gains: Some(pb::law_gains::Gains::Custom(pb::CustomLaw {
                module,
                ..Default::default()
            })),
        }),
        period_s: ckcm_control::params::PAPER_PERIOD_S,
        ..Default::default()
    };
    ControllerServiceClient::new(ch.clone())
        .create_controller(pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Spec(spec)),
            preset_switching: None,
        })
        .await
        .expect("the example module is taken")
        .into_inner()
}

/// One REALTIME run of `controller_id` on the paper's path; its loop timing.
async fn realtime_run(ch: &Channel, controller_id: &str, duration_s: f64) -> pb::LoopTiming {
    let request = grpc::paper_run(controller_id, duration_s, pb::Clock::Realtime, 60.0);
    let run = grpc::start_run(ch, request).await.expect("the run starts");
    let ended = grpc::wait_run(ch, &run.id).await;
    assert_eq!(ended.end_reason(), pb::EndReason::Completed, "{ended:?}");
    ended.timing.expect("REALTIME timing")
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    quantile(&v, 0.5)
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (duration_s, rounds) = if quick { (5.0, 2) } else { (10.0, 3) };
    let module = example_module();

    let (gaps, total, max) = machine_jitter(duration_s);
    println!(
        "machine: a spin loop alone saw {gaps} gaps > 50 µs in {duration_s} s, {:.1} ms in all, the longest {}",
        total * 1e3,
        us(max)
    );
    let daemon = Setup::new("bench-custom-law")
        .toml("[server]\ncpu_wakeup_latency_us = 0\n")
        .start_binary(env!("CARGO_BIN_EXE_ckcmd"))
        .await;
    let ch = daemon.channel().await;
    let builtin = grpc::create_preset(&ch, "sim0", pb::Law::SynTdeNftsmc).await;
    let custom = custom_controller(&ch, module).await;
    let arms = [
        ("built-in Syn-TDE-NFTSMC", builtin.id.as_str()),
        ("example module syn_tde_nftsmc.wasm", custom.id.as_str()),
    ];
    let mut p99 = vec![Vec::new(); arms.len()];
    let mut p50 = vec![Vec::new(); arms.len()];
    for round in 0..rounds {
        for (arm, (label, id)) in arms.iter().enumerate() {
            let t = realtime_run(&ch, id, duration_s).await;
            print_timing(&format!("round {round}, {label}"), &t);
            p99[arm].push(t.period_error_p99_s);
            p50[arm].push(t.period_error_p50_s);
        }
    }
    let baseline = median(&p99[0]);
    for (arm, (label, _)) in arms.iter().enumerate() {
        let m = median(&p99[arm]);
        println!(
            "{label}: period error p50 {} p99 {} (medians of {rounds} runs of {duration_s} s; p99 ratio to the built-in: {:.2})",
            us(median(&p50[arm])),
            us(m),
            m / baseline
        );
    }
}
