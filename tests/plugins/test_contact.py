"""Body-wall contact (contact-spring-dashpot): the compiled force equals its numpy reference; a box dropped
on the floor comes to rest on it with a small overlap and carries its weight, and without the contact it
falls through the floor (the health check 'outside' stops it)."""

import numpy as np
import pytest

from sphkit.particles import BODY, WALL
from sphkit.scene import Scene

WATER = {"name": "tait", "rho0": 1000.0, "gamma": 7.0, "sound_speed": 20.0}
DX = 0.05
#: a 1 kg/m box landing at 3.8 m/s on 20 particle pairs: largest overlap v sqrt(M / (N k)) = 0.2 dx, the
#: contact lasting pi sqrt(M / (N k)) = 25 steps, damped at half the critical ratio (the module's docstring)
K = 7200.0
C = 2 * 0.5 * np.sqrt(K * 1.0 / 20)


def _scene(terms, z0=1.0, end=0.8):
    return Scene.model_validate(dict(
        dx=DX, end_time=end, domain={"min": [0, 0], "max": [8, 2]}, walls={"sides": ["left", "bottom"]},
        phases={"water": {"eos": WATER}}, blocks=[{"phase": "water", "min": [0, 0], "max": [0.3, 0.3]}],
        scheme={"terms": list(terms)},
        bodies=[{"name": "rigid-2d", "shape": "rectangle", "center": [6.5, z0], "width": 1.0, "height": 0.5,
                 "mass": 1.0, "inertia": 0.104}])).build()


def test_compiled_contact_equals_numpy_reference(registry):
    term = {"name": "contact-spring-dashpot", "stiffness": K, "damping": C}
    s = _scene([term], z0=0.25)  # resting on the floor: the particles' surfaces touch, no force yet
    b = s.bodies[0]
    b._state["X"][0, 1] -= 0.3 * DX  # pushed 0.3 dx into the floor, tilted and moving down
    b._state["th"][0, 0] = 0.02
    b._state["V"][0] = (0.2, -0.5)
    s.evaluate()
    p = s.particles
    mb, mw = p.kind == BODY, p.kind == WALL
    ref = registry.create("term", term).force_np(p.pos[mb], p.vel[mb], p.pos[mw], p.vel[mw], DX)
    assert np.abs(ref).max() > 10.0  # some pairs overlap
    np.testing.assert_allclose(p.acc[mb], ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_a_dropped_box_comes_to_rest_on_the_floor():
    term = {"name": "contact-spring-dashpot", "stiffness": K, "damping": C}
    s = _scene([term])
    b, p = s.bodies[0], s.particles
    lowest = []
    while s.time < 0.8:
        s.step()
        lowest.append(p.pos[p.kind == BODY, 1].min())  # the arrays are re-sorted by cell now and then
    r = b.record()
    # the bottom row's centres stand dx/2 above the floor when the surfaces touch
    assert min(lowest) > 0.5 * DX - 0.3 * DX  # the largest overlap (0.2 dx planned)
    assert abs(r["vz"]) < 0.05 and abs(r["theta"]) < 1e-3
    assert r["Fz"] == pytest.approx(1.0 * 9.81, rel=0.05)  # the floor carries the weight
    assert r["z"] == pytest.approx(0.25, abs=0.1 * DX)


def test_without_contact_the_box_falls_through_the_floor():
    from sphkit.solver import SimulationError

    s = _scene([], end=0.6)
    with pytest.raises(SimulationError, match=r"'outside'.*kind 2"):  # a body particle left through the floor
        while s.time < 0.6:
            s.step()


def test_contact_distance_beyond_the_search_is_refused(registry):
    from types import SimpleNamespace

    term = registry.create("term", {"name": "contact-spring-dashpot", "stiffness": K, "distance": 2.0})
    with pytest.raises(ValueError, match="contact-spring-dashpot.distance"):
        term.make(SimpleNamespace(dx=DX, radius=1.5 * DX))
    with pytest.raises(ValueError, match="stiffness"):
        registry.create("term", {"name": "contact-spring-dashpot"})
