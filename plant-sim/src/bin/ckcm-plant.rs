//! ckcm-plant: the simulated CKCM served over the ckcm rig protocol (docs/rig-plant.md),
//! the stand-in for a lab rig in tests, in the compose file and for users without
//! hardware. One readiness line, then one JSON line per event on stdout; logs on stderr.

use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::Context;
use ckcm_plant_sim::SimConfig;
use ckcm_plant_sim::rig::{
    FaultPlan, Impairment, LatchReason, Mode, ModesSupported, RigEvent, RigOptions, RigServer,
};
use clap::Parser;
use serde_json::json;

/// Exit code of a bad flag or configuration (EX_USAGE).
const EXIT_USAGE: u8 = 64;
/// Exit code of the injected crash.
const EXIT_CRASH: u8 = 3;

#[derive(Parser, Debug)]
#[command(
    name = "ckcm-plant",
    version,
    about = "The simulated CKCM as a rig over UDP"
)]
struct Args {
    /// Address to listen on (port 0: an ephemeral port). Loopback by default: a rig
    /// takes commands from whoever reaches its port first, so serving other hosts is a
    /// choice made here (`--listen 0.0.0.0:7700`, or the address of one interface).
    #[arg(long, default_value = "127.0.0.1:7700")]
    listen: SocketAddr,
    /// Modes accepted: both, rig-clocked or lockstep.
    #[arg(long, default_value = "both")]
    mode: String,
    /// The rig's actuator limit per joint, N (forces are clipped to it).
    #[arg(long, allow_negative_numbers = true)]
    force_limit: Option<f64>,
    /// Cap on the HELLO's max_missed_in_row.
    #[arg(long, default_value_t = 20)]
    max_missed_in_row: u16,
    /// Shortest period a HELLO may ask for, µs (10 to 1,000,000).
    #[arg(long, default_value_t = 10)]
    period_min_us: u32,
    /// Longest period a HELLO may ask for, µs (the shortest to 1,000,000).
    #[arg(long, default_value_t = 1_000_000)]
    period_max_us: u32,
    /// TOML file of the simulated plant (SimConfig: model, legs, substeps, mass_scale,
    /// disturbance, sensor).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Seed of the injected faults.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Loss probability, both directions.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    loss: f64,
    /// Loss probability of received datagrams (overrides --loss).
    #[arg(long, allow_negative_numbers = true)]
    loss_in: Option<f64>,
    /// Loss probability of sent datagrams (overrides --loss).
    #[arg(long, allow_negative_numbers = true)]
    loss_out: Option<f64>,
    /// Delay, ms, both directions.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    delay_ms: f64,
    /// Jitter, ms (uniform ± around the delay; at most the delay).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    jitter_ms: f64,
    /// Duplication probability, both directions.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    duplicate: f64,
    /// Reordering probability, both directions.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    reorder: f64,
    /// Stall this many s after the first START ...
    #[arg(long, allow_negative_numbers = true)]
    stall_after_s: Option<f64>,
    /// ... for this many s (neither reading nor sending).
    #[arg(long, allow_negative_numbers = true)]
    stall_for_s: Option<f64>,
    /// Exit with code 3 this many s after the first START, no BYE.
    #[arg(long, allow_negative_numbers = true)]
    crash_after_s: Option<f64>,
    /// Press the e-stop this many s after the first START.
    #[arg(long, allow_negative_numbers = true)]
    estop_after_s: Option<f64>,
    /// SCHED_FIFO priority of the rig's thread, 1-99 (0: normal scheduling; a refusal
    /// is warned about and the rig runs on).
    #[arg(long, default_value_t = 0)]
    realtime_priority: u8,
}

/// A usage error: the flag and the rule it breaks.
struct Usage(String);

fn seconds(flag: &str, v: Option<f64>) -> Result<Option<Duration>, Usage> {
    match v {
        None => Ok(None),
        Some(s) if (0.0..1e9).contains(&s) => Ok(Some(Duration::from_secs_f64(s))),
        Some(s) => Err(Usage(format!(
            "--{flag}: must be a finite number of seconds ≥ 0, got {s}"
        ))),
    }
}

fn probability(flag: &str, p: f64) -> Result<f64, Usage> {
    if (0.0..=1.0).contains(&p) {
        Ok(p)
    } else {
        Err(Usage(format!(
            "--{flag}: must be a probability in 0..=1, got {p}"
        )))
    }
}

