"""Post-process a finished run with pyvista: read its PVD series, and per snapshot the water front, the
highest water particle and the largest water pressure; write them as CSV and chart them.

    python examples/postprocess_pyvista.py out/low-dam-break
"""

import argparse
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pyvista as pv


def snapshots(run_dir: Path):
    """(time, mesh) for every snapshot in the run's PVD index."""
    for e in ET.parse(run_dir / "particles.pvd").iter("DataSet"):
        yield float(e.get("timestep")), pv.read(run_dir / e.get("file"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", type=Path)
    args = ap.parse_args()
    rows = []
    for t, mesh in snapshots(args.run_dir):
        fluid = mesh.point_data["kind"] == 0
        heavy = fluid & (mesh.point_data["density"] > 100.0)  # water, not air
        x, z = mesh.points[heavy, 0], mesh.points[heavy, 1]  # the plane (x, z) is VTK's (x, y)
        rows.append((t, x.max(), z.max(), mesh.point_data["pressure"][heavy].max()))
    rows = np.array(rows)
    out = args.run_dir / "postprocess.csv"
    np.savetxt(out, rows, delimiter=",", header="t,x_max,z_max,p_max", comments="", fmt="%.6g")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.2))
    ax[0].plot(rows[:, 0], rows[:, 1], "o-", label="front (max x)")
    ax[0].plot(rows[:, 0], rows[:, 2], "s-", label="highest water")
    ax[0].set(xlabel="t [s]", ylabel="[m]")
    ax[0].legend()
    ax[1].plot(rows[:, 0], rows[:, 3], "o-")
    ax[1].set(xlabel="t [s]", ylabel="largest water pressure [Pa]")
    fig.tight_layout()
    fig.savefig(args.run_dir / "postprocess.png", dpi=100)
    print(f"{len(rows)} snapshots; wrote {out} and {args.run_dir / 'postprocess.png'}")
    print(f"front {rows[0, 1]:.3f} -> {rows[-1, 1]:.3f} m over t = {rows[0, 0]:.3f}..{rows[-1, 0]:.3f} s")


if __name__ == "__main__":
    main()
