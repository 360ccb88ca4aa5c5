# Real data: the Berkeley mini shake table, stiff 1-story model, El Centro trial 1.
# The logs are in this repository: measurements/real/berkeley_shake_table/ (copied from
# the public source under its BSD 2-Clause licence; README.md and LICENSE.txt beside them).
#
# One floor mass on one shear story over the moving table: base excitation from the table's
# Xsens Acc_X, the top sensor's Acc_X compared sample by sample (absolute acceleration, which is
# what an accelerometer on the floor measures). Facts from the data's README: floor block with
# sensor 0.124 kg plus half of two 6 in steel walls (0.00924 kg/in) = 0.179 kg lumped.
name: berkeley-one-story
model:
  bodies:
    - {name: floor, mass: 0.179, dofs: [x]}
  springs:
    # start 25 % below the stiffness the README's 21.9 Hz implies (m (2π 21.9)² = 3.39e3 N/m)
    - {name: k_story, between: [floor.x, ground], k: 2.5e3}
  damping: {modal_zeta: 0.02}
  # The Xsens step is 8333 us (120.0048 Hz); the model steps 10x finer (the table
  # acceleration is upsampled onto it, the output resampled back). At the data's own step the
  # trapezoidal rule would lower 22 Hz by ~9 %.
  dt: 8.333e-4
excitation:
  # bandlimited: the sensor filters before sampling, so the table's motion between samples is
  # the band-limited reconstruction; linear interpolation would keep only sinc²(f/120 Hz) of it
  # (0.89 at 22 Hz)
  - {base: x, channel: table.Acc_X, interpolate: bandlimited}
measurement:
  file:
    table: ../measurements/real/berkeley_shake_table/Stiff_1_story__El_Centro_Trial_1__Ground_Floor.csv
    top: ../measurements/real/berkeley_shake_table/Stiff_1_story__El_Centro_Trial_1__Top_Floor.csv
  units: m/s2
  detrend: mean                  # Acc_X carries a small tilt/gravity offset on each sensor
  segment: {start_s: 2.0, duration_s: 18.0}
  warmup_s: 1.0
  # the compared band: above the drift, below Nyquist (60 Hz) with room for the 4th-order edge
  filter: {highpass_hz: 1.0, lowpass_hz: 45.0}
  # Separate sensor clocks: the top floor is shifted onto the table's time base. The lag is
  # estimated well below the 22 Hz mode, where the floor moves with the table (correlation
  # 0.96, lag 14.8 ms); correlated in the fit band, the resonant phase pulls it to 24.4 ms and
  # the fitted waveform error doubles (docs/real_data.md).
  align: {reference: table.Acc_X, max_lag_s: 0.5, filter: {highpass_hz: 0.5, lowpass_hz: 10.0}}
sensors:
  - {name: top_x, channel: top.Acc_X, dof: floor.x}
targets:
  metric: waveform
  error: relative_rms
calibrate:
  parameters:
    k_story: {bounds: [3.0e2, 3.0e4], scale: log}    # 6.5 .. 65 Hz
    modal_zeta: {bounds: [0.002, 0.2], scale: log}
  optimizer: {name: auto, max_evals: 300}
  seed: 1
