"""``sphkit bench``: throughput of the standard scenes, where the time goes, and the composed
scheme against a hand-fused kernel of the same scheme. Measures and prints; asserts nothing."""

from __future__ import annotations

import json
import math
import platform
import resource
import sys
import time
from pathlib import Path

import numpy as np

H_W = 0.6


def _count_pairs():
    """Neighbours within the support of each fluid particle, through the same executor as the physics."""
    from .executor import kind_mask, make_interaction
    from .jit import jit
    from .particles import BODY, FLUID, WALL

    @jit
    def one(i, j, rx, rz, r, d):
        return 1.0, 0.0, 0.0

    @jit
    def store(i, s0, s1, s2, d):
        d.tmp[i] = s0

    run = make_interaction(one, store, kind_mask(FLUID), kind_mask(FLUID, WALL, BODY))

    def count(particles, grid):
        particles.tmp[:] = 0.0
        run(particles.data(), grid.data())
        return particles.tmp[particles.kind == FLUID]

    return count


#: the developed flow the "developed" case restarts from: the multi-phase dam break at this h_w/dx and t*,
#: run once by the paper's scheme without its filter (the variant that survives the impact) at cfl 0.2
DEVELOPED = {"resolution": 40, "tstar": 3.0, "overrides": {"scheme.filter": "none", "cfl": 0.2}}


def default_cache() -> Path:
    """Where the developed state is kept: $SPHKIT_BENCH_CACHE, else out/bench-cache."""
    import os

    return Path(os.environ.get("SPHKIT_BENCH_CACHE", "out/bench-cache"))


def developed_state(cache=None, resolution=None, tstar=None, progress=True) -> dict:
    """The developed flow's state (a checkpoint): read from ``cache``, or made by running the scene once."""
    from .runner import read_checkpoint, write_checkpoint
    from .scene import load_scene
    from .validation.dam_break import T_SCALE

    res = int(resolution or DEVELOPED["resolution"])
    tstar = float(tstar or DEVELOPED["tstar"])
    path = Path(cache or default_cache()) / f"dam-break-multi-h{res}-t{tstar:g}.npz"
    if path.exists():
        return read_checkpoint(path)
    scene = load_scene("dam-break", {"dx": H_W / res, **DEVELOPED["overrides"]})
    solver = scene.build()
    n = solver.n_steps(tstar * T_SCALE)
    p = solver.particles
    print(f"   making the developed state once ({path}): the multi-phase dam break without filter at h_w/dx = "
          f"{res} to t* = {tstar:g}, {p.n} particles x {n} steps = {p.n * n:.3g} particle-steps", flush=True)
    t0 = time.perf_counter()
    for k in range(n):
        solver.step()
        if k % 200 == 0:
            solver.check()
        if progress and (k + 1) % max(1, n // 10) == 0:
            print(f"   {k + 1}/{n} steps, {time.perf_counter() - t0:.0f} s", flush=True)
    write_checkpoint(path, solver, {"tstar": tstar, "resolution": res})
    return read_checkpoint(path)


def cases(quick=False):
    """(label, scene name, overrides[, developed]) of the standard benchmark scenes; ``developed``: restart
    from :func:`developed_state` (the same scene's particles)."""
    if quick:
        return [("dam-break multi h_w/dx=20", "dam-break", {"dx": H_W / 20}),
                ("dam-break single h_w/dx=20", "dam-break-single", {"dx": H_W / 20})]
    from .validation.dam_break import RIEMANN

    dev = DEVELOPED["resolution"]
    out = [(f"dam-break multi h_w/dx={dev} lattice", "dam-break", {"dx": H_W / dev}),
           (f"dam-break multi h_w/dx={dev} developed t*={DEVELOPED['tstar']:g}", "dam-break", {"dx": H_W / dev},
            True),
           ("dam-break multi h_w/dx=60", "dam-break", {"dx": H_W / 60}),
           ("dam-break multi h_w/dx=120", "dam-break", {"dx": H_W / 120}),
           ("dam-break multi h_w/dx=120 float32", "dam-break", {"dx": H_W / 120, "scheme.precision": "float32"}),
           ("dam-break multi-riemann h_w/dx=120", "dam-break", {"dx": H_W / 120, **RIEMANN}),
           ("dam-break single h_w/dx=120", "dam-break-single", {"dx": H_W / 120}),
           ("sinking box multi l/50", "sinking-box", {"dx": 1.0 / 50}),
           ("single-phase Wendland C2 h=1.4dx verlet ~80k", "dam-break-single",
            {"dx": H_W / 190, "scheme.kernel": {"name": "wendland-c2", "h_over_dx": 1.4},
             "scheme.integrator": "verlet", "scheme.filter": "none"})]
    for res in (20, 80, 160, 240):  # scaling: ~7k to ~1M particles (multi-phase: the tank is full; 40 above)
        out.append((f"scaling multi h_w/dx={res}", "dam-break", {"dx": H_W / res}))
    return out


def run_case(label, name, over, steps, warmup, handfused=False, state=None):
    from .scene import load_scene

    t0 = time.perf_counter()
    scene = load_scene(name, over)
    solver = scene.build()
    build = time.perf_counter() - t0
    p = solver.particles
    if state is not None:  # positions, velocities and densities of a developed flow
        p.load(state["particles"])
        solver.time = float(state["time"])
        solver.sort()
        solver.evaluate()
    for _ in range(warmup):
        solver.step()
    solver.apply_filter()  # compile the filter and the health scan before timing
    solver.check()
    solver.timers.clear()
    t0 = time.perf_counter()
    for _ in range(steps):
        solver.step()
    wall = time.perf_counter() - t0
    solver.grid.bin(p.pos)
    pairs = int(_count_pairs()(p, solver.grid).sum())
    evals = solver.scheme.integrator.evaluations_per_step
    row = {
        "case": label, "particles": p.n, "fluid": int((p.kind == 0).sum()), "steps": steps, "wall_s": wall,
        "particle_steps_per_s": p.n * steps / wall, "evaluations_per_step": evals,
        "neighbours_per_particle": pairs / max(1, int((p.kind == 0).sum())),
        "pair_interactions_per_s": pairs * evals * steps / wall,
        "ms_per_step": {k: 1e3 * v / steps for k, v in solver.timers.items()},
        "build_s": build, "dt": solver.dt,
        "peak_rss_MB_so_far": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    if handfused:
        row.update(_handfused_ratio(solver))
    return row


def _handfused_ratio(solver, reps=20):
    """The composed fluid pass against one hand-written kernel of the same formulas."""
    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root))
    try:
        from benchmarks.handfused import make_handfused, run_handfused
    except ImportError:
        return {"handfused": "benchmarks/handfused.py not found (run from a source checkout)"}
    finally:
        sys.path.pop(0)
    visc = solver.scheme.viscosity
    fn = make_handfused(solver.h, visc.alpha_for(solver.h, solver.phases[solver.wall_phase].c0), solver.gravity,
                        free_slip=getattr(visc, "walls", "no-slip") == "free-slip")
    p = solver.particles
    d, g = solver.prepare()
    solver.pipeline["rates"](d, g)
    a = p.acc.copy()
    run_handfused(solver, fn)
    diff = float(np.abs(p.acc - a).max() / max(np.abs(a).max(), 1e-300))
    t = {}
    for name, f in (("composed", lambda: solver.pipeline["rates"](d, g)), ("hand", lambda: run_handfused(solver, fn))):
        best = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            for _ in range(reps):
                f()
            best = min(best, (time.perf_counter() - t0) / reps)
        t[name] = best
    return {"fluid_pass_ms_composed": 1e3 * t["composed"], "fluid_pass_ms_handfused": 1e3 * t["hand"],
            "composed_over_handfused": t["composed"] / t["hand"], "handfused_max_rel_diff": diff}


