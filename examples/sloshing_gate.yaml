# A custom scene: a low dam break in a short tank, single phase, with delta-SPH in place of the filter,
# two free-surface gauges and the front written as CSV. Run it with
#   sphkit run examples/sloshing_gate.yaml            (or: python examples/run_scene.py)
name: low-dam-break
dx: 0.01
end_time: 0.6
cfl: 0.2
domain: {min: [0.0, 0.0], max: [1.0, 0.5]}
walls: {sides: [left, right, bottom, top]}
phases:
  water:
    eos: {name: tait, rho0: 1000.0, gamma: 7.0, sound_speed: 15.0}   # 10 sqrt(2 g H) with H = 0.25 m is 22 m/s; 15 keeps Ma < 0.2 here
blocks:
  - {phase: water, min: [0.0, 0.0], max: [0.3, 0.25]}
initial_pressure: {name: dam-break-greco, front: 0.3, height: 0.25}
scheme:
  viscosity: {name: monaghan-artificial, alpha: 0.02, walls: free-slip}
  filter: none
  terms: [{name: delta-antuono}]
gauges:
  - {name: H1, x: 0.15}
  - {name: H2, x: 0.80}
probes:
  - {name: wall, position: [1.0, 0.03], size: 0.04, phase: water}
output: {dir: out/low-dam-break, every: 0.05, probe_every: 0.005, front: true, png: true}
