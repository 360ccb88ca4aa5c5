# Reference machine of [A] (sources: docs/references.md), its table 3: 8.53 m head, 174/14
# teeth, module 22 mm, 20°, internal mesh, reducer 1:22, eight drive units; boring class II
# rock at 5 mm/rev, 5 rpm, with [A]'s calibrated stiffnesses. Loads: [A] table 4 levels at
# 5 mm/rev (statistical mode).
# Every parameter and its source or engineering estimate: docs/templates.md.
name: tbm_main_drive
model:
  template: tbm_main_drive
  parameters:
    rpm: 5.0                 # keep equal to the excitation's rpm (mesh frequency 14.5 Hz)
    n_pinions: 8
    k_adl1: 3.02e9           # shield ↔ beam front axial, total of four points (4 × 7.55e8)
    k_hdl1: 1.40e9           # shield ↔ beam front lateral
    k_al1l2: 2.9e9           # beam front ↔ middle axial, total of four points (4 × 7.25e8)
    k_hl1l2: 1.44e9          # beam front ↔ middle lateral
    cylinder_bore_m: 0.5     # [D]'s thrust cylinder; k_cyl = β·A/(L + x)
    cylinder_stroke_m: 1.0
    cutterhead.mass: 1.6e5
  dt: 0.005
  integrator: exact        # converged at dt 5 ms; newmark (+ newmark: {beta, gamma}) is [A]'s scheme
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
  - {name: beam_front_x, dof: beam_front.x}
  - {name: beam_front_y, dof: beam_front.y}
  - {name: beam_front_axial, dof: beam_front.z}
  # Drive train ([A] fig. 8), quantity displacement: m for translations, rad for rotations
  # (no log channel: simulated only). Pinion 1 sits at azimuth 22.5° (pinion_azimuth_offset_deg):
  # its radial displacement in its bearings is (cos 22.5°, sin 22.5°)·(u_pinion − u_shield).
  - name: pinion_1_radial
    quantity: displacement
    gauge: {pinion_1.x: 0.9238795, pinion_1.y: 0.3826834,
            shield.x: -0.9238795, shield.y: -0.3826834}
  - {name: pinion_1_torsion, dof: pinion_1.rz, quantity: displacement}
  - {name: ring_torsion, dof: ring.rz, quantity: displacement}
  - {name: cutterhead_torsion, dof: cutterhead.rz, quantity: displacement}
