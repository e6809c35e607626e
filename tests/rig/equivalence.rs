//! Lockstep equivalence: the paper's five laws as ACCELERATED runs on a lockstep rig over
//! loopback give the metrics of the in-process rig bit for bit (the protocol carries exact
//! f64 and the rig steps the same plant), except the estimation error AAEE, which needs
//! the plant's true H: a remote plant does not report it, so that metric is absent.

use super::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_five_laws_on_a_lockstep_rig_give_the_in_process_metrics_bit_for_bit() {
    let rig = rig();
    let (_daemon, ch) = daemon(
        "rig-lockstep-equivalence",
        &lab_toml(rig.local_addr(), "lockstep", ""),
    )
    .await;
    grpc::wait_link(&ch, "lab", pb::LinkState::Connected).await;
    for (kind, law) in grpc::LAWS {
        let mut metrics = Vec::new();
        let mut ticks = Vec::new();
        for rig_id in ["sim0", "lab"] {
            let run = paper(&ch, rig_id, law, 20.0, pb::Clock::Accelerated)
                .await
                .unwrap_or_else(|s| panic!("{kind:?} on {rig_id}: {s:?}"));
            let end = grpc::wait_run(&ch, &run.id).await;
            assert_eq!(
                end.end_reason(),
                pb::EndReason::Completed,
                "{kind:?} on {rig_id}: {}",
                end.fault
            );
            metrics.push((end.metrics.clone().unwrap(), end.link));
            ticks.push(end.ticks_done);
        }
        let (sim, None) = &metrics[0] else {
            panic!("the simulated rig has no link")
        };
        let (lab, Some(link)) = &metrics[1] else {
            panic!("a remote run reports its link")
        };
        // Equal as f64 bit patterns, field by field (AAEE aside).
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(ticks[0], ticks[1]);
        assert_eq!(sim.ticks, lab.ticks);
        for (name, a, b) in [
            ("aate_mm", &sim.aate_mm, &lab.aate_mm),
            ("aase_mm", &sim.aase_mm, &lab.aase_mm),
            ("aace_mm", &sim.aace_mm, &lab.aace_mm),
            ("rms_e_mm", &sim.rms_e_mm, &lab.rms_e_mm),
            ("max_abs_e_mm", &sim.max_abs_e_mm, &lab.max_abs_e_mm),
            ("chattering_n", &sim.chattering_n, &lab.chattering_n),
        ] {
            assert_eq!(bits(a), bits(b), "{kind:?} {name}: {a:?} vs {b:?}");
        }
        assert_eq!(
            sim.max_abs_force_n.to_bits(),
            lab.max_abs_force_n.to_bits(),
            "{kind:?} max_abs_force_n"
        );
        assert!(lab.aaee_n.is_empty(), "a remote plant knows no true H");
        assert_eq!(
            (link.states_received, link.missing_states, link.lost),
            (ticks[1] + 1, 0, 0),
            "{kind:?}: {link:?}"
        );
        assert_eq!(link.success_rate, 1.0, "{kind:?}: {link:?}");
        assert!(
            link.rtt_p50_s > 0.0 && link.rtt_samples > ticks[1],
            "{link:?}"
        );
    }
    rig.stop();
}
