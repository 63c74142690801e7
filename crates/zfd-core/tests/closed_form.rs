//! The closed-form models of eq (4) against the general algorithms.
//!
//! Tolerance everywhere: |closed - general| <= 1e-12 x max(1, |general|) per
//! entry. Both sides are exact formulas for the same rigid-body model
//! evaluated in f64 in a different operation order; the values are O(1-10)
//! and each side rounds at ~1e-16 per operation over a few hundred
//! operations, so 1e-12 leaves two to three orders of margin while still
//! catching any wrong term (a missing term is at least ~1e-6 here).

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use zfd_core::{
    coriolis_matrix, gravity_torque, mass_matrix, rnea, ClosedForm3, Compensator, DriveTrain,
    Gains, Inertial, JointFriction, MdhExtras, MdhJoint, Mode, ModelError, PaperPlanarModel, Robot,
    SignModel, Stribeck, Workspace,
};

const TOL: f64 = 1e-12;

/// Small deterministic generator (xorshift64*), so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn vec3(&mut self, scale: f64) -> [f64; 3] {
        [
            self.uniform(-scale, scale),
            self.uniform(-scale, scale),
            self.uniform(-scale, scale),
        ]
    }
}

fn scaled_err(ours: &[f64], reference: &[f64]) -> f64 {
    assert_eq!(ours.len(), reference.len());
    ours.iter()
        .zip(reference)
        .map(|(o, r)| (o - r).abs() / r.abs().max(1.0))
        .fold(0.0, f64::max)
}

fn m3(m: &DMatrix<f64>) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| m[(i, j)])
}

/// Compares the closed form with RNEA, CRBA, gravity and the Christoffel
/// Coriolis matrix of its reduced robot on `states` random states; returns
/// the worst scaled error of each quantity `[tau, H, G, C qd]`.
fn check_against_general(cf: &ClosedForm3, states: usize, seed: u64) -> [f64; 4] {
    let robot = cf.reduced_robot();
    assert_eq!(robot.dof(), 3);
    let mut ws = Workspace::new(robot);
    let mut rng = Rng(seed);
    let mut worst = [0.0f64; 4];
    for _ in 0..states {
        let q = rng.vec3(std::f64::consts::PI);
        let qd = rng.vec3(3.0);
        let qdd = rng.vec3(10.0);
        let tau_ref: DVector<f64> = rnea(robot, &mut ws, &q, &qd, &qdd).unwrap().clone();
        let h_ref = m3(mass_matrix(robot, &mut ws, &q).unwrap());
        let g_ref: DVector<f64> = gravity_torque(robot, &mut ws, &q).unwrap().clone();
        let cor = m3(coriolis_matrix(robot, &mut ws, &q, &qd).unwrap());
        let v_ref = cor * Vector3::from(qd);

        let e = cf.hcfg(&q);
        let tau = cf.tau(&q, &qd, &qdd);
        let errs = [
            scaled_err(tau.as_slice(), tau_ref.as_slice())
                .max(scaled_err(e.tau(&qd, &qdd).as_slice(), tau_ref.as_slice())),
            scaled_err(e.h.as_slice(), h_ref.as_slice()),
            scaled_err(e.g.as_slice(), g_ref.as_slice()),
            scaled_err(e.velocity_torque(&qd).as_slice(), v_ref.as_slice()),
        ];
        for (w, x) in worst.iter_mut().zip(errs) {
            *w = w.max(x);
        }
        // H is symmetric by construction (one generated entry per pair).
        assert_eq!(e.h, e.h.transpose());
    }
    for (name, w) in ["tau", "H", "G", "C qd^2 + F qdqd"].iter().zip(worst) {
        assert!(w <= TOL, "{name}: worst scaled error {w:e} > {TOL:e}");
    }
    worst
}

/// Joints 1-3 of the paper arm with joints 4-6 locked at zero (the issue's
/// default): links 4-6 become part of link 3. 500 random states cover the
/// whole circle for each angle and velocities/accelerations of both signs.
#[test]
fn paper_arm_matches_rnea_crba_gravity_coriolis() {
    let cf = ClosedForm3::new(&Robot::paper_arm(), &[0.0; 3], None).unwrap();
    assert!(
        cf.is_specialised(),
        "the paper arm's pattern selects the specialised code"
    );
    let w = check_against_general(&cf, 500, 0x1234_5678);
    println!("paper arm, joints 4-6 at 0: worst scaled errors [tau, H, G, Cqd] = {w:?}");
}

