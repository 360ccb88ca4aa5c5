# A two-mass oscillator driven by a harmonic force: the smallest config that runs.
name: two-mass
model:
  bodies:
    - {name: base_frame, mass: 100.0, dofs: [x]}
    - {name: head, mass: 50.0, dofs: [x]}
  springs:
    - {name: k_ground, between: [base_frame.x, ground], k: 4.0e6}
    - {name: k_link, between: [base_frame.x, head.x], k: 1.0e6}
  damping: {modal_zeta: 0.02}
  dt: 0.001
  duration_s: 5.0
excitation:
  - {dof: head.x, sine: {amplitude: 100.0, frequency_hz: 12.0}}
sensors:
  - {name: head_x, dof: head.x}
  - {name: frame_x, dof: base_frame.x}
