# The scaled test-bed calibration of [A] (docs/references.md): its four published acceleration
# RMS values (in g) are the targets, its four stiffnesses (four-point totals for the axial
# flanges) are calibrated within its bounds. The reduced template stands in for the test bed
# and the statistical cutterhead loads ([A] table 4 at 5 mm/rev) for its excitation, which [A]
# does not publish; see README ("The scaled test bed") for what this comparison shows.
name: scaled-testbed
model:
  template: tbm_reduced
  parameters: {modal_zeta: 0.02}
  dt: 0.005
  duration_s: 25.0
excitation:
  - generator: cutterhead_loads
    mode: statistical
    penetration_mm: 5
    rpm: 5
    seed: 1
    components: [x, y, z, rx, ry]
    motors: 0
sensors:
  - {name: cutterhead_horizontal, dof: cutterhead.x}
  - {name: cutterhead_axial, dof: cutterhead.z}
  - {name: beam_front_horizontal, dof: beam_front.x}
  - {name: beam_front_axial, dof: beam_front.z}
targets:
  metric: rms
  error: relative_abs_sum            # [A] eq. 8
  units: g
  segment: {start_s: 5.0}            # leave out the start-up transient
  rms: {cutterhead_horizontal: 0.2410, cutterhead_axial: 0.3533,
        beam_front_horizontal: 0.1301, beam_front_axial: 0.2162}
calibrate:
  parameters:
    k_adl1: {bounds: [3.0e9, 2.0e10], scale: log}    # shield ↔ beam front, axial, 4-point total
    k_hdl1: {bounds: [3.0e8, 2.5e9], scale: log}     # shield ↔ beam front, lateral
    k_al1l2: {bounds: [3.0e9, 2.0e10], scale: log}   # beam front ↔ middle, axial, 4-point total
    k_hl1l2: {bounds: [2.0e8, 7.0e9], scale: log}    # beam front ↔ middle, lateral
    load_scale: {bounds: [0.2, 2.0], scale: log}     # the test bed's load level is unknown
  optimizer: {name: auto, max_evals: 2000}
  seed: 1