/// Link inertials for the 3-joint test arms: asymmetric full tensors,
/// centres of mass off every axis.
fn generic_links() -> [Inertial; 3] {
    [
        Inertial::new(
            2.1,
            [0.01, -0.02, 0.03],
            [0.011, 0.013, 0.009, 0.001, -0.0005, 0.0007],
        ),
        Inertial::new(
            3.3,
            [-0.1, 0.04, 0.06],
            [0.021, 0.035, 0.028, -0.002, 0.001, 0.0015],
        ),
        Inertial::new(
            1.7,
            [0.08, -0.03, -0.02],
            [0.006, 0.009, 0.007, 0.0008, 0.0004, -0.0006],
        ),
    ]
}

/// Three joints with generic twists, offsets and lengths, gravity off every axis.
fn generic_arm() -> Robot {
    let table = [
        mdh("j1", 0.3, 0.05, 0.2, 0.1),
        mdh("j2", -1.1, 0.12, -0.07, -0.4),
        mdh("j3", 0.7, 0.31, 0.09, 0.25),
    ];
    Robot::from_mdh(
        "generic",
        &table,
        &generic_links(),
        [1.3, -2.2, -9.4],
        MdhExtras::default(),
    )
    .unwrap()
}

fn mdh(name: &str, alpha: f64, a: f64, d: f64, off: f64) -> MdhJoint {
    MdhJoint {
        name: name.into(),
        alpha,
        a,
        d,
        theta_offset: off,
        joint_type: None,
    }
}

/// The paper arm's twists (alpha_1 = 90 deg, alpha_2 = 0) with every a and
/// d non-zero, theta offsets and full inertia tensors: the specialised code
/// keeps a, d and the inertial parameters symbolic, and the paper arm (a_1 =
/// d_2 = d_3 = 0) would not notice a wrong term in them.
#[test]
fn specialised_pattern_with_generic_offsets_matches_rnea() {
    let table = [
        mdh("j1", 0.0, 0.05, 0.2, 0.1),
        mdh("j2", std::f64::consts::FRAC_PI_2, 0.12, -0.07, -0.4),
        mdh("j3", 0.0, 0.31, 0.09, 0.25),
    ];
    let robot = Robot::from_mdh(
        "elbow",
        &table,
        &generic_links(),
        [0.0, 0.0, -9.7],
        MdhExtras::default(),
    )
    .unwrap();
    let cf = ClosedForm3::new(&robot, &[], None).unwrap();
    assert!(cf.is_specialised());
    let w = check_against_general(&cf, 500, 11);
    println!("elbow pattern, generic a, d: worst scaled errors [tau, H, G, Cqd] = {w:?}");
}

/// Off the specialised pattern by a little (gravity tilted, or a twist not
/// exactly 90 deg), the general code is used, and it agrees with both RNEA
/// and the specialised code of the exact pattern.
#[test]
fn near_pattern_uses_the_general_code() {
    let arm = Robot::paper_arm();
    let exact = ClosedForm3::new(&arm, &[0.0; 3], None).unwrap();
    // gravity tilted by 1e-3 rad about x: G depends on q1 now
    let (s, c) = 1e-3f64.sin_cos();
    let tilted_robot = Robot::from_mdh(
        "tilted",
        arm.mdh().unwrap(),
        &arm.body_inertials(),
        [0.0, 9.81 * s, -9.81 * c],
        MdhExtras::default(),
    )
    .unwrap();
    let tilted = ClosedForm3::new(&tilted_robot, &[0.0; 3], None).unwrap();
    assert!(!tilted.is_specialised());
    check_against_general(&tilted, 300, 3);
    // joint 2's twist one ulp below 90 deg: the same arm to rounding
    let mut table = arm.mdh().unwrap().to_vec();
    table[1].alpha = f64::from_bits(std::f64::consts::FRAC_PI_2.to_bits() - 1);
    let off_robot = Robot::from_mdh(
        "off",
        &table,
        &arm.body_inertials(),
        arm.gravity(),
        MdhExtras::default(),
    )
    .unwrap();
    let off = ClosedForm3::new(&off_robot, &[0.0; 3], None).unwrap();
    assert!(!off.is_specialised());
    check_against_general(&off, 300, 4);
    let mut rng = Rng(8);
    for _ in 0..200 {
        let (q, qd, qdd) = (rng.vec3(3.2), rng.vec3(3.0), rng.vec3(10.0));
        let a = exact.tau(&q, &qd, &qdd);
        let b = off.tau(&q, &qd, &qdd);
        assert!(scaled_err(a.as_slice(), b.as_slice()) <= TOL);
        let (ea, eb) = (exact.hcfg(&q), off.hcfg(&q));
        for (x, y) in [(ea.h, eb.h), (ea.c, eb.c), (ea.f, eb.f)] {
            assert!(scaled_err(x.as_slice(), y.as_slice()) <= TOL);
        }
        assert!(scaled_err(ea.g.as_slice(), eb.g.as_slice()) <= TOL);
    }
}

