//! `[rigs.ID.remote]`: where a remote rig is and how its link behaves (docs/daemon.md,
//! "Remote rigs"; the protocol is docs/rig-protocol.md).

use ckcm_control::FieldErrors;
use std::net::{SocketAddr, ToSocketAddrs};
use std::time::Duration;

use serde::{Deserialize, Serialize};

/// Who keeps time on the link.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RemoteMode {
    /// The rig sends a STATE every period on its own clock (a real rig).
    RigClocked,
    /// The rig advances only when the daemon's COMMAND arrives (a remote simulator).
    Lockstep,
}

/// The bounds of `max_missed_in_row` (docs/rig-protocol.md §5).
pub const MAX_MISSED_RANGE: (u16, u16) = (1, 1000);
/// The bounds of every timeout of the link, ms.
pub const TIMEOUT_MS_RANGE: (u64, u64) = (1, 60_000);

/// `[rigs.ID.remote]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RemoteConfig {
    /// host:port of the rig, resolved when the configuration is loaded.
    pub address: String,
    /// `lockstep` or `rig_clocked`.
    pub mode: RemoteMode,
    /// N: the rig latches after N periods without a command, and the daemon ends a run
    /// PLANT_LINK_LOST after N missing states in a row.
    #[serde(default = "default_max_missed")]
    pub max_missed_in_row: u16,
    /// How long each HELLO waits for its WELCOME, ms.
    #[serde(default = "default_timeout_ms")]
    pub connect_timeout_ms: u64,
    /// Lockstep: how long without STATE k + 1 before PLANT_LINK_LOST, ms (also bounds
    /// START's wait for STATE 0 and ResetRig's wait for the latch to clear).
    #[serde(default = "default_timeout_ms")]
    pub lockstep_timeout_ms: u64,
    /// Lockstep: COMMAND k (or START) is sent again every this many ms until answered.
    #[serde(default = "default_retry_ms")]
    pub lockstep_retry_ms: u64,
    /// The control periods the rig accepts, [shortest, longest] ms: a run at a period
    /// outside it is refused before any HELLO, and the idle link handshakes inside it
    /// (at 1 ms if it can, else the nearest end; a period refusal makes it try twice the
    /// period, up to the longest, then from the shortest again).
    #[serde(default = "default_period_range_ms")]
    pub period_range_ms: [f64; 2],
}

/// The widest `period_range_ms`, ms: 10 µs (the shortest period ckcm-plant and the C
/// rig accept) to 4,000 ms (a HELLO's `period_ns` is a u32 of ns: 4,294 ms at most).
pub const PERIOD_RANGE_MS: (f64, f64) = (0.01, 4000.0);

fn default_max_missed() -> u16 {
    20
}
fn default_timeout_ms() -> u64 {
    1000
}
fn default_retry_ms() -> u64 {
    20
}
fn default_period_range_ms() -> [f64; 2] {
    [0.01, 1000.0]
}

/// The period the idle link handshakes at first, ms (clamped into `period_range_ms`).
const IDLE_PERIOD_MS: f64 = 1.0;

impl RemoteConfig {
    /// The rig's address, resolved (the first address the name resolves to).
    pub fn resolve(&self) -> Result<SocketAddr, String> {
        match self.address.to_socket_addrs() {
            Ok(mut addrs) => addrs
                .next()
                .ok_or_else(|| format!("`{}` resolves to no address", self.address)),
            Err(e) => Err(format!(
                "must be host:port of the rig, `{}` does not resolve: {e}",
                self.address
            )),
        }
    }

    /// `connect_timeout_ms` as a duration.
    pub fn connect_timeout(&self) -> Duration {
        Duration::from_millis(self.connect_timeout_ms)
    }

    /// `lockstep_timeout_ms` as a duration.
    pub fn lockstep_timeout(&self) -> Duration {
        Duration::from_millis(self.lockstep_timeout_ms)
    }

