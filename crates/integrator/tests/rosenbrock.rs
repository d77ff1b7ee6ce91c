//! Tests of the Rosenbrock-W methods: order with exact and with wrong Jacobians
//! (the W-method property), stiff stability, error control, the LU.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod problems;

use integrator::{
    IntegratorError, Linearization, Linearize, Method, OdeSystem, OutputGrid, Rk4, Rosenbrock,
    RosenbrockScheme, State, Structure, WFactor, forward_difference,
};
use nalgebra::SMatrix;
use problems::{Decay, Forced, Oscillator, Problem, max_error};
use proptest::prelude::*;
use std::ops::ControlFlow;

const SCHEMES: [(RosenbrockScheme, f64); 2] = [
    (RosenbrockScheme::Ros2, 2.0),
    (RosenbrockScheme::Ros34pw2, 3.0),
];

fn observed_order<const N: usize, P: Problem<N>>(p: &P, scheme: RosenbrockScheme, h: f64) -> f64 {
    let grid = OutputGrid::new(0.0, 2.0, 0.5).unwrap();
    let e1 = max_error(p, &Rosenbrock::fixed(scheme, 2.0 * h).unwrap(), &grid);
    let e2 = max_error(p, &Rosenbrock::fixed(scheme, h).unwrap(), &grid);
    (e1 / e2).log2()
}

/// A problem whose linearisation is deliberately wrong: `scale` times the
/// true Jacobian (a W-method keeps its order anyway).
struct WrongJacobian<P> {
    inner: P,
    scale: f64,
}

impl<const N: usize, P: Problem<N>> OdeSystem<N> for WrongJacobian<P> {
    fn rhs_into(&self, t: f64, y: &State<N>, dy: &mut State<N>) {
        *dy = self.inner.rhs(t, y);
    }
}

impl<const N: usize, P: Problem<N>> Linearize<N> for WrongJacobian<P> {
    fn linearize(
        &self,
        t: f64,
        y: &State<N>,
        f: &State<N>,
        jac: &mut SMatrix<f64, N, N>,
    ) -> Linearization {
        let lin = self.inner.linearize(t, y, f, jac);
        *jac *= self.scale;
        lin
    }
}

impl<const N: usize, P: Problem<N>> Problem<N> for WrongJacobian<P> {
    fn exact(&self, t: f64) -> State<N> {
        self.inner.exact(t)
    }
}

#[test]
fn each_scheme_has_its_order_on_every_problem() {
    for (scheme, order) in SCHEMES {
        for observed in [
            observed_order(&Decay { lambda: 3.0 }, scheme, 0.01),
            observed_order(&Oscillator { omega: 4.0 }, scheme, 0.005),
            observed_order(&Forced { tau: 0.3 }, scheme, 0.01),
        ] {
            assert!(
                (order - 0.2..order + 0.3).contains(&observed),
                "{scheme:?}: observed order {observed}, expected {order}"
            );
        }
    }
}

#[test]
fn order_survives_a_wrong_jacobian() {
    // The W-method property the mill's approximate Jacobian relies on.
    for (scheme, order) in SCHEMES {
        for scale in [0.0, 0.5, 2.0] {
            let p = WrongJacobian {
                inner: Oscillator { omega: 4.0 },
                scale,
            };
            let observed = observed_order(&p, scheme, 0.005);
            assert!(
                (order - 0.2..order + 0.3).contains(&observed),
                "{scheme:?}, J x {scale}: observed order {observed}, expected {order}"
            );
        }
    }
}