/// A wrist held in a non-zero configuration moves link 3's lumped centre of
/// mass off its axes (products of inertia appear), and a payload in the
/// flange frame adds mass far from joint 3. The reference robot is built
/// independently: the payload merged into link 6 by `Inertial::combined`,
/// then joints 4-6 locked by `with_locked_joints`.
#[test]
fn locked_wrist_and_payload_match_rnea() {
    let arm = Robot::paper_arm();
    let locked = [0.4, -1.1, 0.7];
    let payload = Inertial::new(
        1.5,
        [0.02, -0.01, 0.05],
        [0.003, 0.004, 0.002, 0.0002, -0.0001, 0.0003],
    );
    let cf = ClosedForm3::new(&arm, &locked, Some(&payload)).unwrap();

    let mut links = arm.body_inertials();
    links[5] = links[5].combined(&payload);
    let full = Robot::from_mdh(
        "ref",
        arm.mdh().unwrap(),
        &links,
        arm.gravity(),
        MdhExtras::default(),
    )
    .unwrap();
    let reference = full
        .with_locked_joints(&[
            ("joint4", locked[0]),
            ("joint5", locked[1]),
            ("joint6", locked[2]),
        ])
        .unwrap();
    let mut ws = Workspace::new(&reference);
    let mut rng = Rng(99);
    let mut worst = 0.0f64;
    for _ in 0..200 {
        let (q, qd, qdd) = (rng.vec3(3.0), rng.vec3(2.0), rng.vec3(5.0));
        let t = rnea(&reference, &mut ws, &q, &qd, &qdd).unwrap();
        worst = worst.max(scaled_err(cf.tau(&q, &qd, &qdd).as_slice(), t.as_slice()));
    }
    assert!(worst <= TOL, "payload: {worst:e}");
    let w = check_against_general(&cf, 300, 7);
    println!("locked wrist + payload: vs independent reference {worst:e}, vs reduced robot {w:?}");

    // The payload changes the torques (the test would not notice a dropped payload otherwise).
    let bare = ClosedForm3::new(&arm, &locked, None).unwrap();
    let q = [0.1, 0.5, -0.4];
    assert!((bare.gravity_torque(&q) - cf.gravity_torque(&q)).amax() > 1.0);
}

/// A generic 3-joint MDH arm: every alpha, a and d non-zero, theta offsets,
/// gravity tilted off joint 1's axis (so G depends on q1), and asymmetric
/// full inertia tensors. This exercises every symbolic parameter of the
/// generated code, which the paper arm (many zeros) does not.
#[test]
fn generic_mdh_arm_matches_rnea() {
    let cf = ClosedForm3::new(&generic_arm(), &[], None).unwrap();
    assert!(!cf.is_specialised());
    let w = check_against_general(&cf, 500, 42);
    println!("generic MDH arm: worst scaled errors [tau, H, G, Cqd] = {w:?}");
}

