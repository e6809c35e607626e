//! `ckcmctl estop`, `reset` and `lease`: the safety side of the API — the e-stop any
//! operator may press, the explicit reset after it or after a trip, and rig leases.

use std::time::Duration;

use ckcm_proto::v1 as pb;
use pb::safety_service_client::SafetyServiceClient;
use serde_json::{Value, json};

use crate::{Ch, Cli, Failure, call, output, print_json};

/// `ckcmctl estop`.
#[derive(clap::Args, Debug)]
pub struct EstopArgs {
    /// The rig; every rig when left out.
    rig: Option<String>,
    /// Who presses it, for the record (the token's name wins when there is one).
    #[arg(long, default_value = "ckcmctl")]
    by: String,
}

/// `ckcmctl reset`.
#[derive(clap::Args, Debug)]
pub struct ResetArgs {
    /// The rig.
    rig: String,
    /// Who resets it, for the record.
    #[arg(long, default_value = "ckcmctl")]
    by: String,
}

/// What `lease acquire` and `lease hold` ask for.
#[derive(clap::Args, Debug)]
pub struct AcquireArgs {
    /// The rig.
    rig: String,
    /// Seconds without a retain before it goes stale (0: the daemon's default). Not
    /// `--timeout`: that is the global call timeout.
    #[arg(long, default_value_t = 0.0)]
    pub lease_timeout: f64,
    /// Take a live lease from its holder (its runs halt LEASE_REVOKED).
    #[arg(long)]
    take_over: bool,
    /// Holder name, for the record (the token's name wins when there is one).
    #[arg(long, default_value = "ckcmctl")]
    holder: String,
}

impl AcquireArgs {
    fn request(&self) -> pb::AcquireLeaseRequest {
        pb::AcquireLeaseRequest {
            rig_id: self.rig.clone(),
            holder: self.holder.clone(),
            timeout_s: self.lease_timeout,
            take_over: self.take_over,
        }
    }
}

/// `ckcmctl lease …`.
#[derive(clap::Subcommand, Debug)]
pub enum LeaseCommand {
    /// Acquires a rig's lease and prints its id (pass it as --lease or CKCM_LEASE).
    Acquire(AcquireArgs),
    /// Keeps a lease alive once.
    Retain {
        /// Lease id.
        lease: String,
    },
    /// Gives a lease back.
    Release {
        /// Lease id.
        lease: String,
    },
    /// Acquires a rig's lease and retains it until interrupted (Ctrl-C), then releases it.
    Hold(AcquireArgs),
}

fn lease_json(l: &pb::Lease) -> Value {
    json!({
        "lease_id": l.lease_id, "rig_id": l.rig_id, "holder": l.holder, "timeout_s": l.timeout_s,
        "stale": l.stale, "since_retained_s": l.since_retained_s, "taken_over_from": l.taken_over_from,
    })
}

fn show_lease(l: &pb::Lease, json: bool) {
    if json {
        print_json(&lease_json(l));
    } else {
        println!(
            "{} on {} held by {} (timeout {} s{})",
            l.lease_id,
            l.rig_id,
            l.holder,
            l.timeout_s,
            if l.taken_over_from.is_empty() {
                String::new()
            } else {
                format!(", taken over from {}", l.taken_over_from)
            }
        );
    }
}

fn show_rig(r: &pb::Rig, json: bool) {
    if json {
        return;
    }
    let state = pb::RigState::try_from(r.state)
        .map(|s| s.as_str_name().trim_start_matches("RIG_STATE_").to_owned())
        .unwrap_or_default();
    let detail = match (&r.estop, &r.latched) {
        (Some(e), _) => format!(
            " — e-stop by {}{}",
            e.by,
            if e.run_id.is_empty() {
                String::new()
            } else {
                format!(", halted {}", e.run_id)
            }
        ),
        (None, Some(l)) => format!(" — latched by {}: {}", l.run_id, l.fault),
        (None, None) => String::new(),
    };
    println!("{}: {state}{detail}", r.id);
}

/// `ckcmctl estop [RIG]`.
pub async fn estop(cli: &Cli, ch: &Ch, a: &EstopArgs, json: bool) -> Result<(), Failure> {
    let reply = call(
        cli,
        SafetyServiceClient::new(ch.clone()).e_stop(pb::EStopRequest {
            rig_id: a.rig.clone().unwrap_or_default(),
            by: a.by.clone(),
        }),
    )
    .await?;
    if json {
        print_json(&json!({"rigs": reply.rigs.iter().map(output::rig_json).collect::<Vec<_>>()}));
    }
    for r in &reply.rigs {
        show_rig(r, json);
    }
    Ok(())
}

/// `ckcmctl reset RIG`.
pub async fn reset(cli: &Cli, ch: &Ch, a: &ResetArgs, json: bool) -> Result<(), Failure> {
    let rig = call(
        cli,
        SafetyServiceClient::new(ch.clone()).reset_rig(pb::ResetRigRequest {
            rig_id: a.rig.clone(),
            by: a.by.clone(),
        }),
    )
    .await?;
    if json {
        print_json(&output::rig_json(&rig));
    }
    show_rig(&rig, json);
    Ok(())
}

/// `ckcmctl lease …`.
pub async fn lease(cli: &Cli, ch: &Ch, c: &LeaseCommand, json: bool) -> Result<(), Failure> {
    let mut client = SafetyServiceClient::new(ch.clone());
    match c {
        LeaseCommand::Acquire(a) => {
            let l = call(cli, client.acquire_lease(a.request())).await?;
            show_lease(&l, json);
        }
        LeaseCommand::Retain { lease } => {
            let l = call(
                cli,
                client.retain_lease(pb::RetainLeaseRequest {
                    lease_id: lease.clone(),
                }),
            )
            .await?;
            show_lease(&l, json);
        }
        LeaseCommand::Release { lease } => {
            call(
                cli,
                client.release_lease(pb::ReleaseLeaseRequest {
                    lease_id: lease.clone(),
                }),
            )
            .await?;
            if json {
                print_json(&json!({"released": lease}));
            } else {
                println!("{lease}: released");
            }
        }
        LeaseCommand::Hold(a) => {
            let l = call(cli, client.acquire_lease(a.request())).await?;
            show_lease(&l, json);
            let every = Duration::from_secs_f64((l.timeout_s / 4.0).max(0.002));
            let mut ticker = tokio::time::interval(every);
            loop {
                tokio::select! {
                    _ = ticker.tick() => {
                        call(cli, client.retain_lease(pb::RetainLeaseRequest { lease_id: l.lease_id.clone() })).await?;
                    }
                    _ = tokio::signal::ctrl_c() => break,
                }
            }
            call(
                cli,
                client.release_lease(pb::ReleaseLeaseRequest {
                    lease_id: l.lease_id.clone(),
                }),
            )
            .await?;
            if !json {
                println!("{}: released", l.lease_id);
            }
        }
    }
    Ok(())
}
