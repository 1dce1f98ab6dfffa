#!/bin/bash
# The 3D bench row beside the same scheme in 2D and beside PySPH's dam_break_3d, one after the other on an idle
# machine (docs/performance.md, "Three dimensions"). PYSPH_PYTHON: the python of an environment with PySPH 1.0b2
# (../shared/anchors/pysph_build.sh builds one); without it the PySPH rows are left out.
#     bash benchmarks/side_3d.sh
set -e
sphkit bench --only "3D rows' scheme" --steps 100 --out out/side_3d_2d.json
sphkit bench --only "3D spheric" --steps 100 --out out/side_3d_3d.json
if [ -n "$PYSPH_PYTHON" ]; then
  for k in 1 2; do  # the second run is the one to read (the first compiles)
    (cd "${TMPDIR:-/tmp}" && OMP_NUM_THREADS=2 "$PYSPH_PYTHON" -m pysph.examples.dam_break_3d --openmp --max-steps 200 \
      --disable-output --dx 0.033 -d pysph_dam_break_3d | grep -i -A1 "run took\|no of particles")
  done
  sphkit bench --only "3D spheric" --steps 100 --out out/side_3d_3d_after.json
fi
