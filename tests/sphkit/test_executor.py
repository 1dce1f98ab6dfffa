"""The executors: the symmetric pair loop (half stencil, both directions, banded threads) gives
the gather loop's sums (that a run does not depend on the number of threads: tests/sphkit/test_jit_cache.py)."""

import numpy as np
import pytest

from sphkit.particles import FLUID
from sphkit.scene import load_scene


def _perturbed(name, over, seed):
    """A scene's solver with a non-trivial velocity field and jittered positions, ready for a pair pass."""
    s = load_scene(name, {"output.dir": "unused", **over}).build()
    rng = np.random.default_rng(seed)
    p = s.particles
    fl = p.kind == FLUID
    p.vel[fl] += 0.1 * rng.standard_normal((fl.sum(), 2))
    p.pos[fl] += 0.05 * s.dx * rng.standard_normal((fl.sum(), 2))
    d, g = s.prepare()
    return s, p, fl, d, g


# (the kernel is one scalar function inside the pair term: a kernel swap changes no part of either loop)
@pytest.mark.parametrize("name,over", [
    ("dam-break", {"dx": 0.05}),                      # two phases, walls (free-slip viscosity)
    ("sinking-box", {"dx": 0.1}),                     # two phases, walls and a body (no-slip)
    ("dam-break", {"dx": 0.05, "scheme.terms": [{"name": "delta-antuono"}]}),  # pre-passes and a masked term
])
def test_symmetric_fluid_pass_equals_gather(name, over):
    s, p, fl, d, g = _perturbed(name, over, 0)
    s.pipeline["rates"].gather(d, g)
    acc, drho = p.acc[fl].copy(), p.drho[fl].copy()
    p.acc[fl] = np.nan
    p.drho[fl] = np.nan
    s.pipeline["rates"](d, g)
    np.testing.assert_allclose(p.acc[fl], acc, rtol=0, atol=1e-11 * np.abs(acc).max())
    np.testing.assert_allclose(p.drho[fl], drho, rtol=0, atol=1e-11 * np.abs(drho).max())


def test_tabulated_kernel_gradient_changes_the_fluid_pass_within_its_table_error():
    """``scheme.kernel.table_points`` swaps the compiled gradient factor; the rates move by the table's error
    (~1e-6 of the factor for the Gaussian), far below the rates themselves."""
    rates = []
    for over in ({}, {"scheme.kernel.table_points": 4096}):
        s, p, fl, d, g = _perturbed("dam-break", {"dx": 0.05, **over}, 1)
        s.pipeline["rates"](d, g)
        rates.append((p.acc[fl].copy(), p.drho[fl].copy()))
    (a0, r0), (a1, r1) = rates
    assert not np.array_equal(a0, a1)  # a different compiled factor
    np.testing.assert_allclose(a1, a0, rtol=0, atol=2e-6 * np.abs(a0).max())
    print("table: max rate change", np.abs(a1 - a0).max() / np.abs(a0).max(), np.abs(r1 - r0).max() / np.abs(r0).max())
    np.testing.assert_allclose(r1, r0, rtol=0, atol=2e-6 * np.abs(r0).max())


def test_each_loop_form_gives_the_same_evaluation():
    """``scheme.loop``: the buffered and the branching pair loops (the symmetric rates pass, the gathering walls
    pass) give every field of an evaluation to rounding (the same terms summed in the same order)."""
    s, p, fl, d, g = _perturbed("dam-break", {"dx": 0.05}, 2)
    out = {}
    for form in ("buffer", "branch"):
        s.pipeline.set_loop(form)
        p.acc[fl] = np.nan
        p.drho[fl] = np.nan
        p.p[:] = np.nan
        s.evaluate()
        assert set(s.pipeline.loop_forms().values()) == {form}
        out[form] = {"acc": p.acc[fl].copy(), "drho": p.drho[fl].copy(), "p": p.p.copy(), "rho": p.rho.copy()}
    for k, a in out["buffer"].items():
        b = out["branch"][k]
        assert np.isfinite(a).all()
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12 * np.abs(a).max(), err_msg=k)


def test_auto_loop_times_both_forms_on_the_run_and_keeps_the_faster():
    """The choice alternates the forms over real calls (each call runs one form once), leaves out the first call
    of a form (its compile), keeps the faster, and times them again after ``every`` seconds more."""
    import time

    from sphkit.passes import LoopChoice

    cost = {"buffer": 0.004, "branch": 0.001}
    calls = []

    def runner(form):
        def run(d, g):
            calls.append(form)
            time.sleep(cost[form] + (0.02 if calls.count(form) == 1 else 0.0))  # the first call compiles
        return run

    c = LoopChoice({f: runner(f) for f in cost}, "auto", first=0.01, every=0.05, rounds=2)
    assert c.form == "buffer"
    for _ in range(60):
        c(None, None)
    assert len(calls) == 60  # one form per call
    assert c.history and c.history[0][1] == "branch" and c.form == "branch"
    assert calls.count("branch") > calls.count("buffer")
    kept, best = c.history[0][1], c.history[0][2]
    assert best["branch"] < best["buffer"] < 0.02  # the compile call was not counted
    cost.update(buffer=0.001, branch=0.004)  # the flow changed: the other form is faster now
    for _ in range(80):
        c(None, None)
    assert c.form == "buffer" and len(c.history) >= 2
    with pytest.raises(ValueError, match="scheme.loop"):
        LoopChoice({}, "fastest")


@pytest.mark.parametrize("name,over", [("dam-break", {"dx": 0.05})])  # 3D: the 3D numpy references hold it
def test_the_walls_pass_skips_dry_rows_and_gives_the_same_walls(name, over):
    """The walls pass reads fluid only: binned with the kinds it skips the grid rows that hold no fluid, and gives
    the wall pressures and densities of the scan over every row, bitwise (the same terms in the same order)."""
    s = load_scene(name, {"output.dir": "unused", **over}).build()
    p = s.particles
    walls = s.pipeline["walls"]
    out = []
    for kind in (None, p.kind):
        s.grid.bin(p.pos, kind)
        g = s.grid.data()
        p.p[p.kind != FLUID] = np.nan
        walls(p.data(), g)
        out.append((p.p.copy(), p.rho.copy()))
    assert np.isfinite(out[0][0]).all()
    np.testing.assert_array_equal(out[1][0], out[0][0])
    np.testing.assert_array_equal(out[1][1], out[0][1])
