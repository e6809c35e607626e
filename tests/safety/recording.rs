//! A full disk: the data dir on a 2 MiB tmpfs, filled but for a little room. A REALTIME
//! run (the real `ckcmd`) and an ACCELERATED one end RECORDING_FAILED naming ENOSPC, the
//! REALTIME one safe within one tick of the failed write; the daemon stays up, the rig
//! stays latched until ResetRig, and the shutdown log says a recording is incomplete.
//! StartRun is refused below `recording.min_free_bytes`.
//!
//! Mounting needs root (as here and in CI); where `mount` fails the tests say why and
//! return early.

use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, Mutex};

use ckcm_proto::v1 as pb;
use ckcm_testkit::grpc::{self, start_run as start, wait_run as wait};
use ckcm_testkit::{Ckcmd, Connector, Daemon, Setup};
use pb::{EndReason as Reason, HaltRule as Rule};
use tonic::Code;
use tonic_health::pb::health_check_response::ServingStatus;

use crate::{CONFIG, assert_refused, controller, realtime};

/// The check off, so that only the disk itself fails the run.
const NO_FLOOR: &str = "[recording]\nmin_free_bytes = 0\n";
/// Room left on the tmpfs: the manifest and a few hundred samples.
const ROOM_BYTES: u64 = 64 * 1024;
const ENOSPC: &str = "No space left on device";

/// A tmpfs mounted on a directory, unmounted (and the directory removed) when dropped.
struct Tmpfs(PathBuf);

impl Tmpfs {
    /// Mounts a tmpfs of `size` (`2m`) on `dir`; why not, if it cannot.
    fn mount(dir: &Path, size: &str) -> Result<Tmpfs, String> {
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir)
            .output()
            .map_err(|e| format!("cannot run mount: {e}"))?;
        if !out.status.success() {
            return Err(String::from_utf8_lossy(&out.stderr).trim().to_owned());
        }
        Ok(Tmpfs(dir.to_path_buf()))
    }

    /// Fills it with one file until the disk is full, then gives `room` bytes back.
    fn fill_leaving(&self, room: u64) -> PathBuf {
        use std::io::Write as _;
        let path = self.0.join("filler");
        let mut file = std::fs::File::create(&path).unwrap();
        let block = vec![0xa5u8; 4096];
        loop {
            match file.write(&block) {
                Ok(0) => break,
                Ok(_) => {}
                Err(e) if e.raw_os_error() == Some(28) => break,
                Err(e) => panic!("filling {}: {e}", path.display()),
            }
        }
        let len = file.metadata().unwrap().len();
        file.set_len(len.saturating_sub(room)).unwrap();
        path
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).status();
        let _ = std::fs::remove_dir(&self.0);
    }
}

/// A full tmpfs on `setup`'s data dir, or `None` (with the reason printed).
fn full_disk(setup: &Setup) -> Option<Tmpfs> {
    match Tmpfs::mount(&setup.data_dir(), "2m") {
        Ok(disk) => {
            disk.fill_leaving(ROOM_BYTES);
            Some(disk)
        }
        Err(why) => {
            eprintln!("skipped: cannot mount a tmpfs ({why}); the full-disk test needs root");
            None
        }
    }
}

/// The checks both clocks share: RECORDING_FAILED with ENOSPC in the fault, in GetRun
/// and in the telemetry stream's RunEnd; returns the run.
async fn assert_recording_failed(ch: &tonic::transport::Channel, run_id: &str) -> pb::Run {
    let ended = wait(ch, run_id).await;
    assert_eq!(
        ended.end_reason,
        Reason::RecordingFailed as i32,
        "{ended:?}"
    );
    assert!(ended.fault.contains(ENOSPC), "{}", ended.fault);
    let got = grpc::get_run(ch, run_id).await.unwrap();
    assert_eq!(
        (got.end_reason, &got.fault),
        (ended.end_reason, &ended.fault)
    );
    // Live only: the end. (From the start would read the recording back, whose last
    // line the full disk cut; reading such a file is the catalog's part of issue 10.)
    let mut stream = grpc::subscribe(ch, run_id, false).await;
    let mut end = None;
    while let Some(m) = stream.message().await.expect("telemetry") {
        if let Some(pb::telemetry_message::Message::End(e)) = m.message {
            end = e.run;
        }
    }
    let end = end.expect("the stream ends with RunEnd");
    assert_eq!(
        (end.end_reason, &end.fault),
        (ended.end_reason, &ended.fault)
    );
    ended
}

/// The rig is FAULTED and refuses runs until ResetRig, then is IDLE.
async fn assert_latched(ch: &tonic::transport::Channel, controller_id: &str) {
    let rig = grpc::get_rig(ch, "sim0").await.unwrap();
    assert_eq!(rig.state, pb::RigState::Faulted as i32, "{rig:?}");
    let refused = start(ch, realtime(controller_id, 0.05, 60.0))
        .await
        .unwrap_err();
    assert_refused(&refused, Code::FailedPrecondition, "until ResetRig");
    let reset = grpc::reset_rig(ch, "sim0", "test").await.unwrap();
    assert_eq!(reset.state, pb::RigState::Idle as i32, "{reset:?}");
}

