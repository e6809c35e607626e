//! The values of ckcmctl's enum flags, as clap value enums named as the command line
//! spells them, each with its API counterpart; and the `sign|sat:PHI|tanh:PHI` parser of
//! `--switching` (a value with a number, so a parser rather than an enum), which reads
//! the text as `ckcm_control::Switching` does.

use ckcm_proto::v1 as pb;

/// `--law`: the five laws, in the paper's order, and `custom` (a WebAssembly module).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Law {
    /// LINEAR: PD control (A1), no time-delay estimation.
    Linear,
    /// TDE-LINEAR: TDE plus PD on the joint errors (A2).
    TdeLinear,
    /// Syn-TDE-LINEAR: TDE plus PD on the cross-coupling errors (A3).
    SynTdeLinear,
    /// Syn-TDE-SMC: TDE plus sliding-mode control (A4).
    SynTdeSmc,
    /// Syn-TDE-NFTSMC: the proposed law, TDE plus nonsingular fast terminal SMC.
    SynTdeNftsmc,
    /// A law of your own: a WebAssembly module (`--module FILE.wasm`).
    Custom,
}

impl From<Law> for pb::Law {
    fn from(law: Law) -> Self {
        match law {
            Law::Linear => pb::Law::Linear,
            Law::TdeLinear => pb::Law::TdeLinear,
            Law::SynTdeLinear => pb::Law::SynTdeLinear,
            Law::SynTdeSmc => pb::Law::SynTdeSmc,
            Law::SynTdeNftsmc => pb::Law::SynTdeNftsmc,
            Law::Custom => pb::Law::Custom,
        }
    }
}

/// `--clock` of `runs start`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Clock {
    /// Paced by the wall clock, one tick per control period.
    Realtime,
    /// As fast as the machine computes the ticks.
    Accelerated,
}

impl From<Clock> for pb::Clock {
    fn from(clock: Clock) -> Self {
        match clock {
            Clock::Realtime => pb::Clock::Realtime,
            Clock::Accelerated => pb::Clock::Accelerated,
        }
    }
}

/// `--sync` of `paper`: the synchronization matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Sync {
    /// The paper's cyclic matrix (12).
    Cyclic,
    /// The tridiagonal band, without wrap-around corners.
    Tridiagonal,
}

impl From<Sync> for pb::SyncMatrix {
    fn from(sync: Sync) -> Self {
        match sync {
            Sync::Cyclic => pb::SyncMatrix::Cyclic,
            Sync::Tridiagonal => pb::SyncMatrix::Tridiagonal,
        }
    }
}

/// `--velocity` of `paper`: where ė comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Velocity {
    /// The plant's measured velocity.
    Measured,
    /// The backward difference of measured positions.
    Difference,
}

impl From<Velocity> for pb::VelocitySource {
    fn from(velocity: Velocity) -> Self {
        match velocity {
            Velocity::Measured => pb::VelocitySource::Measured,
            Velocity::Difference => pb::VelocitySource::Difference,
        }
    }
}

/// `--trajectory`: the kind of desired path (its parameters are flags of their own).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TrajectoryKind {
    /// (52) as printed.
    Paper,
    /// A circle: --center, --radius, --angular-velocity, --phase.
    Circle,
    /// A straight line at constant speed: --from, --to, --move-duration.
    Line,
    /// A minimum-jerk move, rest to rest: --from, --to, --move-duration.
    MinimumJerk,
    /// Minimum-jerk segments through the --waypoint T:X,Y points.
    Waypoints,
    /// The client's own points, sent later with `runs stream`: --lookahead,
    /// --max-gap, --interpolation, --start, --first-point-timeout.
    Streamed,
}

/// How a streamed run joins its points.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Cubic Hermite (velocities from the neighbouring points).
    Cubic,
    /// Straight segments.
    Linear,
}

impl Interpolation {
    /// The API's value.
    pub fn to_proto(self) -> ckcm_proto::v1::trajectory::Interpolation {
        use ckcm_proto::v1::trajectory::Interpolation as P;
        match self {
            Interpolation::Cubic => P::Cubic,
            Interpolation::Linear => P::Linear,
        }
    }
}

impl std::fmt::Display for TrajectoryKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let value = clap::ValueEnum::to_possible_value(self).ok_or(std::fmt::Error)?;
        f.write_str(value.get_name())
    }
}

