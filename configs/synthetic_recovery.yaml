# Recover four known stiffnesses from a synthetic log (measurements/synthetic_chain4_noise3pct.csv,
# made by measurements/make_synthetic.py with k = 4.0e6, 3.0e6, 2.5e6, 2.0e6 N/m and 3 % noise).
# The forces are measured (logged), so the waveform metric compares the signals sample by sample.
name: synthetic-recovery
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
  dt: 0.001                      # finer than the log's 5 ms: loads are interpolated onto it
excitation:
  - {dof: m2.x, channel: F2_N}
  - {dof: m4.x, channel: F4_N}
measurement:
  file: measurements/synthetic_chain4_noise3pct.csv
  time_column: time_s
  units: m/s2
  segment: {start_s: 2.0, duration_s: 18.0}
  filter: {lowpass_hz: 50.0}     # applied identically to the simulated signals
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
  optimizer: {name: auto, max_evals: 1500}
  seed: 1
