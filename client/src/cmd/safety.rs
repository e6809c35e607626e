//! `ckcmctl estop`, `reset` and `lease`: the safety side of the API — the e-stop any
//! operator may press, the explicit reset after it or after a trip, and rig leases.

use std::time::Duration;

use ckcm_proto::v1 as pb;
use pb::safety_service_client::SafetyServiceClient;
use serde_json::{Value, json};

use super::session::Session;
use crate::cli::{AcquireArgs, EstopArgs, LeaseCommand, ResetArgs};
use crate::failure::Failure;
use crate::output::{self, print_json};

fn acquire_request(a: &AcquireArgs) -> pb::AcquireLeaseRequest {
    pb::AcquireLeaseRequest {
        rig_id: a.rig.clone(),
        holder: a.holder.clone(),
        timeout_s: a.lease_timeout,
        take_over: a.take_over,
    }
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
        return;
    }
    println!(
        "{} on {} held by {} (timeout {} s{})",
        l.lease_id,
        l.rig_id,
        l.holder,
        l.timeout_s,
        output::clause(", taken over from ", &l.taken_over_from)
    );
}

/// A rig's safety state as one line for people (nothing with `--output json`: the
/// caller prints the document).
fn show_rig(r: &pb::Rig, json: bool) {
    if json {
        return;
    }
    let state = output::short_name(r.state, pb::RigState::as_str_name, "RIG_STATE_");
    let detail = match (&r.estop, &r.latched) {
        (Some(e), _) => format!(
            " — e-stop by {}{}",
            output::printable(&e.by),
            output::clause(", halted ", &e.run_id)
        ),
        (None, Some(l)) => format!(
            " — latched by {}: {}",
            l.run_id,
            output::printable(&l.fault)
        ),
        (None, None) => String::new(),
    };
    println!("{}: {state}{detail}", r.id);
}

/// `ckcmctl estop [RIG]`.
pub async fn estop(s: &Session, a: &EstopArgs) -> Result<(), Failure> {
    let request = pb::EStopRequest {
        rig_id: a.rig.clone().unwrap_or_default(),
        by: a.by.clone(),
    };
    let reply = s
        .call(SafetyServiceClient::new(s.channel.clone()).e_stop(request))
        .await?;
    if s.json {
        print_json(&json!({"rigs": reply.rigs.iter().map(output::rig_json).collect::<Vec<_>>()}));
    }
    for r in &reply.rigs {
        show_rig(r, s.json);
    }
    Ok(())
}

/// `ckcmctl reset RIG`.
pub async fn reset(s: &Session, a: &ResetArgs) -> Result<(), Failure> {
    let request = pb::ResetRigRequest {
        rig_id: a.rig.clone(),
        by: a.by.clone(),
    };
    let rig = s
        .call(SafetyServiceClient::new(s.channel.clone()).reset_rig(request))
        .await?;
    if s.json {
        print_json(&output::rig_json(&rig));
    }
    show_rig(&rig, s.json);
    Ok(())
}

/// `ckcmctl lease …`.
pub async fn lease(s: &Session, c: &LeaseCommand) -> Result<(), Failure> {
    let mut client = SafetyServiceClient::new(s.channel.clone());
    let retain = |lease_id: &String| pb::RetainLeaseRequest {
        lease_id: lease_id.clone(),
    };
    let release = |lease_id: &String| pb::ReleaseLeaseRequest {
        lease_id: lease_id.clone(),
    };
    match c {
        LeaseCommand::Acquire(a) => {
            let l = s.call(client.acquire_lease(acquire_request(a))).await?;
            show_lease(&l, s.json);
        }
        LeaseCommand::Retain { lease } => {
            let l = s.call(client.retain_lease(retain(lease))).await?;
            show_lease(&l, s.json);
        }
        LeaseCommand::Release { lease } => {
            s.call(client.release_lease(release(lease))).await?;
            if s.json {
                print_json(&json!({"released": lease}));
            } else {
                println!("{lease}: released");
            }
        }
        LeaseCommand::Hold(a) => {
            let l = s.call(client.acquire_lease(acquire_request(a))).await?;
            show_lease(&l, s.json);
            let every = Duration::from_secs_f64((l.timeout_s / 4.0).max(0.002));
            let mut ticker = tokio::time::interval(every);
            loop {
                tokio::select! {
                    _ = ticker.tick() => {
                        s.call(client.retain_lease(retain(&l.lease_id))).await?;
                    }
                    _ = tokio::signal::ctrl_c() => break,
                }
            }
            s.call(client.release_lease(release(&l.lease_id))).await?;
            if !s.json {
                println!("{}: released", l.lease_id);
            }
        }
    }
    Ok(())
}
