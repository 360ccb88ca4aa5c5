# [B]'s machine (docs/references.md) reproduced by calibration from its published figures alone:
# no log. Targets: [B]'s first three natural frequencies (17.44, 19.23, 21.39 Hz; no shapes are
# published, so they pair with the model's modes by frequency) and its transmission of vibration
# along the machine, as RMS ratios (axial shield / cutterhead 59.0 %, beam front / cutterhead
# 35.5 %, lateral at the shield 25.9 % (x) and 27.0 % (y)). Ratios and modes do not depend on
# the load level, so the load stays [A] table 4's at 5 mm/rev; [B]'s beam-front axial RMS
# (0.2411 g) and its overturning amplification at the shield (155.21 % / 130.11 %: the shield's
# rx / ry RMS relative to the cutterhead's, from the four rotation sensors below, which no
# target names) are compared after the fit, not targets (docs/templates.md).
# The model is tbm_main_drive as configs/tbm_main_drive.yaml ships it, with the mesh linear
# (no backlash, no mesh variation or errors): they change no structural RMS by more than
# 0.03 % (docs/templates.md, "The gear mesh in the responses") and the linear model takes the
# fast solver path.
# Parameters: those of [B]'s sensitivity study (cutterhead mass, ±20 %; k_adl1; k_hdl1 and
# k_vdl1; the thrust cylinders, 1e8 to 1e9 N/m), and the shield-rock contact: the lateral
# transmission at the shield falls from 79 % to [B]'s 26 % only through it (k_hdl1 alone
# reaches 50-64 %), from [D]'s lowest figure (5.49e8 N/m) up to the gripper's order (3e10).
# The load spectrum's shape ([B]: more at 20-30 and 50-60 Hz) is not calibrated: the generator
# draws a flat 0.2-80 Hz spectrum. What the seven numbers determine: fit.json identifiability.
name: b-field-machine
model:
  template: tbm_main_drive
  parameters:
    rpm: 5.0
    n_pinions: 8
    k_adl1: 3.02e9            # the template's defaults: the start of the search
    k_hdl1: 1.40e9
    k_vdl1: 1.40e9
    cutterhead.mass: 1.6e5
    backlash_m: 0.0           # linear mesh (see above)
    mesh_eps: 0.0
    mesh_error_pinion_m: 0.0
    mesh_error_ring_m: 0.0
    mesh_error_profile_m: 0.0
  dt: 0.005
  integrator: exact
  duration_s: 30.0
excitation:
  - {generator: cutterhead_loads, mode: statistical, penetration_mm: 5, rpm: 5, seed: 1}
sensors:
  - {name: cutterhead_x, dof: cutterhead.x}
  - {name: cutterhead_y, dof: cutterhead.y}
  - {name: cutterhead_axial, dof: cutterhead.z}
  - {name: shield_x, dof: shield.x}
  - {name: shield_y, dof: shield.y}
  - {name: shield_axial, dof: shield.z}
  - {name: beam_front_axial, dof: beam_front.z}
  # not targets: [B]'s overturning amplification at the shield (rotational RMS of shield.rx /
  # .ry relative to the cutterhead's, angular acceleration) is compared after the fit
  - {name: cutterhead_rx, dof: cutterhead.rx}
  - {name: cutterhead_ry, dof: cutterhead.ry}
  - {name: shield_rx, dof: shield.rx}
  - {name: shield_ry, dof: shield.ry}
targets:
  metric: rms
  error: relative_abs_sum
  units: g
  segment: {start_s: 5.0}     # leave out the load ramp
  modes:                      # [B]: horizontal overturning with lateral translation
    - {frequency_hz: 17.44, label: "[B] mode 1"}
    - {frequency_hz: 19.23, label: "[B] mode 2"}
    - {frequency_hz: 21.39, label: "[B] mode 3"}
  ratios:                     # [B]'s transmission along the machine
    - {sensor: shield_axial, reference: cutterhead_axial, value: 0.590}
    - {sensor: beam_front_axial, reference: cutterhead_axial, value: 0.355}
    - {sensor: shield_x, reference: cutterhead_x, value: 0.259}
    - {sensor: shield_y, reference: cutterhead_y, value: 0.270}
calibrate:
  parameters:
    cutterhead.mass: {bounds: [1.28e5, 1.92e5]}                 # [B]: ±20 %
    k_adl1: {bounds: [3.0e8, 3.0e10], scale: log}              # shield ↔ beam front axial
    k_hdl1: {bounds: [1.4e8, 1.4e10], scale: log}              # shield ↔ beam front lateral
    k_vdl1: {bounds: [1.4e8, 1.4e10], scale: log}              # shield ↔ beam front vertical
    k_cyl: {bounds: [1.0e8, 1.0e9], scale: log}                # thrust cylinder, per side ([B])
    k_shield_rock: {bounds: [5.49e8, 3.0e10], scale: log}      # shield ↔ rock, x and y
  optimizer: {name: auto, max_evals: 1500}
  seed: 1