/// `ckcmd` on `setup` with its standard error collected by a thread.
async fn binary_with_stderr(setup: Setup) -> (Ckcmd, Arc<Mutex<String>>) {
    let mut command = setup.command(env!("CARGO_BIN_EXE_ckcmd"));
    command
        .args(["--listen", "127.0.0.1:0"])
        .stderr(std::process::Stdio::piped());
    let mut d = tokio::task::spawn_blocking(move || Ckcmd::spawn(command, setup))
        .await
        .unwrap();
    Connector::default().wait_serving(d.addr()).await;
    let log = Arc::new(Mutex::new(String::new()));
    let mut stderr = d.stderr().expect("piped");
    let sink = Arc::clone(&log);
    std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        while let Ok(n @ 1..) = stderr.read(&mut buf) {
            sink.lock()
                .unwrap()
                .push_str(&String::from_utf8_lossy(&buf[..n]));
        }
    });
    (d, log)
}

#[tokio::test]
async fn a_full_disk_halts_a_realtime_run_within_one_tick_and_the_daemon_stays_up() {
    let setup = Setup::new("disk-full-rt").toml(CONFIG).toml(NO_FLOOR);
    let Some(_disk) = full_disk(&setup) else {
        return;
    };
    let (mut d, log) = binary_with_stderr(setup).await;
    let ch = d.channel().await;
    let id = controller(&ch, "sim0").await;
    // 30 s at 1 kHz would need about 18 MB: the disk fills within the first second.
    let run = start(&ch, realtime(&id, 30.0, 60.0)).await.unwrap();
    let ended = assert_recording_failed(&ch, &run.id).await;
    let halt = ended.halt.clone().expect("a halt record");
    assert_eq!(halt.rule, Rule::RecordingFailed as i32, "{halt:?}");
    assert!(
        halt.tick >= halt.trigger_tick && halt.tick - halt.trigger_tick <= 1,
        "safe state at tick {} for a failed write noticed at tick {}",
        halt.tick,
        halt.trigger_tick
    );
    assert!(ended.ticks_done < 30_000, "{}", ended.ticks_done);
    assert_eq!(
        ended.ticks_done,
        halt.tick + 1,
        "the safe tick was the last"
    );
    assert!(
        ended
            .fault
            .starts_with("recording could not be written at tick"),
        "{}",
        ended.fault
    );
    // The daemon is up and answers.
    let health = Connector::default().health(d.addr()).await.unwrap();
    assert_eq!(health, ServingStatus::Serving);
    assert_eq!(grpc::list_runs(&ch).await.len(), 1);
    assert_latched(&ch, &id).await;
    // SIGTERM: exit 0, and the log does not claim every run was recorded.
    assert!(d.terminate().success(), "exit 0 on SIGTERM");
    let log = log.lock().unwrap().clone();
    assert!(log.contains(ENOSPC), "{log}");
    assert!(
        log.contains("the recordings of these runs are incomplete") && log.contains(&run.id),
        "{log}"
    );
}

#[tokio::test]
async fn a_full_disk_ends_an_accelerated_run_recording_failed() {
    let setup = Setup::new("disk-full-acc").toml(CONFIG).toml(NO_FLOOR);
    let Some(disk) = full_disk(&setup) else {
        return;
    };
    let d = setup.start().await;
    let ch = d.channel().await;
    let id = controller(&ch, "sim0").await;
    let request = grpc::paper_run(&id, 60.0, pb::Clock::Accelerated, 0.0);
    let run = start(&ch, request).await.unwrap();
    let ended = assert_recording_failed(&ch, &run.id).await;
    assert!(ended.ticks_done < 60_000, "halted: {}", ended.ticks_done);
    assert_latched(&ch, &id).await;
    // With room again, the rig runs to completion.
    std::fs::remove_file(disk.0.join("filler")).unwrap();
    let again = start(&ch, realtime(&id, 0.05, 60.0)).await.unwrap();
    assert_eq!(
        wait(&ch, &again.id).await.end_reason,
        Reason::Completed as i32
    );
    drop(d);
}

/// The free bytes a refusal names.
fn free_bytes_named(message: &str) -> u64 {
    let (_, after) = message.split_once(" has ").expect("`has N bytes free`");
    let (n, _) = after.split_once(" bytes free").expect("`bytes free`");
    n.parse().unwrap_or_else(|e| panic!("{n:?}: {e}"))
}

/// A StartRun on `d`, refused RESOURCE_EXHAUSTED naming the floor `floor`, with nothing
/// started; returns the refusal's message.
async fn refused_below(d: &Daemon, floor: u64) -> String {
    let ch = d.channel().await;
    let id = controller(&ch, "sim0").await;
    let refused = start(&ch, realtime(&id, 1.0, 60.0)).await.unwrap_err();
    let named = format!("under recording.min_free_bytes ({floor})");
    assert_refused(&refused, Code::ResourceExhausted, &named);
    assert!(grpc::list_runs(&ch).await.is_empty(), "nothing was started");
    refused.message().to_owned()
}

#[tokio::test]
async fn start_run_is_refused_below_the_free_space_floor() {
    // Any disk: a floor of 9 EB is never met.
    let floor = 9_000_000_000_000_000_000;
    let d = Setup::new("disk-floor")
        .toml(CONFIG)
        .toml(&format!("[recording]\nmin_free_bytes = {floor}\n"))
        .start()
        .await;
    refused_below(&d, floor).await;
    drop(d);

    // A 2 MiB tmpfs under the default floor (256 MiB).
    let setup = Setup::new("disk-floor-tmpfs").toml(CONFIG);
    let _disk = match Tmpfs::mount(&setup.data_dir(), "2m") {
        Ok(disk) => disk,
        Err(why) => {
            eprintln!("skipped the tmpfs half: cannot mount a tmpfs ({why})");
            return;
        }
    };
    let d = setup.start().await;
    let message = refused_below(&d, 268_435_456).await;
    let free = free_bytes_named(&message);
    assert!(free <= 2 * 1024 * 1024 && free > 0, "{message}");
}