/// The compensator's motor torque from the closed form equals
/// `zfd_core::Compensator` run on the reduced model, for each preset mode
/// and for odd gains, with asymmetric Coulomb + Stribeck friction and a
/// non-trivial drive train (the rotor term `ki Jm r qdd` is motor side).
#[test]
fn motor_torque_matches_compensator() {
    let arm = Robot::paper_arm();
    let fr = JointFriction {
        viscous: 2.5,
        coulomb_positive: 1.2,
        coulomb_negative: 1.9,
        stribeck: Some(Stribeck {
            static_positive: 1.6,
            static_negative: 2.4,
            velocity: 0.05,
        }),
        load: 0.0,
    };
    let mut friction = arm.friction().to_vec();
    friction[1] = fr;
    let mut drive = arm.drive().to_vec();
    drive[2] = DriveTrain {
        gear_ratio: 51.0,
        rotor_inertia: 7e-5,
        motor: None,
    };
    let arm = arm
        .with_friction(&friction)
        .unwrap()
        .with_drive(&drive)
        .unwrap();
    let cf = ClosedForm3::new(&arm, &[0.0, 0.3, 0.0], None).unwrap();
    let odd = Gains {
        gravity: 0.9,
        viscous: 0.7,
        coulomb: 1.3,
        inertia: 0.6,
    };
    let gains = [
        Gains::for_mode(Mode::Gravity),
        Gains::for_mode(Mode::Full),
        odd,
    ];
    let signs = [
        SignModel::Sign,
        SignModel::Tanh {
            velocity_scale: 0.02,
        },
    ];
    let mut rng = Rng(5);
    let mut worst = 0.0f64;
    for g in gains {
        for s in signs {
            let mut comp = Compensator::new(cf.reduced_robot(), Mode::Full)
                .with_gains(g)
                .unwrap()
                .with_sign_model(s)
                .unwrap();
            for _ in 0..100 {
                let (q, qd, qdd) = (rng.vec3(3.0), rng.vec3(0.2), rng.vec3(4.0));
                let reference = comp.compute(&q, &qd, &qdd).unwrap().tau_motor.clone();
                let ours = cf.motor_torque(&q, &qd, &qdd, &g, &s);
                worst = worst.max(scaled_err(ours.as_slice(), reference.as_slice()));
            }
        }
    }
    assert!(worst <= TOL, "motor torque: {worst:e}");
    println!("motor torque vs Compensator: {worst:e}");
}

/// Bad input is a typed error, never a panic.
#[test]
fn construction_errors() {
    let arm = Robot::paper_arm();
    // not an MDH model (a reduced robot has no table)
    let reduced = arm.with_locked_joints(&[("joint6", 0.0)]).unwrap();
    assert!(matches!(
        ClosedForm3::new(&reduced, &[0.0, 0.0], None),
        Err(ModelError::InvalidParameter { .. })
    ));
    // wrong number of locked values
    assert!(matches!(
        ClosedForm3::new(&arm, &[0.0; 2], None),
        Err(ModelError::DofMismatch {
            expected: 3,
            found: 2,
            ..
        })
    ));
    assert!(matches!(
        ClosedForm3::new(&arm, &[0.0, f64::NAN, 0.0], None),
        Err(ModelError::NonFiniteParameter { .. })
    ));
    // a bad payload
    let bad = Inertial::new(-1.0, [0.0; 3], [0.001, 0.001, 0.001, 0.0, 0.0, 0.0]);
    assert!(matches!(
        ClosedForm3::new(&arm, &[0.0; 3], Some(&bad)),
        Err(ModelError::NegativeMass { .. })
    ));
    // fewer than 3 joints, and a prismatic joint among the first three
    let link = Inertial::new(1.0, [0.1, 0.0, 0.0], [0.01, 0.01, 0.01, 0.0, 0.0, 0.0]);
    let j = |name: &str, kind: Option<&str>| MdhJoint {
        name: name.into(),
        alpha: 0.0,
        a: 0.2,
        d: 0.0,
        theta_offset: 0.0,
        joint_type: kind.map(str::to_string),
    };
    let two = Robot::from_mdh(
        "two",
        &[j("a", None), j("b", None)],
        &[link; 2],
        [0.0, 0.0, -9.81],
        MdhExtras::default(),
    )
    .unwrap();
    assert!(matches!(
        ClosedForm3::new(&two, &[], None),
        Err(ModelError::DofMismatch { .. })
    ));
    let pri = Robot::from_mdh(
        "pri",
        &[j("a", None), j("b", Some("prismatic")), j("c", None)],
        &[link; 3],
        [0.0, 0.0, -9.81],
        MdhExtras::default(),
    )
    .unwrap();
    assert!(matches!(
        ClosedForm3::new(&pri, &[], None),
        Err(ModelError::InvalidParameter { .. })
    ));
}

/// Plausible parameters for the paper's planar model (kg, m, kg*m^2), all
/// distinct so that a swapped symbol shows.
fn planar() -> PaperPlanarModel {
    PaperPlanarModel {
        m1: 1.9,
        m2: 3.4,
        m3: 1.6,
        m4: 1.3,
        m5: 1.1,
        m6: 0.7,
        l2: 0.131,
        l3: 0.264,
        l4: 0.118,
        l5: 0.236,
        l6: 0.047,
        jm1: 0.0031,
        jm2: 0.0212,
        jm3: 0.0027,
        jm4: 0.0061,
        jm5: 0.0019,
        jm6: 0.0009,
        g: 9.81,
    }
}

