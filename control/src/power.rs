//! Signed fractional powers and the switching functions of the sliding-mode laws.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// sign(x) with sign(0) = 0, as defined in Section 4.2.1 (NaN stays NaN).
#[inline]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        x * 0.0
    }
}

/// The signed power x^[c] = |x|^c sign(x) of Section 4.2.1; defined for every real x.
#[inline]
pub fn signed_pow(x: f64, c: f64) -> f64 {
    x.abs().powf(c) * sign(x)
}

/// The NFTSMC factor [|x|^(γ − 1)]^(−1) x of (20) in its well-defined form
/// |x|^(2 − γ) sign(x). As printed it is 0·∞ at x = 0; for 1 < γ < 2 the limit is 0.
#[inline]
pub fn nftsmc_velocity_factor(x: f64, gamma: f64) -> f64 {
    signed_pow(x, 2.0 - gamma)
}

/// The switching function applied to the sliding variable s.
///
/// The paper prints sign(s). The boundary-layer variants are not in the paper: they trade
/// a small steady error inside |s| < φ for far less chattering at a 1 ms period.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Switching {
    /// sign(s), discontinuous at s = 0 (as printed in (20) and (A4)).
    #[default]
    Sign,
    /// sat(s/φ): linear inside the boundary layer |s| < φ, ±1 outside.
    Sat {
        /// Boundary-layer width φ (same unit as s), finite and > 0.
        phi: f64,
    },
    /// tanh(s/φ): smooth everywhere.
    Tanh {
        /// Boundary-layer width φ (same unit as s), finite and > 0.
        phi: f64,
    },
}

impl Switching {
    /// Evaluates the switching function at s.
    #[inline]
    pub fn apply(self, s: f64) -> f64 {
        match self {
            Switching::Sign => sign(s),
            Switching::Sat { phi } => (s / phi).clamp(-1.0, 1.0),
            Switching::Tanh { phi } => (s / phi).tanh(),
        }
    }

    /// The boundary-layer width, when there is one.
    pub fn phi(self) -> Option<f64> {
        match self {
            Switching::Sign => None,
            Switching::Sat { phi } | Switching::Tanh { phi } => Some(phi),
        }
    }
}

impl fmt::Display for Switching {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Switching::Sign => write!(f, "sign"),
            Switching::Sat { phi } => write!(f, "sat:{phi}"),
            Switching::Tanh { phi } => write!(f, "tanh:{phi}"),
        }
    }
}

/// The text form `sign`, `sat:PHI` or `tanh:PHI` could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "switching: expected `sign`, `sat:PHI` or `tanh:PHI` with PHI a finite number > 0, got `{0}`"
)]
pub struct ParseSwitchingError(pub String);

impl FromStr for Switching {
    type Err = ParseSwitchingError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = || ParseSwitchingError(text.to_owned());
        let (kind, phi) = match text.split_once(':') {
            None if text == "sign" => return Ok(Switching::Sign),
            None => return Err(bad()),
            Some((kind, phi)) => (kind, phi.parse::<f64>().map_err(|_| bad())?),
        };
        if !(phi.is_finite() && phi > 0.0) {
            return Err(bad());
        }
        match kind {
            "sat" => Ok(Switching::Sat { phi }),
            "tanh" => Ok(Switching::Tanh { phi }),
            _ => Err(bad()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_of_zero_is_zero() {
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(sign(-0.0), 0.0);
        assert_eq!(sign(3.0), 1.0);
        assert_eq!(sign(-1e-300), -1.0);
        assert!(sign(f64::NAN).is_nan());
    }

    #[test]
    fn signed_pow_is_odd_and_matches_abs_pow() {
        for &x in &[0.0f64, 1e-9, 0.3, 2.0, 17.0] {
            let c = 19.0 / 17.0;
            assert!((signed_pow(x, c) - x.powf(c)).abs() <= 1e-15 * x.powf(c).max(1.0));
            assert_eq!(signed_pow(-x, c), -signed_pow(x, c));
        }
    }

    #[test]
    fn nftsmc_factor_equals_printed_form_away_from_zero_and_vanishes_at_zero() {
        let gamma = 11.0 / 9.0;
        for &x in &[-2.0f64, -1e-3, 1e-6, 0.5, 3.0] {
            let printed = x / x.abs().powf(gamma - 1.0);
            let ours = nftsmc_velocity_factor(x, gamma);
            assert!((printed - ours).abs() <= 1e-12 * printed.abs());
        }
        assert_eq!(nftsmc_velocity_factor(0.0, gamma), 0.0);
        let tiny = nftsmc_velocity_factor(1e-300, gamma);
        assert!(tiny.is_finite() && tiny > 0.0 && tiny < 1e-200);
    }

    #[test]
    fn switching_functions() {
        assert_eq!(Switching::Sign.apply(-0.2), -1.0);
        assert_eq!(Switching::Sat { phi: 0.5 }.apply(0.25), 0.5);
        assert_eq!(Switching::Sat { phi: 0.5 }.apply(-4.0), -1.0);
        assert!((Switching::Tanh { phi: 0.5 }.apply(0.25) - 0.5f64.tanh()).abs() < 1e-15);
    }

    #[test]
    fn switching_parses_and_prints() {
        assert_eq!("sign".parse::<Switching>(), Ok(Switching::Sign));
        assert_eq!(
            "sat:0.01".parse::<Switching>(),
            Ok(Switching::Sat { phi: 0.01 })
        );
        assert_eq!(
            "tanh:2".parse::<Switching>(),
            Ok(Switching::Tanh { phi: 2.0 })
        );
        for bad in [
            "", "sat", "sat:", "sat:-1", "tanh:0", "tanh:nan", "sine:1", "sat:inf",
        ] {
            let err = bad.parse::<Switching>().unwrap_err();
            assert!(err.to_string().starts_with("switching:"), "{err}");
        }
        assert_eq!(Switching::Sat { phi: 0.25 }.to_string(), "sat:0.25");
    }
}
