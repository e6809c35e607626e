//! JSON has no NaN or ∞: serde_json writes a non-finite float as `null`. These read a
//! `null` back as NaN, so a recording whose last tick saw a non-finite value (the tick
//! that tripped the non-finite rule) still reads back whole.

use serde::{Deserialize, Deserializer};

/// An `f64` that may have been written as `null`.
pub fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// A pair of floats, each of which may have been written as `null`.
pub fn pair_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let [a, b] = <[Option<f64>; 2]>::deserialize(d)?;
    Ok([a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN)])
}

/// An optional pair of floats, each of which may have been written as `null`.
pub fn opt_pair_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    Ok(Option::<[Option<f64>; 2]>::deserialize(d)?
        .map(|[a, b]| [a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN)]))
}

#[cfg(test)]
mod tests {
    #[derive(serde::Serialize, serde::Deserialize, Debug)]
    struct Row {
        #[serde(deserialize_with = "super::f64_or_nan")]
        v: f64,
        #[serde(deserialize_with = "super::pair_or_nan")]
        p: [f64; 2],
        #[serde(default, deserialize_with = "super::opt_pair_or_nan")]
        o: Option<[f64; 2]>,
    }

    #[test]
    fn non_finite_values_survive_a_round_trip_as_nan() {
        let row = Row {
            v: f64::INFINITY,
            p: [1.5, f64::NAN],
            o: Some([f64::NEG_INFINITY, 2.0]),
        };
        let text = serde_json::to_string(&row).unwrap();
        assert_eq!(text, r#"{"v":null,"p":[1.5,null],"o":[null,2.0]}"#);
        let back: Row = serde_json::from_str(&text).unwrap();
        assert!(back.v.is_nan() && back.p[0] == 1.5 && back.p[1].is_nan());
        assert_eq!(back.o.map(|o| o[1]), Some(2.0));
        let none: Row = serde_json::from_str(r#"{"v":1.0,"p":[1.0,2.0],"o":null}"#).unwrap();
        assert_eq!(none.o, None);
    }
}
