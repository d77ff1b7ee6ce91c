"""The stiffness a run records, and the warning when RK4's fixed step is
outside its stability region somewhere along the run (docs/model.md)."""

import pytest

import gastric_mill as gm


def test_a_fixed_step_outside_rk4s_region_warns_and_is_recorded():
    with pytest.warns(gm.StabilityWarning, match="gm3c"):
        run = gm.Model().run("proctolin", integrator="rk4", lag_check=False)
    s = run.record["stiffness"]
    assert s["muscle"] == "gm3c" and s["rk4_amplification"] > 1.0
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run = gm.Model().run("proctolin", integrator="rk4", dt=2.5e-4, lag_check=False)
        assert run.record["stiffness"]["rk4_amplification"] < 1.0
        # The shipped default, the Rosenbrock solver, has no step limit.
        gm.Model().run("proctolin", lag_check=False)
