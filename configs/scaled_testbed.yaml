# The scaled test-bed calibration of [A] (docs/references.md): its four published acceleration
# RMS values (in g) are the targets, its four stiffnesses (four-point totals for the axial
# flanges) are calibrated within its bounds. The reduced template stands in for the test bed.
# [A] excites the test bed with two hydraulic actuators striking the cutterhead, one axial and
# one horizontal, with amplitudes it does not publish: the actuator_impacts generator models
# them, and each actuator's peak force is calibrated with the stiffnesses (impact_axial_kn,
# impact_horizontal_kn). The impact rate, pulse length and spread are assumptions (not
# published); see README ("The scaled test bed") for what this comparison shows.
name: scaled-testbed
model:
  template: tbm_reduced
  parameters: {modal_zeta: 0.02}
  dt: 0.0005                         # resolves the 1 ms impacts ([A]: 0.005 s, see README)
  duration_s: 25.0
excitation:
  - generator: actuator_impacts
    seed: 1
    rate_hz: 2.0                     # impacts per second per actuator (Poisson arrivals)
    duration_s: 0.001                # half-sine pulse: a sharp (metal-on-metal) impact
    spread: 0.5                      # each peak: level x uniform(0.5, 1.5)
    axial_kn: 8000.0                 # axial actuator peak force (calibrated)
    horizontal_kn: 10000.0           # horizontal actuator peak force (calibrated)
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
    impact_axial_kn: {bounds: [100.0, 1.0e5], scale: log}        # axial actuator peak, kN
    impact_horizontal_kn: {bounds: [100.0, 1.0e5], scale: log}   # horizontal actuator peak, kN
  optimizer: {name: auto, max_evals: 2000}
  seed: 1
