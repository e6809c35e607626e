//! The safety figures: ticks from trigger to safe state for each outside cause (e-stop,
//! stop, lease take-over) and each limit trip, and how late a lapsed heartbeat is
//! noticed against its window. In-process daemon, REALTIME 1 kHz runs on the simulated
//! rig; run with `cargo bench -p ckcm-server --bench safety` (`-- --quick`: fewer runs).

use std::sync::Arc;
use std::time::Duration;

use ckcm_control::LawKind;
use ckcm_engine::reproduction::{PaperOptions, paper_controller};
use ckcm_plant_sim::TrajectorySpec;
use ckcm_server::config::{DaemonConfig, Overrides};
use ckcm_server::daemon::{ControllerId, Daemon, Id, SimulationOverrides, StartRun};
use ckcm_server::run::ClockMode;

fn daemon(dir: &std::path::Path) -> Arc<Daemon> {
    let overrides = Overrides {
        data_dir: Some(dir.to_path_buf()),
        ..Overrides::default()
    };
    Daemon::new(DaemonConfig::load(None, Vec::new(), &overrides).expect("defaults load"))
}

fn request(controller_id: &str, duration_s: f64, window_s: f64) -> StartRun {
    StartRun {
        controller_id: ControllerId::from_checked(controller_id.to_owned()),
        trajectory: TrajectorySpec::Paper,
        duration_s,
        clock: ClockMode::Realtime,
        simulation: SimulationOverrides::default(),
        heartbeat_window_s: Some(window_s),
        lease_id: None,
    }
}

async fn until_tick(d: &Daemon, run_id: &str, tick: u64) {
    while d.get_run(run_id).unwrap().ticks_done < tick {
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

/// Waits for the run's end; the ticks from its halt's trigger to its safe state.
async fn ticks_to_safe_state(d: &Daemon, run_id: &str) -> f64 {
    let ended = d.wait_run(run_id).await.unwrap().ended.unwrap();
    let halt = ended.halt.unwrap();
    (halt.tick - halt.trigger_tick) as f64
}

fn summary(label: &str, values: &mut [f64], unit: &str) {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    println!(
        "{label}: n = {n}, min {:.3}{unit}, median {:.3}{unit}, max {:.3}{unit}",
        values[0],
        values[n / 2],
        values[n - 1]
    );
}

#[tokio::main]
async fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let dir = std::env::temp_dir().join(format!("ckcm-bench-safety-{}", std::process::id()));
    let d = daemon(&dir);
    let controller = paper_controller(LawKind::SynTdeNftsmc, &PaperOptions::default());
    let id = d.create_controller("sim0", controller).unwrap().id;
    let repeats = if quick { 5 } else { 20 };

    // Outside causes: ticks between the request's arrival and the zero-force tick.
    let mut estop = Vec::new();
    let mut stop = Vec::new();
    let mut take_over = Vec::new();
    for i in 0..repeats {
        let run = d.start_run(request(&id, 30.0, 60.0)).unwrap();
        until_tick(&d, &run.id, 100 + 37 * i).await;
        d.estop(Some("sim0"), "bench", ckcm_server::wall_clock::unix_now())
            .await
            .unwrap();
        estop.push(ticks_to_safe_state(&d, &run.id).await);
        d.reset_rig("sim0", "bench").unwrap();

        let run = d.start_run(request(&id, 30.0, 60.0)).unwrap();
        until_tick(&d, &run.id, 100 + 37 * i).await;
        d.stop_run(&run.id, None).unwrap();
        stop.push(ticks_to_safe_state(&d, &run.id).await);

        let lease = d.acquire_lease("sim0", "a", Some(60.0), false).unwrap();
        let mut r = request(&id, 30.0, 60.0);
        r.lease_id = Some(lease.id.clone());
        let run = d.start_run(r).unwrap();
        until_tick(&d, &run.id, 100 + 37 * i).await;
        let new = d.acquire_lease("sim0", "b", Some(60.0), true).unwrap();
        take_over.push(ticks_to_safe_state(&d, &run.id).await);
        d.release_lease(&new.id).unwrap();
        d.reset_rig("sim0", "bench").unwrap();
    }
    summary("e-stop, ticks from request to zero force", &mut estop, "");
    summary("StopRun, ticks from request to zero force", &mut stop, "");
    summary(
        "lease take-over, ticks from request to zero force",
        &mut take_over,
        "",
    );

    // A lapsed heartbeat: how long after its window the loop noticed, against the window.
    for window_s in [0.01, 0.1, 1.0] {
        let mut late_ms = Vec::new();
        for _ in 0..(if quick { 3 } else { 10 }) {
            let run = d.start_run(request(&id, 30.0, window_s)).unwrap();
            let ended = d.wait_run(&run.id).await.unwrap().ended.unwrap();
            let halt = ended.halt.unwrap();
            assert_eq!(halt.rule, ckcm_engine::HaltRule::HeartbeatLost);
            late_ms.push(halt.value * 1e3);
            d.reset_rig("sim0", "bench").unwrap();
        }
        summary(
            &format!("heartbeat window {window_s} s, noticed after the window by"),
            &mut late_ms,
            " ms",
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
