"""SPHERIC benchmark test 2: the 3D dam break against a box (Kleefsman et al. 2005, J. Comput. Phys. 206:363-393;
MARIN's experiment as distributed by SPHERIC), with the scene ``spheric-t2`` (sphkit/scenes/spheric-t2.toml).

Compared with the experiment (``../shared/refdata/spheric_t2_kleefsman2005/``): the pressures P1-P4 on the
box's face towards the column and the water heights H2 (in the channel) and H4 (in the reservoir). The other
sensors of the experiment (P5-P8 on the box's top, H1 and H3) are not read: they are left as an independent
check. Metrics per run:

- ``P1_onset_s`` and its error against the experiment's: the first time P1 exceeds :data:`ONSET_PA`;
- ``P1_peak_Pa`` and ``P1_peak_err``: the largest P1 within :data:`PEAK_WINDOW` s after the onset, relative
  to the experiment's largest in the same window after its own onset;
- ``H4_rms_m`` (and H2's): the RMS difference of the water heights over t in [0, 6] s, the simulation
  interpolated at the experiment's times;
- ``Pk_rms_Pa``: the same for each pressure sensor over t in [0, 6] s.

Targets (docs/cases/spheric-t2.md): P1 onset within 0.02 s, P1 first peak within 20%, H4 RMS within 0.03 m.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sphkit.cases import Case, positive_float
from sphkit.output import atomic_savefig, atomic_write_text

FOLDER = "spheric_t2_kleefsman2005"
#: a pressure sensor counts as hit when it reads above this gauge pressure [Pa] (the experiment's noise before
#: the impact is within +-100 Pa)
ONSET_PA = 1000.0
#: the first peak is the largest reading within this long after the onset [s]
PEAK_WINDOW = 0.1
WINDOW = (0.0, 6.0)
SENSORS = ("P1", "P2", "P3", "P4")
GAUGES = ("H2", "H4")
TARGETS = {"P1_onset_err_s": 0.02, "P1_peak_err": 0.20, "H4_rms_m": 0.03}
#: the scheme of the scene (``wcsph``), and delta-SPH density diffusion (Molteni & Colagrossi 2009, delta = 0.1 as
#: Marrone et al. 2011) in place of the MLS filter, which damps the acoustic waves of the impact
#: ``riemann``: air over the water and under the front, the two-phase scheme of the 2D dam break's
#: ``multi-riemann`` (Rezavand et al. 2020: Riemann-SPH with mirrored walls, no artificial viscosity or filter, the
#: transport correction on both phases, one sound speed 10 sqrt(g H) for both phases)
VARIANTS = {"wcsph": {}, "delta": {"scheme.filter": "none", "scheme.terms": [{"name": "delta-molteni"}]},
            "riemann": {"scheme.formulation": {"name": "riemann"}, "scheme.boundary": {"name": "mirror", "layers": 3},
                        "scheme.viscosity": "none", "scheme.filter": "none",
                        "scheme.terms": [{"name": "transport-correction", "phases": [0, 1]}],
                        "phases.water.eos": {"name": "linear", "rho0": 1000.0, "sound_speed": 23.23},
                        "phases.air": {"eos": {"name": "linear", "rho0": 1.29, "sound_speed": 23.23}},
                        "blocks": [{"phase": "water", "min": [1.992, 0.0, 0.0], "max": [3.22, 1.0, 0.55]},
                                   {"phase": "air", "fill": True}],
                        # one sound speed: air under the front compresses by p / (rho_a c^2), as multi-riemann's
                        "checks.density_bounds": [0.2, 5.0]}}


def scene_for(dx, out, overrides=None, variant="wcsph"):
    from sphkit.scene import load_scene

    return load_scene("spheric-t2", {"dx": float(dx), "output.dir": str(out), "output.checkpoint_minutes": 10.0,
                                     **VARIANTS[variant], **(overrides or {})})


def run_dir(out, dx, variant="wcsph") -> Path:
    return Path(out) / (f"dx{dx:g}" if variant == "wcsph" else f"{variant}-dx{dx:g}")


def experiment(refdata=None):
    """({P1..P4: (t, p)}, {H2, H4: (t, h)}) of the experiment."""
    from sphkit import refdata as rd

    names, p = rd.read_table(rd.path(FOLDER, "exp_pressure_P1_P4.csv", explicit=refdata))
    names_h, h = rd.read_table(rd.path(FOLDER, "exp_water_level_H2_H4.csv", explicit=refdata))
    pres = {s: (p[:, 0], p[:, 1 + k]) for k, s in enumerate(SENSORS)}
    lev = {g: (h[:, 0], h[:, 1 + k]) for k, g in enumerate(GAUGES)}
    return pres, lev


def onset(t, p, level=ONSET_PA):
    hit = np.flatnonzero(np.nan_to_num(p, nan=-np.inf) > level)
    return float(t[hit[0]]) if hit.size else float("nan")


def first_peak(t, p, t0, window=PEAK_WINDOW):
    m = (t >= t0) & (t <= t0 + window)
    return float(np.nanmax(p[m])) if np.isfinite(t0) and m.any() else float("nan")


def rms_against(t_ref, v_ref, t, v, window=WINDOW):
    """RMS of (simulation - experiment) at the experiment's times within ``window`` (NaN readings, a dry gauge
    in the simulation, count as 0 m of water / 0 Pa)."""
    m = (t_ref >= window[0]) & (t_ref <= min(window[1], t[-1]))
    sim = np.interp(t_ref[m], t, np.nan_to_num(v, nan=0.0))
    return float(np.sqrt(np.mean((sim - v_ref[m]) ** 2))) if m.any() else float("nan")


def read_run(d: Path):
    """(probes {P1..: (t, p)}, gauges {H2, H4: (t, h)}) of a run's folder."""
    pr = np.genfromtxt(d / "probes.csv", delimiter=",", names=True)
    ga = np.genfromtxt(d / "gauges.csv", delimiter=",", names=True)
    return ({s: (pr["time"], pr[s]) for s in SENSORS}, {g: (ga["t"], ga[g]) for g in GAUGES})


