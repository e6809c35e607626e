//! JSON has no NaN or ∞: serde_json writes a non-finite float as `null`. These read a
//! `null` back as NaN, so a recording whose last tick saw a non-finite value (the tick
//! that tripped the non-finite rule) still reads back whole. A limit, where ∞ means
//! "none", is written through [`bound`] instead, which keeps ±∞ (as `"inf"`, `"-inf"`);
//! [`bounds`] and [`opt_bound`] do the same for a list and an optional float, for every
//! computed float a stored file holds (scores, steps, times).

use serde::{Deserialize, Deserializer};

/// An `f64` that may have been written as `null`.
pub fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// NaN, for `#[serde(default = …)]`: a field absent from an older record.
pub fn nan() -> f64 {
    f64::NAN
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

/// A float that must read back exactly, infinities included: finite values as JSON
/// numbers, `"inf"`, `"-inf"` and `"nan"` otherwise (for `#[serde(with = …)]`).
pub mod bound {
    use serde::{Deserialize, Deserializer, Serializer, de::Error as _};

    /// Writes `v` as a number, or as `"inf"`, `"-inf"`, `"nan"`.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        match *v {
            v if v.is_finite() => s.serialize_f64(v),
            v if v.is_nan() => s.serialize_str("nan"),
            v if v > 0.0 => s.serialize_str("inf"),
            _ => s.serialize_str("-inf"),
        }
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Written {
        Number(f64),
        Word(String),
    }

    /// Reads what [`serialize`] wrote.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match Written::deserialize(d)? {
            Written::Number(v) => Ok(v),
            Written::Word(w) => match w.as_str() {
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                "nan" => Ok(f64::NAN),
                other => Err(D::Error::custom(format!(
                    "expected a number, \"inf\", \"-inf\" or \"nan\", got \"{other}\""
                ))),
            },
        }
    }
}

/// Four floats through [`bound`] (a workspace box).
pub mod bounds4 {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Bound(#[serde(with = "super::bound")] f64);

    /// Writes each of `v` as [`super::bound`] does.
    pub fn serialize<S: Serializer>(v: &[f64; 4], s: S) -> Result<S::Ok, S::Error> {
        v.map(Bound).serialize(s)
    }

    /// Reads what [`serialize`] wrote.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 4], D::Error> {
        Ok(<[Bound; 4]>::deserialize(d)?.map(|b| b.0))
    }
}

/// A list of floats, each through [`bound`] (for `#[serde(with = …)]`).
pub mod bounds {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Bound(#[serde(with = "super::bound")] f64);

    /// Writes each of `v` as [`super::bound`] does.
    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| Bound(*x)))
    }

    /// Reads what [`serialize`] wrote.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Bound>::deserialize(d)?
            .into_iter()
            .map(|b| b.0)
            .collect())
    }
}

/// An optional float through [`bound`] (`null` is `None`).
pub mod opt_bound {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Bound(#[serde(with = "super::bound")] f64);

    /// Writes `v` as [`super::bound`] does, `None` as `null`.
    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        v.map(Bound).serialize(s)
    }

    /// Reads what [`serialize`] wrote.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        Ok(Option::<Bound>::deserialize(d)?.map(|b| b.0))
    }
}

/// Two floats through [`bound`] (a streamed setpoint's position).
pub mod bound_pair {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Bound(#[serde(with = "super::bound")] f64);

    /// Writes each of `v` as [`super::bound`] does.
    pub fn serialize<S: Serializer>(v: &[f64; 2], s: S) -> Result<S::Ok, S::Error> {
        v.map(Bound).serialize(s)
    }

    /// Reads what [`serialize`] wrote.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
        Ok(<[Bound; 2]>::deserialize(d)?.map(|b| b.0))
    }
}

/// An optional pair through [`bound`] (`null` or absent is `None`).
pub mod opt_bound_pair {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Bound(#[serde(with = "super::bound")] f64);

    /// Writes `v` as [`super::bound`] does, `None` as `null`.
    pub fn serialize<S: Serializer>(v: &Option<[f64; 2]>, s: S) -> Result<S::Ok, S::Error> {
        v.map(|p| p.map(Bound)).serialize(s)
    }

    /// Reads what [`serialize`] wrote.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
        Ok(Option::<[Bound; 2]>::deserialize(d)?.map(|p| p.map(|b| b.0)))
    }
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

    #[derive(serde::Serialize, serde::Deserialize, Debug)]
    struct Limits {
        #[serde(with = "super::bound")]
        v: f64,
        #[serde(with = "super::bounds4")]
        b: [f64; 4],
    }

    #[test]
    fn bounds_keep_their_infinities_and_bits() {
        let limits = Limits {
            v: 0.1 + 0.2,
            b: [f64::NEG_INFINITY, f64::INFINITY, -0.25, f64::NAN],
        };
        let text = serde_json::to_string(&limits).unwrap();
        assert_eq!(
            text,
            r#"{"v":0.30000000000000004,"b":["-inf","inf",-0.25,"nan"]}"#
        );
        let back: Limits = serde_json::from_str(&text).unwrap();
        assert_eq!(back.v.to_bits(), limits.v.to_bits());
        assert_eq!(back.b[..3], limits.b[..3]);
        assert!(back.b[3].is_nan());
        let wrong = serde_json::from_str::<Limits>(r#"{"v":"big","b":[1,2,3,4]}"#);
        assert!(wrong.unwrap_err().to_string().contains(r#"got "big""#));
    }

    #[derive(serde::Serialize, serde::Deserialize, Debug)]
    struct Lists {
        #[serde(with = "super::bounds")]
        v: Vec<f64>,
        #[serde(with = "super::opt_bound")]
        o: Option<f64>,
        #[serde(with = "super::opt_bound")]
        n: Option<f64>,
    }

    #[test]
    fn lists_and_options_keep_their_infinities_and_nan() {
        let lists = Lists {
            v: vec![f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 1.0 / 3.0],
            o: Some(f64::NEG_INFINITY),
            n: None,
        };
        let text = serde_json::to_string(&lists).unwrap();
        assert_eq!(
            text,
            r#"{"v":["inf","-inf","nan",0.3333333333333333],"o":"-inf","n":null}"#
        );
        let back: Lists = serde_json::from_str(&text).unwrap();
        assert_eq!(back.v[..2], [f64::INFINITY, f64::NEG_INFINITY]);
        assert!(back.v[2].is_nan());
        assert_eq!(back.v[3].to_bits(), (1.0f64 / 3.0).to_bits());
        assert_eq!((back.o, back.n), (Some(f64::NEG_INFINITY), None));
    }
}
