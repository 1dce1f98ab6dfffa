"""Peak memory per particle of a run: build the multi-phase dam break at h_w/dx = RES in a clean process, run
three steps, print the peak resident set size (numba and LLVM included).

    python -m benchmarks.memory [RES] [PRECISION]      # default 240 (939,444 particles), float64

Measures and prints; asserts nothing.
"""

import resource
import sys

from sphkit.scene import load_scene


def main(res=240, precision="float64"):
    s = load_scene("dam-break", {"dx": 0.6 / res, "scheme.precision": precision}).build()
    for _ in range(3):
        s.step()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
    n = s.particles.n
    print(f"h_w/dx = {res}, {precision}: {n} particles, peak RSS {peak / 1e6:.0f} MB = {peak / n:.0f} B per particle")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 240, sys.argv[2] if len(sys.argv) > 2 else "float64")
