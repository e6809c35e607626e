//! Strategies: numbers (plausible and weird), gains, switching, exponents, controller
//! specs and ids, and CreateController requests.

use super::*;

// ---------------------------------------------------------------------------------------
// Strategies
// ---------------------------------------------------------------------------------------

/// A message around a oneof: absent (weight 1), present with nothing chosen (1), or
/// holding one of `choice` (`weight`).
pub(crate) fn oneof_message<T, M>(
    choice: impl Strategy<Value = T> + 'static,
    weight: u32,
    wrap: fn(Option<T>) -> M,
) -> BoxedStrategy<Option<M>>
where
    T: std::fmt::Debug + 'static,
    M: Clone + std::fmt::Debug + 'static,
{
    prop_oneof![
        1 => Just(None),
        1 => Just(Some(wrap(None))),
        weight => choice.prop_map(move |c| Some(wrap(Some(c)))),
    ]
    .boxed()
}

/// Values that break most rules, and some extreme ones that break none.
pub(crate) fn weird() -> BoxedStrategy<f64> {
    prop_oneof![
        select(vec![
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            5e-324,
            -5e-324,
            f64::MIN_POSITIVE,
            1e-300,
            -1.0,
            1e308,
            f64::MAX,
            f64::MIN,
        ]),
        any::<f64>(),
    ]
    .boxed()
}

/// Mostly a plausible number in [lo, hi), sometimes a weird one.
pub(crate) fn num(lo: f64, hi: f64) -> BoxedStrategy<f64> {
    prop_oneof![10 => lo..hi, 1 => weird()].boxed()
}

/// A per-joint vector: mostly two plausible entries, sometimes a wrong length or a weird
/// entry.
pub(crate) fn joints(lo: f64, hi: f64) -> BoxedStrategy<Vec<f64>> {
    prop_oneof![
        14 => [lo..hi, lo..hi].prop_map(|v| v.to_vec()),
        1 => vec(weird(), 0..4),
        1 => (lo..hi, weird(), any::<bool>())
            .prop_map(|(a, b, swap)| if swap { vec![b, a] } else { vec![a, b] }),
        1 => vec(lo..hi, 3..5),
    ]
    .boxed()
}

pub(crate) fn enum_value(valid: std::ops::RangeInclusive<i32>) -> BoxedStrategy<i32> {
    prop_oneof![12 => valid, 1 => Just(0), 1 => any::<i32>()].boxed()
}

pub(crate) fn switching() -> BoxedStrategy<Option<pb::Switching>> {
    prop_oneof![
        2 => Just(None),
        3 => (enum_value(0..=3), num(1e-3, 0.1)).prop_map(|(kind, phi)| Some(pb::Switching {
            kind,
            phi
        })),
    ]
    .boxed()
}

pub(crate) fn exponents() -> BoxedStrategy<(i64, i64)> {
    prop_oneof![
        12 => select(vec![(19, 17), (11, 9), (5, 3), (7, 5), (9, 7), (13, 11), (15, 13)]),
        1 => (any::<i64>(), any::<i64>()),
        1 => select(vec![
            (17, 19),
            (9, 9),
            (10, 9),
            (19, 18),
            (0, 1),
            (1, 0),
            (-3, -5),
            (3, 1),
            (i64::MAX, i64::MAX - 2),
            (i64::MIN, i64::MIN + 1),
        ]),
        // Odd q > i64::MAX / 2: 2q overflows.
        1 => (i64::MAX / 4..i64::MAX / 2 - 2).prop_map(|q| (2 * q + 3, 2 * q + 1)),
    ]
    .boxed()
}

