//! The engine on a plant behind a link (as a rig-clocked remote rig is): a tick whose state
//! is missing reuses the last output instead of running the law on a stale measurement,
//! and the plant's own sample interval reaches the laws (`Controller::step_over`).

use ckcm_control::{Controller, ControllerConfig, LawKind, Vector};
use ckcm_engine::{Engine, EngineState, PlanarReference, RunLimits, Sample};
use ckcm_plant_interface::{LinkTick, Measurement, Plant, PlantError};
use ckcm_plant_sim::{Kinematics, LegLimits, SimConfig, SimulatedCkcm, Trajectory, TrajectorySpec};

/// The simulation seen through a link: out of every `lose_every` measurements the first
/// `burst` do not arrive (the last one is returned again, flagged missing unless
/// `hide_missing`), and each new one comes with its interval on the plant's clock when
/// `report_interval` is set.
struct Linked {
    sim: SimulatedCkcm,
    lose_every: u64,
    burst: u64,
    report_interval: bool,
    hide_missing: bool,
    measurements: u64,
    last: Option<(Measurement<2>, f64)>,
    interval_s: Option<f64>,
    missing: bool,
}

impl Linked {
    fn new(lose_every: u64, report_interval: bool) -> Self {
        Linked {
            sim: SimulatedCkcm::new(SimConfig::default()).unwrap(),
            lose_every,
            burst: 1,
            report_interval,
            hide_missing: false,
            measurements: 0,
            last: None,
            interval_s: None,
            missing: false,
        }
    }
}

impl Plant<2> for Linked {
    fn start_at_rest(&mut self, q: &Vector<2>) -> Result<(), PlantError> {
        self.sim.start_at_rest(q)
    }
    fn apply_force(&mut self, force: &Vector<2>) {
        self.sim.apply_force(force);
    }
    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        self.sim.advance(dt_s)
    }
    fn measure(&mut self) -> Measurement<2> {
        self.measurements += 1;
        let now = self.sim.time_s();
        self.missing = self.lose_every > 0
            && self.measurements % self.lose_every < self.burst
            && self.last.is_some();
        if self.missing {
            return self.last.unwrap().0;
        }
        let m = self.sim.measure();
        self.interval_s = self
            .last
            .filter(|_| self.report_interval)
            .map(|(_, then)| now - then);
        self.last = Some((m, now));
        m
    }
    fn measures_velocity(&self) -> bool {
        self.sim.measures_velocity()
    }
    fn lumped_dynamics(&self, mbar: &Vector<2>) -> Option<Vector<2>> {
        self.sim.lumped_dynamics(mbar)
    }
    fn time_s(&self) -> f64 {
        self.sim.time_s()
    }
    fn link_tick(&self) -> Option<LinkTick> {
        Some(LinkTick {
            rtt_s: f64::NAN,
            state_missing: self.missing && !self.hide_missing,
            rig_time_s: self.last.map_or(f64::NAN, |(_, t)| t),
            rig_force_n: [f64::NAN; 2],
        })
    }
    fn sample_interval_s(&self) -> Option<f64> {
        self.interval_s
    }
}

fn run<P: Plant<2>>(plant: P, kind: LawKind) -> Vec<Sample<2>> {
    let reference = PlanarReference {
        trajectory: Trajectory::new(TrajectorySpec::Paper).unwrap(),
        kinematics: Kinematics::new(0.74, LegLimits::default()),
    };
    let mut engine = Engine::new(
        plant,
        Controller::<2>::new(&ControllerConfig::paper(kind, 2)).unwrap(),
        reference,
        RunLimits::unsaturated(2.0),
    )
    .unwrap();
    let mut samples = Vec::new();
    assert_eq!(
        engine.run_to_end(|s| samples.push(*s)),
        EngineState::Finished
    );
    samples
}

/// The worst max_i |H_i − Ĥ_i| on the ticks around a lost state (the tick of the loss
/// and the two after it; past the first 0.1 s), N.
fn estimation_error_around_losses(samples: &[Sample<2>]) -> f64 {
    worst_around_losses(samples, 7, 3, |s| s.estimation_error.map(|e| e.abs().max()))
}

/// The worst of `of` on the ticks k past the first 0.1 s with k mod `every` < `window`
/// (the ticks of a burst of losses and those just after it).
fn worst_around_losses(
    samples: &[Sample<2>],
    every: usize,
    window: usize,
    of: impl Fn(&Sample<2>) -> Option<f64>,
) -> f64 {
    (100..samples.len())
        .filter(|&k| (k % every) < window)
        .filter_map(|k| of(&samples[k]))
        .fold(0.0, f64::max)
}