fn options(args: &Args) -> Result<RigOptions, Usage> {
    let modes = match args.mode.as_str() {
        "both" => ModesSupported::default(),
        "rig-clocked" => ModesSupported {
            rig_clocked: true,
            lockstep: false,
        },
        "lockstep" => ModesSupported {
            rig_clocked: false,
            lockstep: true,
        },
        other => {
            return Err(Usage(format!(
                "--mode: must be both, rig-clocked or lockstep, got {other:?}"
            )));
        }
    };
    let mut options = RigOptions {
        modes,
        ..RigOptions::default()
    };
    if let Some(limit) = args.force_limit {
        if !(limit.is_finite() && limit > 0.0) {
            return Err(Usage(format!(
                "--force-limit: must be finite and > 0 N, got {limit}"
            )));
        }
        options.force_limit_n = [limit; 2];
    }
    if args.max_missed_in_row == 0 {
        return Err(Usage("--max-missed-in-row: must be ≥ 1, got 0".into()));
    }
    options.max_missed_in_row_cap = args.max_missed_in_row;
    let (lo, hi) = (args.period_min_us, args.period_max_us);
    if !(10..=1_000_000).contains(&lo) || !(lo..=1_000_000).contains(&hi) {
        return Err(Usage(format!(
            "--period-min-us, --period-max-us: must be 10 ≤ min ≤ max ≤ 1000000 µs, got {lo} and {hi}"
        )));
    }
    options.period_range_ns = [lo * 1_000, hi * 1_000];
    if let Some(path) = &args.config {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Usage(format!("--config: cannot read {}: {e}", path.display())))?;
        let sim: SimConfig = toml::from_str(&text)
            .map_err(|e| Usage(format!("--config: {}: {e}", path.display())))?;
        let errors = sim.validate();
        if !errors.is_empty() {
            return Err(Usage(format!("--config: {}: {errors}", path.display())));
        }
        options.sim = sim;
    }
    let delay = seconds("delay-ms", Some(args.delay_ms / 1e3))?.unwrap_or_default();
    let jitter = seconds("jitter-ms", Some(args.jitter_ms / 1e3))?.unwrap_or_default();
    if jitter > delay {
        return Err(Usage(format!(
            "--jitter-ms: must not exceed --delay-ms ({}), got {}",
            args.delay_ms, args.jitter_ms
        )));
    }
    let base = Impairment {
        loss: probability("loss", args.loss)?,
        delay,
        jitter,
        duplicate: probability("duplicate", args.duplicate)?,
        reorder: probability("reorder", args.reorder)?,
    };
    let stall = match (
        seconds("stall-after-s", args.stall_after_s)?,
        seconds("stall-for-s", args.stall_for_s)?,
    ) {
        (Some(after), Some(hold)) => Some((after, hold)),
        (None, None) => None,
        _ => {
            return Err(Usage(
                "--stall-after-s and --stall-for-s: must be given together".into(),
            ));
        }
    };
    options.faults = FaultPlan {
        seed: args.seed,
        incoming: Impairment {
            loss: probability("loss-in", args.loss_in.unwrap_or(base.loss))?,
            ..base
        },
        outgoing: Impairment {
            loss: probability("loss-out", args.loss_out.unwrap_or(base.loss))?,
            ..base
        },
        stall,
        crash_after: seconds("crash-after-s", args.crash_after_s)?,
        estop_after: seconds("estop-after-s", args.estop_after_s)?,
    };
    if args.realtime_priority > 99 {
        return Err(Usage(format!(
            "--realtime-priority: must be 0 (normal scheduling) or 1-99, got {}",
            args.realtime_priority
        )));
    }
    options.realtime_priority = args.realtime_priority;
    Ok(options)
}

fn reason_name(reason: LatchReason) -> &'static str {
    match reason {
        LatchReason::None => "none",
        LatchReason::MissedCommands => "missed_commands",
        LatchReason::Estop => "estop",
        LatchReason::Fault => "fault",
    }
}

fn event_json(event: &RigEvent) -> serde_json::Value {
    match *event {
        RigEvent::Session {
            session,
            peer,
            mode,
            period_ns,
            max_missed_in_row,
        } => json!({
            "event": "session", "session": session, "peer": peer.to_string(),
            "mode": if mode == Mode::Lockstep { "lockstep" } else { "rig-clocked" },
            "period_ns": period_ns, "max_missed_in_row": max_missed_in_row,
        }),
        RigEvent::Start { session } => json!({"event": "start", "session": session}),
        RigEvent::Stop => json!({"event": "stop"}),
        RigEvent::Latched {
            reason,
            after_periods,
            latch_time_s,
        } => json!({
            "event": "latched", "reason": reason_name(reason),
            "after_periods": after_periods, "latch_time_s": latch_time_s,
        }),
        RigEvent::Reset => json!({"event": "reset"}),
        RigEvent::Closed { bye } => {
            json!({"event": "closed", "by": if bye { "bye" } else { "timeout" }})
        }
        RigEvent::Crashed => json!({"event": "crash"}),
    }
}

fn line(value: &serde_json::Value) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{value}");
    let _ = out.flush();
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .init();
    let args = match Args::try_parse() {
        Ok(args) => args,
        Err(e) if e.use_stderr() => {
            let _ = e.print();
            return ExitCode::from(EXIT_USAGE);
        }
        Err(e) => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
    };
    let options = match options(&args) {
        Ok(options) => options,
        Err(Usage(message)) => {
            eprintln!("ckcm-plant: {message}");
            return ExitCode::from(EXIT_USAGE);
        }
    };
    match run(args.listen, options) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("ckcm-plant: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(listen: SocketAddr, options: RigOptions) -> anyhow::Result<ExitCode> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(signal, stop.clone()).context("installing signal handlers")?;
    }
    let mut server =
        RigServer::bind(listen, options).with_context(|| format!("binding {listen}"))?;
    let events = server.subscribe();
    let addr = server.local_addr();
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "ckcm-plant listening on {addr}")?;
        out.flush()?;
    }
    tracing::info!(%addr, "serving the simulated CKCM");
    let handle = server.spawn();
    while !stop.load(Ordering::SeqCst) {
        match events.recv_timeout(Duration::from_millis(50)) {
            Ok(event) => {
                line(&event_json(&event));
                if event == RigEvent::Crashed {
                    return Ok(ExitCode::from(EXIT_CRASH));
                }
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
        }
    }
    let counters = handle.stop();
    while let Ok(event) = events.try_recv() {
        line(&event_json(&event));
    }
    line(&json!({"event": "exit", "counters": counters}));
    Ok(ExitCode::SUCCESS)
}
