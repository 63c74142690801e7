//! Parameter validation: bad parameters give typed errors, never a panic.

use proptest::prelude::*;
use zfd_pmsm::{CurrentController, FocConfig, MotorParams, Pmsm, PmsmError, Rk4};

#[test]
fn presets_are_valid_and_as_documented() {
    let a = Pmsm::new(MotorParams::preset_a()).unwrap();
    let b = Pmsm::new(MotorParams::preset_b()).unwrap();
    assert!(a.params().is_salient() && a.params().ld < a.params().lq);
    assert!(!b.params().is_salient());
    assert_eq!(a.params().viscous_loss, 1e-5);
    assert_eq!(
        MotorParams::preset_a()
            .with_rotor_inertia(1.4e-5)
            .rotor_inertia,
        1.4e-5
    );
}

#[test]
fn each_bad_parameter_is_named() {
    let ok = MotorParams::preset_a();
    let cases: [(MotorParams, PmsmError); 11] = [
        (
            MotorParams { ld: 0.0, ..ok },
            PmsmError::NotPositive {
                name: "ld",
                value: 0.0,
            },
        ),
        (
            MotorParams { lq: -1e-4, ..ok },
            PmsmError::NotPositive {
                name: "lq",
                value: -1e-4,
            },
        ),
        (
            MotorParams { rs: 0.0, ..ok },
            PmsmError::NotPositive {
                name: "rs",
                value: 0.0,
            },
        ),
        (
            MotorParams {
                flux_linkage: -0.01,
                ..ok
            },
            PmsmError::NotPositive {
                name: "flux_linkage",
                value: -0.01,
            },
        ),
        (
            MotorParams {
                rotor_inertia: 0.0,
                ..ok
            },
            PmsmError::NotPositive {
                name: "rotor_inertia",
                value: 0.0,
            },
        ),
        (
            MotorParams {
                viscous_loss: -1e-6,
                ..ok
            },
            PmsmError::Negative {
                name: "viscous_loss",
                value: -1e-6,
            },
        ),
        (
            MotorParams {
                pole_pairs: 0,
                ..ok
            },
            PmsmError::InvalidPolePairs { value: 0 },
        ),
        (
            MotorParams {
                rated_current: 30.0,
                ..ok
            },
            PmsmError::RatedAboveMax {
                rated: 30.0,
                max: 20.0,
            },
        ),
        (
            MotorParams {
                dc_bus_voltage: 0.0,
                ..ok
            },
            PmsmError::NotPositive {
                name: "dc_bus_voltage",
                value: 0.0,
            },
        ),
        (
            MotorParams {
                max_current: f64::INFINITY,
                ..ok
            },
            PmsmError::NonFinite {
                name: "max_current",
                value: f64::INFINITY,
            },
        ),
        (
            MotorParams {
                rated_current: -1.0,
                ..ok
            },
            PmsmError::NotPositive {
                name: "rated_current",
                value: -1.0,
            },
        ),
    ];
    for (p, e) in cases {
        assert_eq!(Pmsm::new(p), Err(e));
        assert_eq!(p.validate(), Err(e));
        // Display carries the numbers.
        assert!(!format!("{e}").is_empty());
    }
    // NaN cannot be compared with ==; match instead.
    let e = Pmsm::new(MotorParams { ld: f64::NAN, ..ok }).unwrap_err();
    assert!(matches!(e, PmsmError::NonFinite { name: "ld", value } if value.is_nan()));
}

#[test]
fn bad_step_and_controller_configs() {
    assert_eq!(Rk4::new(1e-4, 0), Err(PmsmError::ZeroSubsteps { value: 0 }));
    assert!(matches!(
        Rk4::new(0.0, 1),
        Err(PmsmError::NotPositive { name: "period", .. })
    ));
    assert!(matches!(
        Rk4::new(f64::NAN, 1),
        Err(PmsmError::NonFinite { name: "period", .. })
    ));
    let p = MotorParams::preset_a();
    let limit = 2.0 * std::f64::consts::PI * 10_000.0 / 6.0;
    assert!(FocConfig::from_bandwidth(&p, 10_000.0, limit).is_ok());
    assert!(matches!(
        FocConfig::from_bandwidth(&p, 10_000.0, limit * 1.01),
        Err(PmsmError::BandwidthTooHigh { .. })
    ));
    assert!(matches!(
        FocConfig::from_bandwidth(&p, 0.0, 100.0),
        Err(PmsmError::NotPositive {
            name: "sample_rate",
            ..
        })
    ));
    let m = Pmsm::new(p).unwrap();
    let mut cfg = FocConfig::default_for(&p).unwrap();
    cfg.ki_q = f64::NAN;
    assert!(matches!(
        CurrentController::new(&m, cfg),
        Err(PmsmError::NonFinite { name: "ki_q", .. })
    ));
    let mut c = CurrentController::new(&m, FocConfig::default_for(&p).unwrap()).unwrap();
    assert!(c.set_dc_bus_voltage(-5.0).is_err());
    assert!((c.voltage_limit() - 48.0 / 3f64.sqrt()).abs() < 1e-12);
}

proptest! {
    /// Whatever numbers are put in, construction returns Ok or a typed error
    /// and never panics; and Ok implies every documented constraint holds.
    #[test]
    fn construction_never_panics(
        np in 0u32..4,
        v in prop::array::uniform9(prop_oneof![
            Just(f64::NAN), Just(f64::INFINITY), Just(-1.0), Just(0.0), 1e-6f64..10.0
        ]),
    ) {
        let p = MotorParams {
            pole_pairs: np, rs: v[0], ld: v[1], lq: v[2], flux_linkage: v[3],
            rotor_inertia: v[4], viscous_loss: v[5], rated_current: v[6],
            max_current: v[7], dc_bus_voltage: v[8],
        };
        if Pmsm::new(p).is_ok() {
            prop_assert!(np >= 1);
            prop_assert!(v.iter().all(|x| x.is_finite()));
            prop_assert!(v[5] >= 0.0);
            prop_assert!([v[0], v[1], v[2], v[3], v[4], v[6], v[7], v[8]].iter().all(|&x| x > 0.0));
            prop_assert!(v[6] <= v[7]);
        }
    }
}

/// With the default `std` feature the plain data types serialise.
#[test]
fn params_round_trip_through_json() {
    let p = MotorParams::preset_a();
    let s = serde_json::to_string(&p).unwrap();
    let q: MotorParams = serde_json::from_str(&s).unwrap();
    assert_eq!(p, q);
    // ... and errors chain as std errors.
    let e: Box<dyn std::error::Error> =
        Box::new(Pmsm::new(MotorParams { rs: -1.0, ..p }).unwrap_err());
    assert!(e.to_string().contains("rs"));
}
