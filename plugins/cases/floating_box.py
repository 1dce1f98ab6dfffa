"""A floating box in 3D against Archimedes: a cube of half water's density, free in six degrees of freedom
(``rigid-3d``), in a closed tank of water at rest.

The box starts at the equilibrium Archimedes' principle gives (draft d = M / (rho_w a^2)); the water block fills
the tank to the level that equilibrium has, less the box's submerged part, so the still level is the block's top.
An SPH body settles where the pressure its wall particles feel balances its weight; it then heaves about that
position. Metrics per run:

- ``draft_m`` and ``draft_err``: the draft the run settles to, d - (mean z_G - z_G at Archimedes' equilibrium),
  the mean over t in [end/2, end] (several heave periods), relative to d;
- ``heave_amplitude_m``: half the range of z_G over that window;
- ``Fz_over_weight_t0``: the fluid's vertical force at t = 0 over the weight (the static load of the initial state).

Target (issue 41): the draft within 1% of Archimedes'. No reference data is read: the reference is the principle.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sphkit.cases import Case, positive_float
from sphkit.output import atomic_savefig, atomic_write_text

#: the tank (x, y), the still water depth, the cube's edge [m], the densities [kg/m^3]
TANK, DEPTH, EDGE, RHO_W, RHO_B = 0.4, 0.2, 0.12, 1000.0, 500.0
TARGET = 0.01
#: the scheme of ``quickstart-3d`` with Adami's dummy walls (``adami``), and the Riemann scheme with mirrored walls
#: whose hydrostatic head acts both ways (``riemann``: Zhang et al. 2017's walls with ``wall_head = "full"``, the
#: setting for floating bodies; no artificial viscosity or filter, as the dam break's ``multi-riemann``)
VARIANTS = {"adami": {},
            "riemann": {"scheme.formulation": {"name": "riemann", "wall_head": "full"},
                        "scheme.boundary": {"name": "mirror", "layers": 3}, "scheme.viscosity": "none",
                        "scheme.filter": "none",
                        "phases.water.eos": {"name": "linear", "rho0": RHO_W,
                                             "sound_speed": float(10 * np.sqrt(9.81 * DEPTH))}}}
#: every edge of the scene (the tank, the depth, the cube's faces) lies on this grid [m]: dx divides it
GRID = 0.02


def draft() -> float:
    """Archimedes' draft d = M / (rho_w a^2) of the cube."""
    return RHO_B / RHO_W * EDGE


def z_equilibrium() -> float:
    return DEPTH - draft() + EDGE / 2


def scene_for(dx, out, end_time=2.0, overrides=None, variant="adami"):
    """The scene: the scheme of ``quickstart-3d`` (Wendland C2 h = 1.33 dx, the volume formulation, free-slip
    artificial viscosity alpha = 0.05, Adami walls, MLS every 20 steps, the predictor-corrector), c0 = 10 sqrt(g H)."""
    from sphkit.scene import Scene, apply_override

    k = GRID / float(dx)
    if abs(k - round(k)) > 1e-9 or round(k) < 1:
        raise ValueError(f"--dx {dx:g}: the cube's faces and the still level lie on a {GRID:g} m grid; allowed: "
                         f"{GRID:g} / k for a whole k (0.02, 0.01, 0.00667, 0.005, ...)")
    mass = RHO_B * EDGE ** 3
    data = {
        "name": "floating-box-3d", "dx": float(dx), "end_time": float(end_time), "cfl": 0.2,
        "domain": {"min": [0.0, 0.0, 0.0], "max": [TANK, TANK, 0.3]},
        "walls": {"sides": ["left", "right", "front", "back", "bottom"]},
        "phases": {"water": {"eos": {"name": "tait", "rho0": RHO_W, "gamma": 7.0,
                                     "sound_speed": float(10 * np.sqrt(9.81 * DEPTH))}}},
        "blocks": [{"phase": "water", "min": [0.0, 0.0, 0.0], "max": [TANK, TANK, DEPTH]}],
        "scheme": {"kernel": {"name": "wendland-c2", "h_over_dx": 1.33}, "formulation": "volume",
                   "viscosity": {"name": "monaghan-artificial", "alpha": 0.05, "walls": "free-slip"},
                   "boundary": {"name": "dummy-adami", "layers": 3}, "filter": {"name": "mls", "every": 20},
                   "integrator": "predictor-corrector"},
        "bodies": [{"name": "rigid-3d", "shape": "box", "center": [TANK / 2, TANK / 2, z_equilibrium()],
                    "size": [EDGE, EDGE, EDGE], "mass": mass}],
        "output": {"dir": str(out), "every": 0.25, "vtu": False, "probe_every": 0.002, "checkpoint_minutes": 10.0},
    }
    for k, v in {**VARIANTS[variant], **(overrides or {})}.items():
        apply_override(data, k, v)
    return Scene.model_validate(data)


def run_dir(out, dx, variant="adami") -> Path:
    return Path(out) / (f"dx{dx:g}" if variant == "adami" else f"{variant}-dx{dx:g}")