def metrics(d: Path, refdata=None) -> dict:
    pres, lev = experiment(refdata)
    sim_p, sim_h = read_run(d)
    out = {}
    t_e, p_e = pres["P1"]
    t_s, p_s = sim_p["P1"]
    on_e, on_s = onset(t_e, p_e), onset(t_s, p_s)
    pk_e, pk_s = first_peak(t_e, p_e, on_e), first_peak(t_s, p_s, on_s)
    out.update(P1_onset_s=on_s, P1_onset_exp_s=on_e, P1_onset_err_s=abs(on_s - on_e),
               P1_peak_Pa=pk_s, P1_peak_exp_Pa=pk_e, P1_peak_err=abs(pk_s / pk_e - 1.0))
    for s in SENSORS:
        out[f"{s}_rms_Pa"] = rms_against(*pres[s], *sim_p[s])
    for g in GAUGES:
        out[f"{g}_rms_m"] = rms_against(*lev[g], *sim_h[g])
    out["t_end_s"] = float(sim_p["P1"][0][-1])
    out["targets_met"] = {k: bool(out[k] <= v) for k, v in TARGETS.items()}
    return out


def charts(out: Path, runs: dict, refdata=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pres, lev = experiment(refdata)
    fig, axes = plt.subplots(3, 2, figsize=(12, 10), sharex=True)
    for ax, s in zip(axes.flat[:4], SENSORS):
        ax.plot(*pres[s], color="k", lw=0.8, label="experiment (Kleefsman et al. 2005)")
        for (v, dx), d in sorted(runs.items()):
            t, p = read_run(d)[0][s]
            ax.plot(t, p, lw=0.9, label=f"sphkit {v} dx = {dx:g} m")
        ax.set(title=f"{s} on the box's face", ylabel="p [Pa]", xlim=WINDOW)
    for ax, g in zip(axes.flat[4:], GAUGES):
        ax.plot(*lev[g], color="k", lw=0.8, label="experiment")
        for (v, dx), d in sorted(runs.items()):
            t, h = read_run(d)[1][g]
            ax.plot(t, h, lw=0.9, label=f"{v} dx = {dx:g} m")
        ax.set(title=f"water height {g}", ylabel="h [m]", xlabel="t [s]", xlim=WINDOW)
    axes.flat[0].legend(fontsize=8)
    fig.tight_layout()
    atomic_savefig(fig, out / "spheric_t2.png", dpi=110)
    plt.close(fig)


def validate(dxs, out="out/validate-spheric-t2", refdata=None, progress=True, dry_run=False, overrides=None,
             variants=("wcsph",)):
    from sphkit.cost import estimate_seconds
    from sphkit.runner import run_scene

    out = Path(out)
    plan = []
    for v in variants:
        for dx in dxs:
            scene = scene_for(dx, run_dir(out, dx, v), overrides, v)
            n, steps = scene.cost()
            plan.append((v, dx, scene))
            print(f"plan: {v} dx = {dx:g} m: {n} particles x {steps} steps = {n * steps:.3g} particle-steps, "
              f"~{scene.neighbours():.0f} neighbours each; ~{estimate_seconds(n, steps, scene.cost_factor()) / 60:.0f} "
                  f"min on the 2-core reference machine")
    if dry_run:
        return None
    experiment(refdata)  # missing reference data is said before any run
    runs, table = {}, []
    for v, dx, scene in plan:
        d = run_dir(out, dx, v)
        summary = json.loads((d / "summary.json").read_text()) if (d / "summary.json").exists() else {}
        if not (summary.get("ok") and summary.get("time", 0.0) >= scene.end_time - 1e-9):
            summary = run_scene(scene, progress=progress, resume=(d / "checkpoint.npz").exists())
        runs[(v, dx)] = d
        m = {"variant": v, "dx": dx, "particles": summary.get("particles"), "steps": summary.get("steps"),
             "wall_s": summary.get("wall_s_total"), "particle_steps_per_s": summary.get("particle_steps_per_s_total"),
             **metrics(d, refdata)}
        table.append(m)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "metrics.json", json.dumps(table, indent=1))
    charts(out, runs, refdata)
    for m in table:
        print(f"{m['variant']} dx = {m['dx']:g} m: P1 onset {m['P1_onset_s']:.4f} s (experiment {m['P1_onset_exp_s']:.4f}, "
              f"error {m['P1_onset_err_s']:.4f} s, target {TARGETS['P1_onset_err_s']}); P1 first peak "
              f"{m['P1_peak_Pa']:.0f} Pa (experiment {m['P1_peak_exp_Pa']:.0f}, error {100 * m['P1_peak_err']:.1f}%, "
              f"target {100 * TARGETS['P1_peak_err']:.0f}%); H4 RMS {m['H4_rms_m']:.4f} m (target "
              f"{TARGETS['H4_rms_m']}), H2 RMS {m['H2_rms_m']:.4f} m; P1-P4 RMS "
              + ", ".join(f"{m[f'{s}_rms_Pa']:.0f}" for s in SENSORS) + " Pa")
    print(f"wrote {out / 'metrics.json'} and {out / 'spheric_t2.png'}")
    return table


class SphericT2(Case):
    """``sphkit validate spheric-t2``."""

    name = "spheric-t2"
    reference = "Kleefsman et al. 2005, J Comput Phys 206 (SPHERIC test 2, MARIN)"
    summary = "3D dam break against a box: pressures P1-P4 and water heights H2, H4 against the experiment"
    variants = tuple(VARIANTS)
    default_variants = ("wcsph",)
    default_out = "out/validate-spheric-t2"

    def add_arguments(self, parser):
        parser.add_argument("--dx", type=positive_float, nargs="+", default=[0.04],
                            help="particle spacing(s) [m] (default 0.04)")

    def validate(self, args, variants, overrides):
        validate(args.dx, out=args.out, refdata=args.refdata, progress=not args.quiet, dry_run=args.dry_run,
                 overrides=overrides, variants=variants)
        return 0
