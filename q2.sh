while kill -0 25845 2>/dev/null; do sleep 20; done
NUMBA_NUM_THREADS=1 /tmp/venv/bin/sphkit validate dam-break --resolution 20 30 --variants single,multi-noshepard --set cfl=0.2 --out /tmp/s4/db40c2 -q > /tmp/s4/db2030_noshep.log 2>&1