pub(crate) fn law_gains() -> BoxedStrategy<Option<pb::LawGains>> {
    use pb::law_gains::Gains;
    let linear = (joints(0.01, 1.0), joints(10.0, 1e4), joints(1.0, 300.0))
        .prop_map(|(mbar_kg, kp, kd)| pb::LinearGains { mbar_kg, kp, kd });
    let gains = prop_oneof![
        linear.clone().prop_map(Gains::Linear),
        linear.prop_map(Gains::TdeLinear),
        (
            joints(0.01, 1.0),
            joints(10.0, 1e4),
            joints(1.0, 300.0),
            joints(0.01, 0.9)
        )
            .prop_map(
                |(mbar_kg, kp, kd, alpha)| Gains::SynTdeLinear(pb::SynLinearGains {
                    mbar_kg,
                    kp,
                    kd,
                    alpha
                })
            ),
        (
            joints(0.01, 1.0),
            joints(0.01, 10.0),
            joints(1.0, 50.0),
            joints(0.1, 20.0),
            joints(0.01, 0.9),
            switching()
        )
            .prop_map(|(mbar_kg, k1, ke, ksw, alpha, switching)| Gains::SynTdeSmc(
                pb::SmcGains {
                    mbar_kg,
                    k1,
                    ke,
                    ksw,
                    alpha,
                    switching
                }
            )),
        (
            joints(0.01, 1.0),
            exponents(),
            exponents(),
            (joints(1.0, 50.0), joints(0.5, 10.0), joints(0.01, 1.0)),
            joints(1.0, 30.0),
            joints(0.01, 0.9),
            switching()
        )
            .prop_map(
                |(mbar_kg, (p1, q1), (p2, q2), (k1, k2, k), ksw, alpha, switching)| {
                    Gains::SynTdeNftsmc(pb::NftsmcGains {
                        mbar_kg,
                        p1,
                        q1,
                        p2,
                        q2,
                        k1,
                        k2,
                        k,
                        ksw,
                        alpha,
                        switching,
                    })
                }
            ),
    ];
    oneof_message(gains, 24, |gains| pb::LawGains { gains })
}

pub(crate) fn period() -> BoxedStrategy<f64> {
    prop_oneof![
        6 => Just(9.999e-4),
        4 => 2e-4..5e-3,
        1 => weird(),
        1 => select(vec![0.5, 1e-12, 1e300]),
    ]
    .boxed()
}

pub(crate) fn controller_spec() -> BoxedStrategy<pb::ControllerSpec> {
    (
        law_gains(),
        period(),
        enum_value(0..=2),
        enum_value(0..=2),
        prop_oneof![4 => Just(Vec::new()), 2 => joints(-5.0, 5.0)],
    )
        .prop_map(
            |(gains, period_s, sync, velocity, preload_n)| pb::ControllerSpec {
                gains,
                period_s,
                sync,
                velocity,
                preload_n,
            },
        )
        .boxed()
}

pub(crate) fn text_id() -> BoxedStrategy<String> {
    prop_oneof![
        3 => "\\PC{0,24}",
        1 => Just(String::new()),
        1 => Just("x".repeat(100_000)),
        1 => select(vec![
            "sím0".to_owned(),
            "sim0 ".to_owned(),
            "SIM0".to_owned(),
            "sim0\0".to_owned(),
            "ctl-1".to_owned(),
            "run-1".to_owned(),
            "ctl-18446744073709551615".to_owned(),
            "run--1".to_owned(),
            "../../etc/passwd".to_owned(),
        ]),
    ]
    .boxed()
}

pub(crate) fn rig_id() -> BoxedStrategy<String> {
    prop_oneof![
        8 => Just("sim0".to_owned()),
        4 => Just("sim1".to_owned()),
        2 => text_id(),
    ]
    .boxed()
}

/// An id: mostly one the daemon has (resolved against the bookkeeping), or any text.
#[derive(Clone, Debug)]
pub(crate) enum Id {
    Known(usize),
    Text(String),
}

pub(crate) fn id() -> BoxedStrategy<Id> {
    prop_oneof![6 => any::<usize>().prop_map(Id::Known), 1 => text_id().prop_map(Id::Text)].boxed()
}

pub(crate) fn create_request() -> BoxedStrategy<pb::CreateControllerRequest> {
    use pb::create_controller_request::Source;
    (
        rig_id(),
        prop_oneof![
            1 => Just(None),
            4 => enum_value(1..=5).prop_map(|l| Some(Source::Preset(l))),
            10 => controller_spec().prop_map(|s| Some(Source::Spec(s))),
        ],
        switching(),
    )
        .prop_map(
            |(rig_id, source, preset_switching)| pb::CreateControllerRequest {
                rig_id,
                source,
                preset_switching,
            },
        )
        .boxed()
}