#[test]
fn stability_function_is_bounded_and_vanishes_at_infinity() {
    // One step of y' = lambda y from 1 is R(-h lambda): |R| <= 1 on the whole
    // negative real axis (A-stability there), R(-1e8) ~ 0 (L-stability).
    for (scheme, _) in SCHEMES {
        let r = |z: f64| {
            let p = Decay { lambda: z };
            let grid = OutputGrid::new(0.0, 1.0, 1.0).unwrap();
            let mut last = f64::NAN;
            Rosenbrock::fixed(scheme, 1.0)
                .unwrap()
                .integrate(&p, &grid, State::<1>::new(1.0), |_, y| {
                    last = y[0];
                    ControlFlow::Continue(())
                })
                .unwrap();
            last
        };
        for i in 0..=80 {
            let z = 10f64.powf(-3.0 + 0.1 * f64::from(i));
            assert!(r(z).abs() <= 1.0, "{scheme:?}: |R(-{z})| = {}", r(z).abs());
        }
        assert!(r(1e8).abs() < 1e-6, "{scheme:?}: R(-1e8) = {}", r(1e8));
    }
}

/// Prothero-Robinson: y' = lambda (y - sin t) + cos t, y = sin t; stiff for
/// large |lambda|.
struct ProtheroRobinson {
    lambda: f64,
}

impl OdeSystem<1> for ProtheroRobinson {
    fn rhs_into(&self, t: f64, y: &State<1>, dy: &mut State<1>) {
        *dy = State::<1>::new(self.lambda * (y[0] - t.sin()) + t.cos());
    }
}

/// By forward differences, as before `Linearize` was a trait of its own.
impl Linearize<1> for ProtheroRobinson {
    fn linearize(
        &self,
        t: f64,
        y: &State<1>,
        f: &State<1>,
        jac: &mut SMatrix<f64, 1, 1>,
    ) -> Linearization {
        forward_difference(self, t, y, f, jac)
    }
}

impl Problem<1> for ProtheroRobinson {
    fn exact(&self, t: f64) -> State<1> {
        State::<1>::new(t.sin())
    }
}

#[test]
fn stiff_problem_runs_far_beyond_the_explicit_limit() {
    let p = ProtheroRobinson { lambda: -1e5 };
    let grid = OutputGrid::new(0.0, 3.0, 0.1).unwrap();
    // |lambda| h = 5000: RK4 (stable to 2.78) blows up ...
    let r = Rk4::new(0.05)
        .unwrap()
        .integrate(&p, &grid, p.exact(0.0), |_, _| ControlFlow::Continue(()));
    assert!(matches!(r, Err(IntegratorError::NonFinite { .. })), "{r:?}");
    // ... the Rosenbrock schemes track the smooth solution. ROS2 (stage order
    // one, no df/dt term) is less accurate on this non-autonomous test than
    // ROS34PW2, which is built for it (the "P" of its name).
    for (scheme, tol) in [
        (RosenbrockScheme::Ros2, 0.05),
        (RosenbrockScheme::Ros34pw2, 1e-3),
    ] {
        let e = max_error(&p, &Rosenbrock::fixed(scheme, 0.05).unwrap(), &grid);
        assert!(e < tol, "{scheme:?}: error {e}");
    }
}

/// The mill's structure in three components: a stiff one (rate 1e5) that
/// follows a slow one quasi-statically, `y0' = -1e5 (y0 - y1)`, `y1' = -y1`,
/// and a non-stiff one driven by the stiff one, `y2' = y0 - y2`. The first
/// `stiff` components are linearised exactly; the rest are explicit.
struct Partitioned {
    stiff: usize,
}

const FAST: f64 = 1e5;

impl OdeSystem<3> for Partitioned {
    fn rhs_into(&self, _t: f64, y: &State<3>, dy: &mut State<3>) {
        *dy = State::<3>::new(-FAST * (y[0] - y[1]), -y[1], y[0] - y[2]);
    }
}

impl Linearize<3> for Partitioned {
    fn linearize(
        &self,
        _t: f64,
        _y: &State<3>,
        _f: &State<3>,
        jac: &mut SMatrix<f64, 3, 3>,
    ) -> Linearization {
        *jac = SMatrix::<f64, 3, 3>::new(-FAST, FAST, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0, -1.0);
        Linearization {
            stiff: self.stiff,
            structure: Structure::Dense,
            rhs_evals: 0,
        }
    }
}

