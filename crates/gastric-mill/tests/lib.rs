//! Tests of the facade: the isometric experiment and the full mill model.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod closed_loop;
mod fit;
mod isometric;
mod lanes;
mod mill;
mod stability;
mod stimulation;
mod sweep;

/// The shipped model run by the seed's method, RK4 at the model's 1 ms
/// step (the shipped default is the Rosenbrock solver, docs/model.md): for
/// the tests that hold the seed's numbers and RK4's behaviour.
fn seed_method() -> (
    gastric_mill::model::MillModel,
    gastric_mill::run_config::RunConfig,
) {
    let (model, cfg) = gastric_mill::geometry::shipped_model().unwrap();
    let mut solver = cfg.solver;
    solver.integrator = gastric_mill::model::IntegratorKind::Rk4;
    (model, cfg.with_solver(solver))
}