/// `--switching` and `--set switching=`: `sign`, `sat:PHI` or `tanh:PHI` (PHI finite and
/// > 0) as the API's switching function. The error is the text clap (or `--set`) shows.
pub fn switching(text: &str) -> Result<pb::Switching, String> {
    use ckcm_control::Switching;
    use pb::switching::Kind;
    // The flag's name is said by clap (or by `--set switching`), so not again here.
    let parsed = text.parse::<Switching>().map_err(|e| {
        let message = e.to_string();
        message
            .strip_prefix("switching: ")
            .map_or(message.clone(), str::to_owned)
    })?;
    let (kind, phi) = match parsed {
        Switching::Sign => (Kind::Sign, 0.0),
        Switching::Sat { phi } => (Kind::Sat, phi),
        Switching::Tanh { phi } => (Kind::Tanh, phi),
    };
    Ok(pb::Switching {
        kind: kind.into(),
        phi,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    /// The command-line name of a value, upper-cased with `_`: `syn-tde-nftsmc` →
    /// `SYN_TDE_NFTSMC`, the proto name without its enum's prefix.
    fn proto_suffix(value: &impl ValueEnum) -> String {
        value
            .to_possible_value()
            .expect("no skipped values")
            .get_name()
            .to_ascii_uppercase()
            .replace('-', "_")
    }

    #[test]
    fn every_value_is_named_as_its_proto_counterpart() {
        for law in Law::value_variants() {
            let name = format!("LAW_{}", proto_suffix(law));
            assert_eq!(
                pb::Law::from_str_name(&name),
                Some((*law).into()),
                "{law:?}"
            );
        }
        for clock in Clock::value_variants() {
            let name = format!("CLOCK_{}", proto_suffix(clock));
            assert_eq!(pb::Clock::from_str_name(&name), Some((*clock).into()));
        }
        for sync in Sync::value_variants() {
            let name = format!("SYNC_MATRIX_{}", proto_suffix(sync));
            assert_eq!(pb::SyncMatrix::from_str_name(&name), Some((*sync).into()));
        }
        for velocity in Velocity::value_variants() {
            let name = format!("VELOCITY_SOURCE_{}", proto_suffix(velocity));
            assert_eq!(
                pb::VelocitySource::from_str_name(&name),
                Some((*velocity).into())
            );
        }
    }

    /// `--law` takes exactly the control crate's machine names, in the paper's order,
    /// then `custom`.
    #[test]
    fn law_names_are_the_control_crates() {
        let mut names: Vec<String> = Law::value_variants()
            .iter()
            .map(|l| l.to_possible_value().unwrap().get_name().to_owned())
            .collect();
        assert_eq!(names.pop().as_deref(), Some("custom"));
        let control: Vec<&str> = ckcm_control::LawKind::ALL
            .iter()
            .map(|k| k.name())
            .collect();
        assert_eq!(names, control);
    }

    #[test]
    fn trajectory_kinds_are_named_as_on_the_command_line() {
        let names: Vec<String> = TrajectoryKind::value_variants()
            .iter()
            .map(ToString::to_string)
            .collect();
        assert_eq!(
            names,
            [
                "paper",
                "circle",
                "line",
                "minimum-jerk",
                "waypoints",
                "streamed"
            ]
        );
    }

    #[test]
    fn switching_reads_sign_sat_and_tanh() {
        use pb::switching::Kind;
        let s = switching("sign").unwrap();
        assert_eq!((s.kind, s.phi), (Kind::Sign as i32, 0.0));
        let s = switching("sat:0.05").unwrap();
        assert_eq!((s.kind, s.phi), (Kind::Sat as i32, 0.05));
        let s = switching("tanh:2").unwrap();
        assert_eq!((s.kind, s.phi), (Kind::Tanh as i32, 2.0));
        for bad in [
            "", "sat", "sat:", "sat:-1", "sat:0", "tanh:inf", "tanh:NaN", "cube:1",
        ] {
            let e = switching(bad).unwrap_err();
            assert!(
                !e.starts_with("switching")
                    && e.contains("sat:PHI")
                    && e.contains(&format!("`{bad}`")),
                "{bad}: {e}"
            );
        }
    }
}
