# Real data: the Berkeley mini shake table, stiff 3-story model, "Bonus Event" record.
# The logs are in this repository: measurements/real/berkeley_shake_table/ (copied from
# the public source under its BSD 2-Clause licence; README.md and LICENSE.txt beside them).
#
# A 3-DOF shear chain over the moving table: base excitation from the table's Xsens Acc_X,
# each floor's Acc_X compared sample by sample (absolute acceleration). Lumped masses from the
# data's README: floor block with sensor 0.124 kg plus the walls (0.00913 kg/in, two 6 in walls
# per story), half a story of walls above and below: 0.234, 0.234 and 0.179 kg (roof).
# The three story stiffnesses are calibrated independently: a shear model with equal stories
# that matches the first mode (8.1 Hz, k = 2.68e3 N/m) puts the others at 22.3 and 31.2 Hz,
# 12 % and 20 % below the 25.2 and 38.9 Hz the transfer functions show.
name: berkeley-three-story
model:
  bodies:
    - {name: floor1, mass: 0.234, dofs: [x]}
    - {name: floor2, mass: 0.234, dofs: [x]}
    - {name: roof, mass: 0.179, dofs: [x]}
  springs:
    # start: equal stories, 2.0e3 N/m (modes 7.0, 19.3, 27.0 Hz)
    - {name: k1, between: [floor1.x, ground], k: 2.0e3}
    - {name: k2, between: [floor1.x, floor2.x], k: 2.0e3}
    - {name: k3, between: [floor2.x, roof.x], k: 2.0e3}
  damping: {modal_zeta: 0.02}
  # The Xsens step is 8333 us (120.0048 Hz); the model steps 10x finer (the table acceleration
  # is upsampled onto it, the output resampled back). At 39 Hz the
  # trapezoidal rule at the data's own step would lower the frequency by ~30 %.
  dt: 8.333e-4
excitation:
  - {base: x, channel: table.Acc_X, interpolate: bandlimited}  # see berkeley_one_story.yaml
measurement:
  file:
    table: ../measurements/real/berkeley_shake_table/Stiff_3_story__Bonus_Event__Ground_Floor.csv
    f1: ../measurements/real/berkeley_shake_table/Stiff_3_story__Bonus_Event__1st_Floor.csv
    f2: ../measurements/real/berkeley_shake_table/Stiff_3_story__Bonus_Event__2nd_Floor.csv
    f3: ../measurements/real/berkeley_shake_table/Stiff_3_story__Bonus_Event__3rd_Floor.csv
  units: m/s2
  detrend: mean
  segment: {start_s: 2.0, duration_s: 19.0}
  warmup_s: 1.0
  # above the drift, below Nyquist (60 Hz) and high enough to keep the 38.9 Hz mode in band
  filter: {highpass_hz: 1.0, lowpass_hz: 50.0}
  channels:
    # the 1st_Floor file's sensor is mounted reversed: below the first mode, where every floor
    # moves with the table, its Acc_X correlates with the table's at -0.98
    f1.Acc_X: {sign: -1}
  # Separate sensor clocks: each floor is shifted onto the table's time base, the lag estimated
  # below the 8.1 Hz first mode (0.5-5 Hz: correlations 0.96-0.99; lags 34, 7 and 12 ms). In
  # the fit band the resonant phase would pull f1 and f3 to ~0.1 s (docs/real_data.md).
  align: {reference: table.Acc_X, max_lag_s: 0.5, filter: {highpass_hz: 0.5, lowpass_hz: 5.0}}
sensors:
  # NOTE the crossed mapping: the data say the files named 1st_Floor (device tag "secondfloor")
  # and 2nd_Floor ("thirdfloor") sat on levels 2 and 1. As named, (a) the first-mode shape
  # from the transfer functions is not monotonic (0.83, 0.44, 1 up the building), (b) the
  # 38.9 Hz shape changes sign once (-2.3, 1.6, 1), which no chain's third mode can (it has
  # two nodes), (c) the quasi-static gains fall from level 1 to 2 (1.20, 1.11, 1.23); crossed,
  # all three are what a shear building does. Fitted as named, the best waveform error is 0.625
  # with the third mode pushed to ~70 Hz (out of band); crossed: 0.502, modes 8.05/25.2/39.0.
  - {name: floor1_x, channel: f2.Acc_X, dof: floor1.x}
  - {name: floor2_x, channel: f1.Acc_X, dof: floor2.x}
  - {name: roof_x, channel: f3.Acc_X, dof: roof.x}
targets:
  metric: waveform
  error: relative_rms
calibrate:
  parameters:
    k1: {bounds: [3.0e2, 3.0e4], scale: log}
    k2: {bounds: [3.0e2, 3.0e4], scale: log}
    k3: {bounds: [3.0e2, 3.0e4], scale: log}
    modal_zeta: {bounds: [0.002, 0.2], scale: log}
  # The waveform objective is multimodal in (k1, k2, k3): 600 evaluations stop in a basin
  # with the third mode at 43 Hz (0.567); 1500 reach 0.502 (about 11 s here).
  optimizer: {name: auto, max_evals: 1500}
  seed: 1