/// The corrected planar model equals RNEA, CRBA, gravity and the Coriolis
/// matrix of the same chain built with `Robot::from_mdh` (parallel z axes,
/// each element a thin disc at its place, link 3's mass behind joint 3,
/// gravity -g y in the plane).
#[test]
fn paper_planar_model_matches_rnea() {
    let p = planar();
    let robot = p.to_robot().unwrap();
    let mut ws = Workspace::new(&robot);
    let mut rng = Rng(2022);
    let mut worst = [0.0f64; 4];
    for _ in 0..500 {
        let (q, qd, qdd) = (rng.vec3(3.2), rng.vec3(3.0), rng.vec3(10.0));
        let e = p.hcfg(&q);
        let t = rnea(&robot, &mut ws, &q, &qd, &qdd).unwrap().clone();
        let h = m3(mass_matrix(&robot, &mut ws, &q).unwrap());
        let g = gravity_torque(&robot, &mut ws, &q).unwrap().clone();
        let v = m3(coriolis_matrix(&robot, &mut ws, &q, &qd).unwrap()) * Vector3::from(qd);
        let errs = [
            scaled_err(p.tau(&q, &qd, &qdd).as_slice(), t.as_slice()),
            scaled_err(e.h.as_slice(), h.as_slice()),
            scaled_err(e.g.as_slice(), g.as_slice()),
            scaled_err(e.velocity_torque(&qd).as_slice(), v.as_slice()),
        ];
        for (w, x) in worst.iter_mut().zip(errs) {
            *w = w.max(x);
        }
    }
    assert!(worst.iter().all(|w| *w <= TOL), "planar: {worst:?}");
    println!("paper planar model: worst scaled errors [tau, H, G, Cqd] = {worst:?}");
    assert!(PaperPlanarModel { m4: -1.0, ..p }.validate().is_err());
    assert!(PaperPlanarModel { l3: f64::NAN, ..p }.to_robot().is_err());
}

