# The reduced template (cutterhead, shield, main beam front and middle, gripper; 20 DOFs)
# driven by cutter-level CSM loads: 55 cutters, class II rock (UCS 100 MPa), 5 mm/rev, 5 rpm.
# It has no drive train, so the generator loads no torque and no motors. Linear and
# classically damped (modal_zeta), so it takes the fast solver path.
name: tbm_reduced
model:
  template: tbm_reduced
  parameters:
    k_adl1: 3.02e9
    k_hdl1: 1.40e9
    k_al1l2: 2.9e9
    k_hl1l2: 1.44e9
    modal_zeta: 0.02
  dt: 0.005
  integrator: exact        # converged at dt 5 ms; newmark (+ newmark: {beta, gamma}) is [A]'s scheme
  duration_s: 30.0
excitation:
  - generator: cutterhead_loads
    mode: cutters
    penetration_mm: 5
    rpm: 5
    seed: 1
    rock: {ucs_mpa: 100, tensile_mpa: 8}
    components: [x, y, z, rx, ry]
    motors: 0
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