def _particles(name, over):
    from .scene import load_scene

    scene = load_scene(name, over)
    p, _ = scene.make_particles(3, scene.make_eos())
    return p.n


def bench(quick=False, steps=None, warmup=None, out="out/bench.json", only=None, cache=None):
    import numba

    steps = steps or (20 if quick else 200)
    warmup = warmup if warmup is not None else (3 if quick else 20)
    rows = []
    for label, name, over, *developed in cases(quick):
        if only and only not in label:
            continue
        print(f"-- {label}", flush=True)
        state = developed_state(cache) if developed and developed[0] else None
        # the same particle-steps budget for every case, at least 10 steps
        n_case = steps if quick else max(10, min(steps, int(2e7 / _particles(name, over))))
        row = run_case(label, name, over, n_case, warmup, state=state,
                       handfused="multi" in label and "scaling" not in label and "riemann" not in label
                       and "float32" not in label and state is None)
        rows.append(row)
        print(f"   {row['particles']:>8d} particles  {row['particle_steps_per_s'] / 1e6:6.2f} M particle-steps/s  "
              f"{row['pair_interactions_per_s'] / 1e6:7.1f} M pairs/s  {row['neighbours_per_particle']:.1f} nb  "
              f"build {row['build_s']:.1f} s", flush=True)
        print("   ms/step: " + ", ".join(f"{k} {v:.2f}" for k, v in row["ms_per_step"].items()), flush=True)
        lattice = [r for r in rows if r["case"] == label.split(" developed")[0] + " lattice"]
        if state is not None and lattice:  # the rate per pair against the lattice's
            lat = lattice[0]
            row["rate_per_pair_over_lattice"] = (row["particle_steps_per_s"] * row["neighbours_per_particle"]) / (
                lat["particle_steps_per_s"] * lat["neighbours_per_particle"])
            print(f"   developed / lattice: {row['particle_steps_per_s'] / lat['particle_steps_per_s']:.3f} "
                  f"particle-steps/s, {row['neighbours_per_particle'] / lat['neighbours_per_particle']:.3f} pairs, "
                  f"{row['rate_per_pair_over_lattice']:.3f} per pair", flush=True)
        base = [r for r in rows if r["case"] == label.replace(" float32", "")]
        if label.endswith(" float32") and base:  # the same case in float64, run just before
            b = base[0]
            row["rates_speedup_over_float64"] = b["ms_per_step"]["rates"] / row["ms_per_step"]["rates"]
            print(f"   float32 / float64: rates pass {row['rates_speedup_over_float64']:.3f}x, whole step "
                  f"{row['particle_steps_per_s'] / b['particle_steps_per_s']:.3f}x", flush=True)
        if "composed_over_handfused" in row:
            print(f"   composed / hand-fused fluid pass: {row['composed_over_handfused']:.3f} "
                  f"({row['fluid_pass_ms_composed']:.2f} vs {row['fluid_pass_ms_handfused']:.2f} ms)")
    meta = {"threads": numba.get_num_threads(), "machine": platform.processor() or platform.machine(),
            "python": sys.version.split()[0], "numba": numba.__version__,
            "peak_rss_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}
    res = {"meta": meta, "cases": rows}
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(res, indent=1))
    print(f"threads {meta['threads']}, peak RSS {meta['peak_rss_MB']:.0f} MB; written {out}")
    return res