    /// `lockstep_retry_ms` as a duration.
    pub fn lockstep_retry(&self) -> Duration {
        Duration::from_millis(self.lockstep_retry_ms)
    }

    /// `period_range_ms` in ns, [shortest, longest].
    pub fn period_range_ns(&self) -> [u32; 2] {
        self.period_range_ms.map(|ms| (ms * 1e6).round() as u32)
    }

    /// The period the idle link's first HELLO asks for, ns: 1 ms, clamped into the range.
    pub fn idle_period_ns(&self) -> u32 {
        let [lo, hi] = self.period_range_ns();
        ((IDLE_PERIOD_MS * 1e6) as u32).clamp(lo, hi)
    }

    /// The period to ask for after the rig refused `refused_ns` as a period: twice it, up
    /// to the range's longest; after the longest, the shortest again.
    pub fn next_period_ns(&self, refused_ns: u32) -> u32 {
        let [lo, hi] = self.period_range_ns();
        if refused_ns >= hi {
            lo
        } else {
            refused_ns.saturating_mul(2).clamp(lo, hi)
        }
    }

    /// Records every rule `[rigs.{id}.remote]` breaks.
    pub(super) fn validate(&self, id: &str, errors: &mut FieldErrors) {
        if let Err(rule) = self.resolve() {
            errors.push(format!("rigs.{id}.remote.address"), rule);
        }
        let (lo, hi) = MAX_MISSED_RANGE;
        if !(lo..=hi).contains(&self.max_missed_in_row) {
            errors.push(
                format!("rigs.{id}.remote.max_missed_in_row"),
                format!(
                    "must be between {lo} and {hi}, got {}",
                    self.max_missed_in_row
                ),
            );
        }
        let (lo, hi) = TIMEOUT_MS_RANGE;
        for (key, v) in [
            ("connect_timeout_ms", self.connect_timeout_ms),
            ("lockstep_timeout_ms", self.lockstep_timeout_ms),
            ("lockstep_retry_ms", self.lockstep_retry_ms),
        ] {
            if !(lo..=hi).contains(&v) {
                errors.push(
                    format!("rigs.{id}.remote.{key}"),
                    format!("must be between {lo} and {hi} ms, got {v}"),
                );
            }
        }
        let [lo, hi] = self.period_range_ms;
        let (min, max) = PERIOD_RANGE_MS;
        if !(lo >= min && lo <= hi && hi <= max) {
            errors.push(format!("rigs.{id}.remote.period_range_ms"), format!("must be [shortest, longest] with {min} ≤ shortest ≤ longest ≤ {max} ms, got [{}, {}]",
                ckcm_control::params::short(lo),
                ckcm_control::params::short(hi)
            ));
        }
        if self.lockstep_retry_ms >= self.lockstep_timeout_ms {
            errors.push(
                format!("rigs.{id}.remote.lockstep_retry_ms"),
                format!(
                    "must be below lockstep_timeout_ms ({}), got {}",
                    self.lockstep_timeout_ms, self.lockstep_retry_ms
                ),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::config::tests::{errors_of, load};
    use crate::config::{Overrides, RemoteMode, RigKindConfig};

    const REMOTE: &str = "[rigs.lab]\nkind = \"remote\"\n[rigs.lab.remote]\naddress = \"127.0.0.1:7700\"\nmode = \"lockstep\"\n";

    #[test]
    fn a_remote_rig_takes_the_link_defaults() {
        let c = load(Some(REMOTE), &[], &Overrides::default()).unwrap();
        let rig = &c.rigs["lab"];
        assert_eq!(rig.kind, RigKindConfig::Remote);
        let remote = rig.remote.as_ref().unwrap();
        assert_eq!(remote.mode, RemoteMode::Lockstep);
        assert_eq!(
            (
                remote.max_missed_in_row,
                remote.connect_timeout_ms,
                remote.lockstep_timeout_ms,
                remote.lockstep_retry_ms
            ),
            (20, 1000, 1000, 20)
        );
        assert_eq!(remote.resolve().unwrap().port(), 7700);
        assert_eq!(remote.period_range_ms, [0.01, 1000.0]);
        assert_eq!(remote.idle_period_ns(), 1_000_000);
    }

    #[test]
    fn the_idle_period_is_chosen_inside_the_rigs_range() {
        let c = load(
            Some(&format!("{REMOTE}period_range_ms = [2.5, 20.0]\n")),
            &[],
            &Overrides::default(),
        )
        .unwrap();
        let remote = c.rigs["lab"].remote.as_ref().unwrap();
        assert_eq!(remote.period_range_ns(), [2_500_000, 20_000_000]);
        // 1 ms is below the range: its shortest end; each refusal doubles, up to the
        // longest, then from the shortest again.
        assert_eq!(remote.idle_period_ns(), 2_500_000);
        assert_eq!(remote.next_period_ns(2_500_000), 5_000_000);
        assert_eq!(remote.next_period_ns(15_000_000), 20_000_000);
        assert_eq!(remote.next_period_ns(20_000_000), 2_500_000);
        for bad in ["[2.0, 1.0]", "[0.0, 1.0]", "[1.0, 5000.0]", "[nan, 1.0]"] {
            let errors = errors_of(&format!("{REMOTE}period_range_ms = {bad}\n"), &[]);
            assert_eq!(errors.len(), 1, "{bad}: {errors:?}");
            assert!(
                errors[0].starts_with("rigs.lab.remote.period_range_ms: must be [shortest, longest] with 0.01 ≤ shortest ≤ longest ≤ 4000 ms, got"),
                "{errors:?}"
            );
        }
    }

    #[test]
    fn every_bad_link_value_is_named_with_its_rule() {
        let errors = errors_of(
            "[rigs.lab]\nkind = \"remote\"\n[rigs.lab.remote]\naddress = \"no-port-here\"\nmode = \"rig_clocked\"\nmax_missed_in_row = 0\nconnect_timeout_ms = 0\nlockstep_timeout_ms = 100\nlockstep_retry_ms = 100\n",
            &[],
        );
        assert_eq!(errors.len(), 4, "{errors:?}");
        assert!(errors[0].starts_with("rigs.lab.remote.address: must be host:port of the rig, `no-port-here` does not resolve"), "{errors:?}");
        assert_eq!(
            errors[1..],
            [
                "rigs.lab.remote.max_missed_in_row: must be between 1 and 1000, got 0",
                "rigs.lab.remote.connect_timeout_ms: must be between 1 and 60000 ms, got 0",
                "rigs.lab.remote.lockstep_retry_ms: must be below lockstep_timeout_ms (100), got 100",
            ]
        );
        let errors = errors_of(
            "[rigs.lab]\nkind = \"remote\"\n[rigs.lab.remote]\naddress = \"127.0.0.1:7700\"\nmode = \"lockstep\"\nmax_missed_in_row = 1001\nlockstep_timeout_ms = 60001\n",
            &[],
        );
        assert_eq!(
            errors,
            [
                "rigs.lab.remote.max_missed_in_row: must be between 1 and 1000, got 1001",
                "rigs.lab.remote.lockstep_timeout_ms: must be between 1 and 60000 ms, got 60001",
            ]
        );
    }

    #[test]
    fn remote_and_kind_must_agree() {
        let errors = errors_of("[rigs.lab]\nkind = \"remote\"\n", &[]);
        assert_eq!(
            errors,
            ["rigs.lab.remote: is required for kind = \"remote\" (address, mode)"]
        );
        let errors = errors_of(
            "[rigs.sim0]\nkind = \"simulated\"\n[rigs.sim0.remote]\naddress = \"127.0.0.1:7700\"\nmode = \"lockstep\"\n",
            &[],
        );
        assert_eq!(
            errors,
            ["rigs.sim0.remote: only a rig of kind = \"remote\" has a [remote] section"]
        );
    }
}
