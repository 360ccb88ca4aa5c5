# SYNTHETIC batch demo: tbmcal batch measurements/batch_demo/batch_demo.yaml measurements/batch_demo
# The six logs (make_batch_demo.py) are 6 s of the 4-mass chain of configs/synthetic_recovery.yaml;
# logs 5-6 have k2 lowered by 25 %, which the drift table should flag.
name: batch-demo
model:
  bodies:
    - {name: m1, mass: 200.0, dofs: [x]}
    - {name: m2, mass: 150.0, dofs: [x]}
    - {name: m3, mass: 120.0, dofs: [x]}
    - {name: m4, mass: 100.0, dofs: [x]}
  springs:
    - {name: k1, between: [m1.x, ground], k: 5.0e6}
    - {name: k2, between: [m1.x, m2.x], k: 5.0e6}
    - {name: k3, between: [m2.x, m3.x], k: 5.0e6}
    - {name: k4, between: [m3.x, m4.x], k: 5.0e6}
  damping: {modal_zeta: 0.02}
  dt: 0.0025
excitation:
  - {dof: m2.x, channel: F2_N}
  - {dof: m4.x, channel: F4_N}
measurement:
  file: 2026-12-01T0800_synthetic_truth.csv     # replaced by each log in the batch
  time_column: time_s
  units: m/s2
  segment: {start_s: 1.0, duration_s: 5.0}
sensors:
  - {name: a1, channel: A1, dof: m1.x}
  - {name: a2, channel: A2, dof: m2.x}
  - {name: a3, channel: A3, dof: m3.x}
  - {name: a4, channel: A4, dof: m4.x}
targets:
  metric: waveform
  error: relative_rms
calibrate:
  parameters:
    k1: {bounds: [5.0e5, 2.0e7], scale: log}
    k2: {bounds: [5.0e5, 2.0e7], scale: log}
    k3: {bounds: [5.0e5, 2.0e7], scale: log}
    k4: {bounds: [5.0e5, 2.0e7], scale: log}
  optimizer: {name: auto, max_evals: 600}
  seed: 1