def read_body(d: Path):
    b = np.genfromtxt(d / "bodies.csv", delimiter=",", names=True)
    return b["time"], b["z"], b["Fz"]


def metrics(d: Path) -> dict:
    t, z, fz = read_body(d)
    end = float(t[-1])
    m = t >= end / 2
    zm = float(z[m].mean())
    d0 = draft()
    got = d0 - (zm - z_equilibrium())
    weight = RHO_B * EDGE ** 3 * 9.81
    return {"draft_m": got, "draft_archimedes_m": d0, "draft_err": got / d0 - 1.0,
            "heave_amplitude_m": float(0.5 * (z[m].max() - z[m].min())), "window_s": [end / 2, end],
            "Fz_over_weight_t0": float(fz[0] / weight), "t_end_s": end,
            "target_met": bool(abs(got / d0 - 1.0) <= TARGET)}


def chart(out: Path, runs: dict):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    for (v, dx), d in sorted(runs.items()):
        t, z, _ = read_body(d)
        ax.plot(t, (z - z_equilibrium()) / draft(), lw=0.9,
                label=f"sphkit {v} dx = {dx:g} m ({EDGE / dx:.0f} across)")
    ax.axhline(0.0, color="k", lw=0.8, label="Archimedes")
    for s in (-TARGET, TARGET):
        ax.axhline(s, color="k", lw=0.5, ls=":")
    ax.set(xlabel="t [s]", ylabel="(z_G - z_G Archimedes) / draft", title="floating cube, rho_b / rho_w = 0.5")
    ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_savefig(fig, out / "floating_box.png", dpi=110)
    plt.close(fig)


def validate(dxs, out="out/validate-floating-box", end_time=2.0, progress=True, dry_run=False, overrides=None,
             variants=("adami",)):
    from sphkit.cost import estimate_seconds
    from sphkit.runner import run_scene

    out = Path(out)
    plan = []
    for v in variants:
        for dx in dxs:
            scene = scene_for(dx, run_dir(out, dx, v), end_time, overrides, v)
            n, steps = scene.cost()
            plan.append((v, dx, scene))
            print(f"plan: {v} dx = {dx:g} m ({EDGE / dx:.0f} particles across the cube, draft {draft() / dx:.1f} "
                  f"dx): {n} particles x {steps} steps = {n * steps:.3g} particle-steps, ~{scene.neighbours():.0f} neighbours "
                  f"each; ~{estimate_seconds(n, steps, scene.cost_factor()) / 60:.0f} min on the 2-core reference "
                  f"machine")
    if dry_run:
        return None
    runs, table = {}, []
    for v, dx, scene in plan:
        d = run_dir(out, dx, v)
        summary = json.loads((d / "summary.json").read_text()) if (d / "summary.json").exists() else {}
        if not (summary.get("ok") and summary.get("time", 0.0) >= scene.end_time - 1e-9):
            summary = run_scene(scene, progress=progress, resume=(d / "checkpoint.npz").exists())
        runs[(v, dx)] = d
        table.append({"variant": v, "dx": dx, "particles": summary.get("particles"), "steps": summary.get("steps"),
                      "wall_s": summary.get("wall_s_total"),
                      "particle_steps_per_s": summary.get("particle_steps_per_s_total"), **metrics(d)})
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "metrics.json", json.dumps(table, indent=1))
    chart(out, runs)
    for m in table:
        print(f"{m['variant']} dx = {m['dx']:g} m: draft {1e3 * m['draft_m']:.2f} mm against Archimedes' "
              f"{1e3 * m['draft_archimedes_m']:.2f} mm ({100 * m['draft_err']:+.2f}%, target {100 * TARGET:.0f}%), "
              f"heave amplitude {1e3 * m['heave_amplitude_m']:.2f} mm over t {m['window_s'][0]:.2f}-"
              f"{m['window_s'][1]:.2f} s; fluid force at t = 0 {m['Fz_over_weight_t0']:.3f} of the weight")
    print(f"wrote {out / 'metrics.json'} and {out / 'floating_box.png'}")
    return table


class FloatingBox(Case):
    """``sphkit validate floating-box``."""

    name = "floating-box"
    reference = "Archimedes' principle: the draft of a cube of half water's density (rigid-3d)"
    summary = "3D floating cube (six degrees of freedom): its equilibrium draft against Archimedes'"
    variants = tuple(VARIANTS)
    default_variants = ("adami",)
    default_out = "out/validate-floating-box"

    def add_arguments(self, parser):
        parser.add_argument("--dx", type=positive_float, nargs="+", default=[0.02],
                            help="particle spacing(s) [m] (default 0.02: six particles across the cube)")
        parser.add_argument("--end-time", type=positive_float, default=2.0, help="simulated time [s] (default 2)")

    def validate(self, args, variants, overrides):
        validate(args.dx, out=args.out, end_time=args.end_time, progress=not args.quiet, dry_run=args.dry_run,
                 overrides=overrides, variants=variants)
        return 0
