//! How often the live view sends a sample and a scene: every `decimation`-th tick of the
//! run (`[foxglove] sample_rate_hz` in run time, as a gRPC subscriber's decimation), and
//! a scene every `scene_every` ticks (about [`SCENE_RATE_HZ`], on a sample tick).

/// Scenes per second of run time the live view draws at most: the 3D panel renders at
/// screen rate, so more would only load the socket.
pub const SCENE_RATE_HZ: f64 = 30.0;

/// What the live view sends of one run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cadence {
    /// Every how many ticks a sample (≥ 1).
    pub decimation: u64,
    /// Every how many ticks a scene: a multiple of `decimation`.
    pub scene_every: u64,
}

impl Cadence {
    /// The cadence for a run of period `period_s` viewed at `sample_rate_hz`: the
    /// decimation whose rate is nearest (never below one tick), and scenes on every
    /// k-th sample so that they come at about [`SCENE_RATE_HZ`] or, when samples come
    /// slower than that, on every sample.
    pub fn new(period_s: f64, sample_rate_hz: f64) -> Self {
        let decimation = ticks_per(period_s, sample_rate_hz);
        let sample_hz = 1.0 / (period_s * decimation as f64);
        let per_scene = if sample_hz.is_finite() && sample_hz > SCENE_RATE_HZ {
            (sample_hz / SCENE_RATE_HZ).round().max(1.0) as u64
        } else {
            1
        };
        Cadence {
            decimation,
            scene_every: decimation.saturating_mul(per_scene),
        }
    }

    /// Whether `tick` carries a sample.
    pub fn sample_at(&self, tick: u64) -> bool {
        tick.is_multiple_of(self.decimation)
    }

    /// Whether `tick` carries a scene.
    pub fn scene_at(&self, tick: u64) -> bool {
        tick.is_multiple_of(self.scene_every)
    }

    /// The sample rate this cadence gives a run of period `period_s`, Hz.
    pub fn sample_rate_hz(&self, period_s: f64) -> f64 {
        1.0 / (period_s * self.decimation as f64)
    }
}

/// Ticks of `period_s` per period of `rate_hz`, rounded, at least 1 (a period or a
/// rate that is not a positive finite number gives 1: every tick).
fn ticks_per(period_s: f64, rate_hz: f64) -> u64 {
    let ticks = (1.0 / (period_s * rate_hz)).round();
    if ticks.is_finite() && ticks >= 1.0 {
        // Saturating: a rate of 1e-300 Hz is every u64::MAX ticks, not a wrap.
        ticks as u64
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_250_hz_of_a_1_khz_loop_is_every_4th_tick_and_scenes_every_32nd() {
        let c = Cadence::new(1e-3, 250.0);
        assert_eq!(
            c,
            Cadence {
                decimation: 4,
                scene_every: 32
            }
        );
        assert!((c.sample_rate_hz(1e-3) - 250.0).abs() < 1e-9);
        // The paper's period (0.9999 ms) rounds to the same decimation, 250.03 Hz.
        let paper = Cadence::new(0.9999e-3, 250.0);
        assert_eq!(paper.decimation, 4);
        assert!((paper.sample_rate_hz(0.9999e-3) - 250.025).abs() < 1e-3);
        let kept: Vec<u64> = (0..20).filter(|&t| c.sample_at(t)).collect();
        assert_eq!(kept, [0, 4, 8, 12, 16]);
        assert!(c.scene_at(0) && c.scene_at(64) && !c.scene_at(36));
    }

    #[test]
    fn rates_round_to_the_nearest_decimation_and_never_below_one_tick() {
        // 300 Hz of a 1 kHz loop: 3.33 ticks → every 3rd (333 Hz).
        assert_eq!(Cadence::new(1e-3, 300.0).decimation, 3);
        // Faster than the loop, or exactly its rate: every tick.
        assert_eq!(Cadence::new(1e-3, 5000.0).decimation, 1);
        assert_eq!(Cadence::new(1e-3, 1000.0).decimation, 1);
        // 10 Hz of a 1 kHz loop: every 100th, and a scene with every sample (below 30 Hz).
        assert_eq!(
            Cadence::new(1e-3, 10.0),
            Cadence {
                decimation: 100,
                scene_every: 100
            }
        );
        // Not positive and finite: every tick (config validation refuses these anyway).
        for rate in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(Cadence::new(1e-3, rate).decimation, 1, "rate {rate}");
        }
        // A tiny rate saturates instead of wrapping.
        assert_eq!(Cadence::new(1e-3, 1e-300).decimation, u64::MAX);
        assert_eq!(Cadence::new(1e-3, 1e-300).scene_every, u64::MAX);
    }

    #[test]
    fn scene_ticks_are_sample_ticks() {
        for (period, rate) in [(1e-3, 250.0), (1e-3, 300.0), (5e-4, 100.0), (2e-3, 1000.0)] {
            let c = Cadence::new(period, rate);
            assert_eq!(c.scene_every % c.decimation, 0, "{period} s at {rate} Hz");
            let scenes = (0..10_000).filter(|&t| c.scene_at(t)).count() as f64;
            let scene_hz = scenes / (10_000.0 * period);
            assert!(scene_hz <= SCENE_RATE_HZ * 1.5, "{scene_hz} Hz");
        }
    }
}