impl Problem<3> for Partitioned {
    fn exact(&self, t: f64) -> State<3> {
        // On the slow manifold (no fast transient): y0 = r e^-t, r = F/(F-1);
        // y2' = r e^-t - y2 with y2(0) = 0 gives y2 = r t e^-t.
        let e = (-t).exp();
        let r = FAST / (FAST - 1.0);
        State::<3>::new(r * e, e, r * t * e)
    }
}

#[test]
fn components_beyond_the_stiff_block_are_explicit_and_keep_the_order() {
    // |fast| h = 1000-2000, the driven component explicit: stable, full order.
    for (scheme, order) in SCHEMES {
        let observed = observed_order(&Partitioned { stiff: 2 }, scheme, 0.01);
        assert!(
            (order - 0.2..order + 0.3).contains(&observed),
            "{scheme:?}: observed order {observed}"
        );
    }
}

#[test]
fn leaving_a_strong_coupling_into_a_stiff_component_explicit_costs_order() {
    // With only y0 implicit, its strong dependence on y1 is explicit: both
    // schemes drop an order at |fast| h >> 1. Why the mill linearises the
    // activations, on which its stiff CE rates depend (gastric-mill N_STIFF).
    for (scheme, order) in SCHEMES {
        let observed = observed_order(&Partitioned { stiff: 1 }, scheme, 0.01);
        assert!(
            (order - 1.2..order - 0.7).contains(&observed),
            "{scheme:?}: observed order {observed}"
        );
    }
}

#[test]
fn adaptive_meets_its_tolerance_with_few_steps_on_a_stiff_problem() {
    let p = ProtheroRobinson { lambda: -1e6 };
    let grid = OutputGrid::new(0.0, 5.0, 0.05).unwrap();
    let mut previous = f64::INFINITY;
    for tol in [1e-3, 1e-5, 1e-7] {
        let m = Rosenbrock::adaptive(RosenbrockScheme::Ros34pw2, tol, tol).unwrap();
        let e = max_error(&p, &m, &grid);
        assert!(e < 20.0 * tol, "tol {tol}: error {e}");
        assert!(e < previous, "error did not fall with the tolerance");
        previous = e;
        let stats = m
            .integrate(&p, &grid, p.exact(0.0), |_, _| ControlFlow::Continue(()))
            .unwrap();
        // An explicit method would need |lambda| * 5 s / 2.8 > 10^6 steps.
        assert!(stats.steps < 5_000, "tol {tol}: {stats:?}");
    }
}

#[test]
fn adaptive_ros2_meets_its_tolerance_on_autonomous_problems() {
    // Smooth, and stiff but autonomous (the mill's kind). Not on the
    // non-autonomous Prothero-Robinson problem: there ROS2's embedded Euler
    // solution shares its stage-order error and under-reports it (documented
    // on RosenbrockScheme::Ros2).
    // The tolerance bounds the local error per step; over the hundreds of
    // steps a second-order method takes here the global error is some tens
    // of tol, and it falls in proportion to tol.
    let grid = OutputGrid::new(0.0, 5.0, 0.05).unwrap();
    let errors: Vec<f64> = [1e-3, 1e-5]
        .iter()
        .map(|&tol| {
            let m = Rosenbrock::adaptive(RosenbrockScheme::Ros2, tol, tol).unwrap();
            let e = max_error(&Oscillator { omega: 2.0 }, &m, &grid).max(max_error(
                &Partitioned { stiff: 2 },
                &m,
                &grid,
            ));
            assert!(e < 50.0 * tol, "tol {tol}: error {e}");
            e
        })
        .collect();
    assert!(errors[1] < errors[0] / 30.0, "{errors:?}");
}

