"""Run a scene end to end: build, step with progress, write VTU/PVD, probe CSV and a summary."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np


def run_scene(scene, progress: bool = True, threads: int | None = None, png: bool | None = None) -> dict:
    from .output import VTUSeries, atomic_write_text, snapshot_png
    from .probes import ProbeSet
    from .solver import SimulationError

    if threads:
        import numba

        numba.set_num_threads(int(threads))
    out = Path(scene.output.dir)
    out.mkdir(parents=True, exist_ok=True)
    t_build = time.perf_counter()
    solver = scene.build()
    t_build = time.perf_counter() - t_build
    p = solver.particles
    nsteps = solver.n_steps(scene.end_time)
    print(f"{scene.name}: {p.n} particles ({p.count(kind=0)} fluid), dt = {solver.dt:.4g} s, {nsteps} steps "
          f"-> {p.n * nsteps:.3g} particle-steps ({solver.scheme.integrator.evaluations_per_step} evaluations/step); "
          f"scheme {solver.scheme}")
    (out / "scene.json").write_text(scene.model_dump_json(indent=1))
    series = VTUSeries(out) if scene.output.vtu else None
    probes = ProbeSet(scene.probe_specs(), solver) if scene.probes else None
    next_out = [0.0]
    next_probe = [0.0]
    every, pevery = scene.output.every, scene.output.probe_every

    def callback(s, force=False):
        eps = 1e-9 * s.dt
        if series is not None and (force or s.time + eps >= next_out[0]):
            series.write(s.time, s.particles)
            next_out[0] += every
        if probes is not None and (force or pevery is None or s.time + eps >= next_probe[0]):
            probes.sample(s)
            next_probe[0] += pevery or 0.0

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=nsteps, unit="step", dynamic_ncols=True, mininterval=1.0)
    t_run = time.perf_counter()
    last = [t_run, 0]

    def tick(s):
        if bar is None:
            return
        bar.update(1)
        now = time.perf_counter()
        if now - last[0] > 2.0:
            rate = p.n * (s.step_count - last[1]) / (now - last[0])
            bar.set_postfix_str(f"t={s.time:.4f}s {rate / 1e6:.2f}M pst/s")
            last[0], last[1] = now, s.step_count

    ok, error = True, None
    callback(solver, force=True)
    try:
        solver.run(scene.end_time, callback=callback, progress=tick)
    except SimulationError as e:
        ok, error = False, str(e)
        print(f"\nstopped: {e}")
    except KeyboardInterrupt:
        ok, error = False, "interrupted"
        print("\ninterrupted: writing what was done")
    finally:
        if bar is not None:
            bar.close()
        wall = time.perf_counter() - t_run
        if series is not None and (not series.entries or series.entries[-1][0] < solver.time):
            series.write(solver.time, solver.particles)
        if probes is not None:
            probes.write_csv(out / "probes.csv")
    stats = solver.stats(wall)
    stats.update(scene=scene.name, build_s=t_build, threads=_threads(), ok=ok, error=error,
                 pvd=str(series.pvd_path) if series else None)
    if png if png is not None else scene.output.png:
        try:
            stats["png"] = str(snapshot_png(solver.particles, out / "snapshot.png", title=f"{scene.name} t={solver.time:.3f}s"))
        except Exception as e:  # no off-screen OpenGL: say so, keep the run
            stats["png_error"] = f"{type(e).__name__}: {e}"
    atomic_write_text(out / "summary.json", json.dumps(stats, indent=1))
    return stats


def _threads():
    import numba

    return int(numba.get_num_threads())