#[test]
fn an_interval_of_exactly_the_period_gives_the_plain_run_bit_for_bit() {
    for kind in [LawKind::TdeLinear, LawKind::SynTdeNftsmc] {
        let plain = run(SimulatedCkcm::new(SimConfig::default()).unwrap(), kind);
        let linked = run(Linked::new(0, true), kind);
        assert_eq!(plain.len(), linked.len());
        for (a, b) in plain.iter().zip(&linked) {
            // Every interval is k·L − (k−1)·L in floating point: at most an ulp or two
            // from L, so compare the forces to 1e-9 N rather than bit for bit...
            assert!((a.force - b.force).abs().max() < 1e-9, "tick {}", a.tick);
        }
    }
    // ...and bit for bit where the interval is not reported (a lockstep rig).
    let plain = run(
        SimulatedCkcm::new(SimConfig::default()).unwrap(),
        LawKind::SynTdeNftsmc,
    );
    let linked = run(Linked::new(0, false), LawKind::SynTdeNftsmc);
    for (a, b) in plain.iter().zip(&linked) {
        assert_eq!(a.force, b.force, "tick {}", a.tick);
        assert_eq!(a.h_hat, b.h_hat, "tick {}", a.tick);
    }
}

#[test]
fn a_missing_state_reuses_the_last_output_and_the_next_state_spans_two_periods() {
    let samples = run(Linked::new(7, true), LawKind::SynTdeNftsmc);
    let mut missing = 0;
    for pair in samples.windows(2) {
        let (before, tick) = (&pair[0], &pair[1]);
        if tick.link.unwrap().state_missing {
            missing += 1;
            assert_eq!(tick.force, before.force, "tick {}", tick.tick);
            assert_eq!(tick.h_hat, before.h_hat, "tick {}", tick.tick);
            assert_eq!(tick.s, before.s, "tick {}", tick.tick);
        }
    }
    assert_eq!(missing, samples.len() / 7);
    let lossless =
        estimation_error_around_losses(&run(Linked::new(0, true), LawKind::SynTdeNftsmc));
    let lossy = estimation_error_around_losses(&samples);
    // The law run again on the stale state (what a missing state must not do): it sees
    // a joint at rest, and the TDE takes the jump for an acceleration.
    let mut stale = Linked::new(7, true);
    stale.hide_missing = true;
    let stale = estimation_error_around_losses(&run(stale, LawKind::SynTdeNftsmc));
    // Without the interval (the law assumes L across a gap of 2L).
    let without =
        estimation_error_around_losses(&run(Linked::new(7, false), LawKind::SynTdeNftsmc));
    println!(
        "worst |H − Ĥ| around losses, 2 s Syn-TDE-NFTSMC: lossless {lossless:.4} N; 1 state in 7 lost: {lossy:.4} N \
         (reuse + the plant's interval), {without:.4} N (reuse, L assumed), {stale:.4} N (law re-run on the stale state)"
    );
    // Deterministic (the simulation is seeded): measured 2.05 N lossless, 2.11 N with
    // reuse and the interval, 3.41 N assuming L, 2.51 N re-running the law.
    assert!(
        lossy < 1.1 * lossless,
        "lossy {lossy} N vs lossless {lossless} N"
    );
    assert!(
        without > 1.3 * lossy,
        "without the interval {without} N vs {lossy} N"
    );
    assert!(
        stale > 1.1 * lossy,
        "re-run on the stale state {stale} N vs {lossy} N"
    );
}