#[test]
fn adaptive_output_between_steps_is_third_order_accurate() {
    let p = Oscillator { omega: 1.0 };
    let grid = OutputGrid::new(0.0, 6.0, 0.001).unwrap();
    let m = Rosenbrock::adaptive(RosenbrockScheme::Ros34pw2, 1e-8, 1e-8).unwrap();
    let mut outputs = 0;
    let mut worst: f64 = 0.0;
    let stats = m
        .integrate(&p, &grid, p.exact(0.0), |t, y| {
            outputs += 1;
            worst = worst.max((y - p.exact(t)).amax());
            ControlFlow::Continue(())
        })
        .unwrap();
    assert_eq!(outputs, 6001);
    assert!(stats.steps * 5 < outputs, "{stats:?}");
    assert!(worst < 1e-6, "{worst}");
}

/// y' = lambda y with its exact Jacobian (no finite differences).
struct Growth {
    lambda: f64,
}

impl OdeSystem<1> for Growth {
    fn rhs_into(&self, _t: f64, y: &State<1>, dy: &mut State<1>) {
        *dy = y * self.lambda;
    }
}

impl Linearize<1> for Growth {
    fn linearize(
        &self,
        _t: f64,
        _y: &State<1>,
        _f: &State<1>,
        jac: &mut SMatrix<f64, 1, 1>,
    ) -> Linearization {
        jac[(0, 0)] = self.lambda;
        Linearization {
            stiff: 1,
            structure: Structure::Dense,
            rhs_evals: 0,
        }
    }
}

#[test]
fn singular_iteration_matrix_is_an_error() {
    // lambda = 1 / (gamma h): W = 1 - gamma h lambda = 0 exactly (ROS2, h = 0.5).
    let g = 1.0 + std::f64::consts::FRAC_1_SQRT_2;
    let sys = Growth {
        lambda: 1.0 / (g * 0.5),
    };
    let grid = OutputGrid::new(0.0, 1.0, 0.5).unwrap();
    let r = Rosenbrock::fixed(RosenbrockScheme::Ros2, 0.5)
        .unwrap()
        .integrate(&sys, &grid, State::<1>::new(1.0), |_, _| {
            ControlFlow::Continue(())
        });
    assert!(
        matches!(r, Err(IntegratorError::SingularMatrix { t, .. }) if t == 0.0),
        "{r:?}"
    );
}

#[test]
fn bad_settings_are_rejected() {
    assert!(Rosenbrock::fixed(RosenbrockScheme::Ros2, 0.0).is_err());
    assert!(Rosenbrock::adaptive(RosenbrockScheme::Ros34pw2, -1.0, 1e-6).is_err());
    let e = Rosenbrock::adaptive(RosenbrockScheme::Ros34pw2, 1e-6, 1e-6)
        .unwrap()
        .with_step_limits(1e-3, 1e-4);
    assert!(matches!(
        e,
        Err(IntegratorError::InvalidSetting { name: "h_max", .. })
    ));
}

fn dense(k: usize) -> Linearization {
    Linearization {
        stiff: k,
        structure: Structure::Dense,
        rhs_evals: 0,
    }
}

/// `W = I - c J` on the leading `k x k` block, identity elsewhere, solved by nalgebra.
fn reference_solve(j: &SMatrix<f64, 7, 7>, k: usize, c: f64, b: &State<7>) -> Option<State<7>> {
    let mut w = SMatrix::<f64, 7, 7>::identity();
    for r in 0..k {
        for s in 0..k {
            w[(r, s)] -= c * j[(r, s)];
        }
    }
    let well_conditioned = w.try_inverse().is_some_and(|inv| inv.norm() < 1e6);
    if well_conditioned {
        w.lu().solve(b)
    } else {
        None
    }
}

