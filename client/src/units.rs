//! Numbers for people: a plain decimal with four significant digits in the SI prefix
//! that suits its magnitude (`97.49 µm`, `13.73 mm`, `999.9 µs`), and enum values as
//! words (`simulated`, `completed`). JSON output keeps the exact values instead.

/// The prefixes tried, largest first: (factor, symbol).
const PREFIXES: [(f64, &str); 5] = [(1e3, "k"), (1.0, ""), (1e-3, "m"), (1e-6, "µ"), (1e-9, "n")];

/// `value` (in `unit`, unprefixed) as `mantissa prefix+unit`, the mantissa in [1, 1000)
/// where a prefix allows it, four significant digits, no exponent. Zero is `0 unit`;
/// not finite is `NaN`, `inf` or `-inf` with the unit.
pub fn quantity(value: f64, unit: &str) -> String {
    if value == 0.0 {
        return format!("0 {unit}");
    }
    if !value.is_finite() {
        let word = if value.is_nan() {
            "NaN"
        } else if value > 0.0 {
            "inf"
        } else {
            "-inf"
        };
        return format!("{word} {unit}");
    }
    let magnitude = value.abs();
    let (factor, prefix) = PREFIXES
        .iter()
        .copied()
        .find(|(f, _)| magnitude >= *f * (1.0 - 5e-5))
        .unwrap_or(PREFIXES[PREFIXES.len() - 1]);
    let mantissa = value / factor;
    let digits_before_point = mantissa.abs().log10().floor().clamp(0.0, 3.0) as usize + 1;
    let mut decimals = 4usize.saturating_sub(digits_before_point);
    let mut text = format!("{mantissa:.decimals$}");
    // Rounding up may add a digit (99.996 → 100.00): one decimal fewer keeps four.
    let integer_digits = |t: &str| {
        t.trim_start_matches('-')
            .split('.')
            .next()
            .map_or(0, str::len)
    };
    if integer_digits(&text) + decimals > 4 && decimals > 0 {
        decimals -= 1;
        text = format!("{mantissa:.decimals$}");
    }
    // ... or carry into the next prefix (999.96 µm → 1000 µm → 1.000 mm).
    if integer_digits(&text) > 3 && factor < PREFIXES[0].0 {
        return quantity(value.signum() * factor * 1e3, unit);
    }
    format!("{text} {prefix}{unit}")
}

/// A length given in mm (as the API's metrics are), for a table cell.
pub fn mm(value_mm: f64) -> String {
    quantity(value_mm * 1e-3, "m")
}

/// Values joined with `, ` (one per joint).
pub fn each(values: &[f64], show: impl Fn(f64) -> String) -> String {
    values
        .iter()
        .map(|v| show(*v))
        .collect::<Vec<_>>()
        .join(", ")
}

/// An enum value's proto name as a word: its prefix dropped, lower case, `_` → `-`
/// (`RIG_KIND_SIMULATED` → `simulated`, `END_REASON_PLANT_LINK_LOST` →
/// `plant-link-lost`); the `…_UNSPECIFIED` value is empty.
pub fn word(proto_name: &str, prefix: &str) -> String {
    let rest = proto_name.strip_prefix(prefix).unwrap_or(proto_name);
    if rest == "UNSPECIFIED" {
        return String::new();
    }
    rest.to_ascii_lowercase().replace('_', "-")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantities_take_the_prefix_of_their_magnitude_with_four_digits() {
        assert_eq!(mm(9.749e-2), "97.49 µm");
        assert_eq!(mm(13.7277), "13.73 mm");
        assert_eq!(mm(1.121e1), "11.21 mm");
        assert_eq!(quantity(9.999e-4, "s"), "999.9 µs");
        assert_eq!(quantity(2.0, "s"), "2.000 s");
        assert_eq!(quantity(1.3287, "N"), "1.329 N");
        assert_eq!(quantity(0.0177, "N"), "17.70 mN");
        assert_eq!(quantity(-4.07e-6, "m"), "-4.070 µm");
        assert_eq!(quantity(1234.5, "m"), "1.234 km");
        assert_eq!(quantity(3.2e-12, "m"), "0.003 nm");
        assert_eq!(quantity(0.0, "N"), "0 N");
        assert_eq!(quantity(f64::NAN, "N"), "NaN N");
        assert_eq!(quantity(f64::NEG_INFINITY, "m"), "-inf m");
    }

    #[test]
    fn rounding_that_carries_moves_to_the_next_prefix() {
        assert_eq!(quantity(999.96e-6, "m"), "1.000 mm");
        assert_eq!(quantity(-0.99999, "m"), "-1.000 m");
        assert_eq!(quantity(999.94e-6, "m"), "999.9 µm");
        assert_eq!(quantity(99.996e-3, "m"), "100.0 mm");
        assert_eq!(quantity(9.99996, "N"), "10.00 N");
    }

    #[test]
    fn enum_values_become_words() {
        assert_eq!(word("RIG_KIND_SIMULATED", "RIG_KIND_"), "simulated");
        assert_eq!(
            word("END_REASON_PLANT_LINK_LOST", "END_REASON_"),
            "plant-link-lost"
        );
        assert_eq!(word("END_REASON_UNSPECIFIED", "END_REASON_"), "");
        assert_eq!(word("UNKNOWN", "RUN_STATE_"), "unknown");
        assert_eq!(each(&[13.7277, 9.749e-2], mm), "13.73 mm, 97.49 µm");
    }
}