#[test]
fn a_burst_of_missing_states_is_one_long_interval_not_one_period() {
    // 5 states in a row lost out of every 50: the next state comes 6 L after the last
    // one used. Taking that gap for L (as an upper bound on believed intervals did)
    // multiplies the finite-difference velocity by 6 and kicks s and Ĥ.
    let bursty = |report_interval| {
        let mut plant = Linked::new(50, report_interval);
        plant.burst = 5;
        run(plant, LawKind::SynTdeNftsmc)
    };
    let with_interval = bursty(true);
    let assuming_l = bursty(false);
    let lossless = run(Linked::new(0, true), LawKind::SynTdeNftsmc);
    // Less one: the very first state always arrives.
    assert_eq!(
        with_interval
            .iter()
            .filter(|s| s.link.unwrap().state_missing)
            .count(),
        with_interval.len() / 50 * 5 - 1
    );
    let worst_s =
        |samples: &[Sample<2>]| worst_around_losses(samples, 50, 8, |s| s.s.map(|v| v.abs().max()));
    let worst_h = |samples: &[Sample<2>]| {
        worst_around_losses(samples, 50, 8, |s| {
            s.estimation_error.map(|e| e.abs().max())
        })
    };
    let (s_lossless, s_with, s_assuming) = (
        worst_s(&lossless),
        worst_s(&with_interval),
        worst_s(&assuming_l),
    );
    let (h_lossless, h_with, h_assuming) = (
        worst_h(&lossless),
        worst_h(&with_interval),
        worst_h(&assuming_l),
    );
    println!(
        "bursts of 5 lost in 50, 2 s Syn-TDE-NFTSMC, worst around the bursts: |s| lossless {s_lossless:.4}, \
         with the 6 L interval {s_with:.4}, assuming L {s_assuming:.4}; |H − Ĥ| {h_lossless:.4} N, {h_with:.4} N, {h_assuming:.4} N"
    );
    // Deterministic: measured |s| 0.057 lossless, 0.238 with the interval, 1.051 assuming
    // L; |H − Ĥ| 2.18 N, 2.21 N, 9.92 N.
    assert!(
        s_assuming > 2.0 * s_with,
        "|s| assuming L {s_assuming} vs with the interval {s_with}"
    );
    assert!(
        h_assuming > 2.0 * h_with,
        "|H − Ĥ| assuming L {h_assuming} N vs with the interval {h_with} N"
    );
}

/// A plant whose actuators clip at ±`limit` N (as a rig clips to its own limit), telling
/// the engine the force it really applied when `reports`.
struct Clipping {
    sim: SimulatedCkcm,
    limit: f64,
    reports: bool,
    applied: Vector<2>,
}

impl Plant<2> for Clipping {
    fn start_at_rest(&mut self, q: &Vector<2>) -> Result<(), PlantError> {
        self.sim.start_at_rest(q)
    }
    fn apply_force(&mut self, force: &Vector<2>) {
        self.applied = force.map(|f| f.clamp(-self.limit, self.limit));
        self.sim.apply_force(&self.applied);
    }
    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        self.sim.advance(dt_s)
    }
    fn measure(&mut self) -> Measurement<2> {
        self.sim.measure()
    }
    fn measures_velocity(&self) -> bool {
        self.sim.measures_velocity()
    }
    fn lumped_dynamics(&self, mbar: &Vector<2>) -> Option<Vector<2>> {
        self.sim.lumped_dynamics(mbar)
    }
    fn time_s(&self) -> f64 {
        self.sim.time_s()
    }
    fn applied_force(&self) -> Option<Vector<2>> {
        self.reports.then_some(self.applied)
    }
}

#[test]
fn the_tde_takes_the_force_the_plant_says_it_applied() {
    // The law commands beyond what the actuators give (the engine's own limit is off, as
    // when a rig's limit is below the daemon's): told the applied force, the estimate
    // Ĥ = τ(t − L) − M̄ q̈ is built on the force that moved the plant.
    let clipping = |reports| Clipping {
        sim: SimulatedCkcm::new(SimConfig::default()).unwrap(),
        limit: 10.0,
        reports,
        applied: Vector::<2>::zeros(),
    };
    let told = run(clipping(true), LawKind::TdeLinear);
    let blind = run(clipping(false), LawKind::TdeLinear);
    let clipped = told
        .iter()
        .filter(|s| s.force.iter().any(|f| f.abs() > 10.0))
        .count();
    assert!(
        clipped > 10,
        "the law asked beyond the limit on {clipped} ticks"
    );
    let worst = |samples: &[Sample<2>]| {
        samples[100..]
            .iter()
            .filter_map(|s| s.estimation_error.map(|e| e.abs().max()))
            .fold(0.0, f64::max)
    };
    let (told_err, blind_err) = (worst(&told), worst(&blind));
    println!(
        "worst |H − Ĥ| with the applied force {told_err:.3} N, with the commanded {blind_err:.3} N"
    );
    assert!(
        told_err < 0.5 * blind_err,
        "told {told_err} N, blind {blind_err} N"
    );
}