proptest! {
    #[test]
    fn dense_lu_solves_like_nalgebra(entries in proptest::collection::vec(-1.0..1.0f64, 49), b in proptest::collection::vec(-1.0..1.0f64, 7), k in 1usize..=7, c in 0.1..10.0f64) {
        let j = SMatrix::<f64, 7, 7>::from_column_slice(&entries);
        let b = State::<7>::from_column_slice(&b);
        let Some(expect) = reference_solve(&j, k, c, &b) else { return Ok(()); };
        let mut w = WFactor::<7>::new();
        *w.jacobian_mut() = j;
        prop_assert!(w.factor(&dense(k), c));
        let x = w.solve(&b);
        prop_assert!((x - expect).amax() < 1e-8 * (1.0 + expect.amax()), "{x} vs {expect}");
    }

    #[test]
    fn arrow_factorisation_solves_like_nalgebra(entries in proptest::collection::vec(-1.0..1.0f64, 49), b in proptest::collection::vec(-1.0..1.0f64, 7), dense_n in 0usize..=3, diagonal in 0usize..=3, tail in 0usize..=1, c in 0.1..10.0f64) {
        // Zero the entries the arrow structure promises are zero.
        let k = dense_n + diagonal + tail;
        let d1 = dense_n + diagonal;
        let mut j = SMatrix::<f64, 7, 7>::from_column_slice(&entries);
        for r in dense_n..k {
            for s in dense_n..k {
                if r != s && !(r < d1 && s >= d1) { j[(r, s)] = 0.0; }
            }
            if r >= d1 {
                for s in 0..k { if s != r { j[(r, s)] = 0.0; } }
            }
        }
        let b = State::<7>::from_column_slice(&b);
        let Some(expect) = reference_solve(&j, k, c, &b) else { return Ok(()); };
        let lin = Linearization { stiff: k, structure: Structure::Arrow { dense: dense_n, diagonal }, rhs_evals: 0 };
        let mut w = WFactor::<7>::new();
        *w.jacobian_mut() = j;
        prop_assume!(w.factor(&lin, c));
        let x = w.solve(&b);
        prop_assert!((x - expect).amax() < 1e-7 * (1.0 + expect.amax()), "{x} vs {expect}");
    }
}

/// A system without a Jacobian of its own is integrated by a linearly
/// implicit method through the explicit `FiniteDifference` adapter: the
/// same steps, to the bit, as the system with `forward_difference` as its
/// `Linearize`, and `N` right-hand sides per linearisation in the stats.
#[test]
fn finite_differences_are_an_explicit_adapter_with_their_cost_counted() {
    fn trajectory<S: Linearize<2>>(
        m: &Rosenbrock,
        sys: &S,
        grid: &OutputGrid,
    ) -> (Vec<State<2>>, integrator::Stats) {
        let mut out = Vec::new();
        let stats = m
            .integrate(sys, grid, State::<2>::new(1.0, 0.0), |_, y| {
                out.push(*y);
                ControlFlow::Continue(())
            })
            .unwrap();
        (out, stats)
    }
    let p = Oscillator { omega: 3.0 };
    let closure = |_t: f64, y: &State<2>| State::<2>::new(y[1], -9.0 * y[0]);
    let grid = OutputGrid::new(0.0, 2.0, 0.1).unwrap();
    let m = Rosenbrock::fixed(RosenbrockScheme::Ros34pw2, 0.01).unwrap();
    let (a, sa) = trajectory(&m, &p, &grid);
    let (b, sb) = trajectory(&m, &integrator::FiniteDifference(&closure), &grid);
    assert_eq!(a, b);
    assert_eq!(sa, sb);
    // Per step of ROS34PW2 (4 stages): f and its N = 2 differences for the
    // linearisation, then one evaluation per stage after the first.
    assert_eq!(sb.steps, 200);
    assert_eq!(sb.linearizations, sb.steps);
    assert_eq!(sb.rhs_evals, sb.steps * (1 + 2 + 3), "{sb:?}");
    // The forward differences of a linear system are its matrix.
    let mut jac = SMatrix::<f64, 2, 2>::zeros();
    let y = State::<2>::new(0.3, -0.2);
    let lin = forward_difference(&closure, 0.0, &y, &closure(0.0, &y), &mut jac);
    assert_eq!(lin.rhs_evals, 2);
    assert!((jac - SMatrix::<f64, 2, 2>::new(0.0, 1.0, -9.0, 0.0)).amax() < 1e-6);
}
