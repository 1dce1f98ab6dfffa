"""The Shepard filter (Cao et al. Eqs 12-13) as a density diffusion, measured on a lattice.

One application on a density wave rho = 1 + eps sin(k x) over a uniform lattice (dx = 1, h = 1.33 dx, the
paper's kernel, self included, interior particles only) damps its amplitude by D_1 k^2: prints D_1 / h^2 for
two wavelengths, then D = D_1 / (n dt) with dt = cfl h / c_max in units of h c_w for the runs of
docs/validation.md ("The paper's multi-phase variant and the walls"), beside delta-SPH's delta h c_w.

    python -m benchmarks.shepard_diffusion
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

C_RATIO = 12.45  #: c_a / c_w with one B for both phases (the paper's dam break)


def damping_per_application(kernel, wavelength: float, nx: int = 120, nz: int = 40, eps: float = 1e-3) -> float:
    """1 - (amplitude after one Shepard application) / (amplitude before), interior particles, dx = 1."""
    h = kernel.h_over_dx
    x, z = np.meshgrid(np.arange(nx, dtype=float), np.arange(nz, dtype=float), indexing="ij")
    pos = np.c_[x.ravel(), z.ravel()]
    k = 2 * np.pi / wavelength
    rho = 1.0 + eps * np.sin(k * pos[:, 0])
    mass = rho  # V_j = m_j / rho_j = dx^2
    pairs = cKDTree(pos).query_pairs(kernel.support * h, output_type="ndarray")
    i = np.r_[pairs[:, 0], pairs[:, 1], np.arange(len(pos))]
    j = np.r_[pairs[:, 1], pairs[:, 0], np.arange(len(pos))]
    w = kernel.w_np(np.linalg.norm(pos[i] - pos[j], axis=1), h)
    new = np.bincount(i, mass[j] * w, len(pos)) / np.bincount(i, mass[j] / rho[j] * w, len(pos))  # Eqs 12-13
    inner = (pos[:, 0] > 10) & (pos[:, 0] < nx - 10) & (pos[:, 1] > 8) & (pos[:, 1] < nz - 8)
    s = np.sin(k * pos[inner, 0])
    return 1.0 - np.dot(new[inner] - 1.0, s) / np.dot(rho[inner] - 1.0, s)


def main():
    from sphkit.plugins import get_registry

    kernel = get_registry().create("kernel", "renormalized-gaussian")
    h = kernel.h_over_dx
    d1 = []
    for lam in (20.0, 40.0):
        damp = damping_per_application(kernel, lam)
        d1.append(damp / (2 * np.pi / lam) ** 2 / h ** 2)
        print(f"wavelength {lam:g} dx: damped by {damp:.4%} per application, D_1 = {d1[-1]:.4f} h^2")
    d = float(np.mean(d1))
    print("D / (h c_w) = D_1 c_max / (n cfl h c_w):")
    for label, c, n, cfl in (("two phases, every 20, cfl 0.1", C_RATIO, 20, 0.1),
                             ("two phases, every 20, cfl 0.2", C_RATIO, 20, 0.2),
                             ("two phases, every 20, cfl 0.3", C_RATIO, 20, 0.3),
                             ("two phases, every 20, cfl 0.4", C_RATIO, 20, 0.4),
                             ("two phases, every 125, cfl 0.2", C_RATIO, 125, 0.2),
                             ("two phases, every 125, cfl 0.4", C_RATIO, 125, 0.4),
                             ("one phase, every 20, cfl 0.2", 1.0, 20, 0.2)):
        print(f"  {label}: {d * c / (n * cfl):.3f}")
    print("  delta-SPH, delta = 0.1: 0.1")


if __name__ == "__main__":
    main()