/// The formulas as printed in the paper (h11, h12, h13, c11, c12, c13, g1),
/// transcribed term by term, against the verified model: the printed h12,
/// h13, c11, c12, c13 agree to rounding; the printed h11 and g1 differ by
/// exactly the errata of docs/paper-errata.md and by nothing else:
///
/// * h11: `+ m4 l3^2` missing from the constant; `2 m6 l3 l6 c2` printed for `2 m6 l3 l5 c2`;
/// * g1: `+ m6 g l6 c123` printed for `- m6 g l6 c123` (link 3 points backwards).
#[test]
fn printed_formulas_differ_by_the_errata_only() {
    let p = planar();
    let PaperPlanarModel {
        m1: _,
        m2,
        m3,
        m4,
        m5,
        m6,
        l2,
        l3,
        l4,
        l5,
        l6,
        jm1,
        jm2,
        jm3,
        jm4,
        jm5,
        jm6,
        g,
    } = p;
    let mut rng = Rng(1);
    for _ in 0..200 {
        let q = rng.vec3(3.2);
        let (c1, c2, c3) = (q[0].cos(), q[1].cos(), q[2].cos());
        let (s2, s3) = (q[1].sin(), q[2].sin());
        let cos12 = (q[0] + q[1]).cos();
        let (c23, s23) = ((q[1] + q[2]).cos(), (q[1] + q[2]).sin());
        let c123 = (q[0] + q[1] + q[2]).cos();
        // as printed
        let h11 = (jm1 + jm2 + jm3 + jm4 + jm5 + jm6)
            + (m2 * l2 * l2
                + m3 * l3 * l3
                + m4 * l4 * l4
                + m5 * (l3 * l3 + l5 * l5)
                + m6 * (l3 * l3 + l5 * l5 + l6 * l6))
            + 2.0 * (m4 * l3 * l4 + m5 * l3 * l5 + m6 * l3 * l6) * c2
            - 2.0 * m6 * l5 * l6 * c3
            - 2.0 * m6 * l3 * l6 * c23;
        let h12 = (jm3 + jm4 + jm5 + jm6)
            + m4 * l4 * l4
            + m5 * l5 * l5
            + m6 * (l5 * l5 + l6 * l6)
            + (m4 * l3 * l4 + m5 * l3 * l5 + m6 * l3 * l5) * c2
            - 2.0 * m6 * l5 * l6 * c3
            - m6 * l3 * l6 * c23;
        let h13 = (jm6 + m6 * l6 * l6) - m6 * l5 * l6 * c3 - m6 * l3 * l6 * c23;
        let c11 = 0.0;
        let c12 = -(m4 * l3 * l4 + m5 * l3 * l5 + m6 * l3 * l5) * s2 + m6 * l3 * l6 * s23;
        let c13 = m6 * l5 * l6 * s3 + m6 * l3 * l6 * s23;
        let g1 = (m2 * l2 + m3 * l3 + (m4 + m5 + m6) * l3) * g * c1
            + (m4 * l4 + m5 * l5 + m6 * l5) * g * cos12
            + m6 * g * l6 * c123;

        let e = p.hcfg(&q);
        let close = |a: f64, b: f64| (a - b).abs() <= TOL * b.abs().max(1.0);
        // agree as printed
        assert!(close(h12, e.h[(0, 1)]), "h12");
        assert!(close(h13, e.h[(0, 2)]), "h13");
        assert!(close(c11, e.c[(0, 0)]), "c11");
        assert!(close(c12, e.c[(0, 1)]), "c12");
        assert!(close(c13, e.c[(0, 2)]), "c13");
        // differ by exactly the errata
        let h11_fixed = h11 + m4 * l3 * l3 - 2.0 * m6 * l3 * l6 * c2 + 2.0 * m6 * l3 * l5 * c2;
        assert!(close(h11_fixed, e.h[(0, 0)]), "h11 errata");
        assert!(!close(h11, e.h[(0, 0)]), "printed h11 should be wrong");
        let g1_fixed = g1 - 2.0 * m6 * g * l6 * c123;
        assert!(close(g1_fixed, e.g[0]), "g1 errata");
    }
    // The erroneous terms are large enough to matter: the printed h11 is off
    // by m4 l3^2 = 0.09 kg*m^2 at c2 = 0, ~5 % of h11 here.
    assert!(m4 * l3 * l3 > 0.05 * p.hcfg(&[0.0, std::f64::consts::FRAC_PI_2, 0.0]).h[(0, 0)]);
}

/// The documented behaviour for non-finite input (no panic, no error: a
/// non-finite torque, unless the torque does not depend on that input), on
/// both generated variants and on every path of the
/// sines and cosines (small angles, reduced angles, the libm fallback).
#[test]
fn non_finite_input_gives_non_finite_torque() {
    let elbow = ClosedForm3::new(&Robot::paper_arm(), &[0.0; 3], None).unwrap();
    let general = ClosedForm3::new(&generic_arm(), &[], None).unwrap();
    assert!(elbow.is_specialised() && !general.is_specialised());
    for cf in [&elbow, &general] {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for base in [[0.1, -0.2, 0.3], [0.3, -2.0, 1.7], [1e7, 2e7, -3e7]] {
                let ok = cf.tau(&base, &[0.4, -0.2, 0.9], &[1.5, 0.3, -2.0]);
                assert!(ok.iter().all(|t| t.is_finite()), "{base:?}: {ok:?}");
                for i in 0..3 {
                    let mut x = base;
                    x[i] = bad;
                    let t = cf.tau(&x, &[0.4, -0.2, 0.9], &[1.5, 0.3, -2.0]);
                    let h = cf.hcfg(&x).tau(&[0.4, -0.2, 0.9], &[1.5, 0.3, -2.0]);
                    // with gravity along joint 1's axis nothing depends on q1
                    let depends = i > 0 || !cf.is_specialised();
                    for (what, v) in [("tau", t), ("hcfg", h)] {
                        let finite = v.iter().all(|t| t.is_finite());
                        assert_eq!(finite, !depends, "{what} q = {x:?}: {v:?}");
                    }
                    let mut v = [0.4, -0.2, 0.9];
                    v[i] = bad;
                    let t = cf.tau(&base, &v, &[1.5, 0.3, -2.0]);
                    assert!(!t.iter().all(|t| t.is_finite()), "qd = {v:?}: {t:?}");
                    let t = cf.tau(&base, &[0.4, -0.2, 0.9], &v);
                    assert!(!t.iter().all(|t| t.is_finite()), "qdd = {v:?}: {t:?}");
                }
            }
        }
    }
}
