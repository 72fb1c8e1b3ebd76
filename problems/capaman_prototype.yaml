# CaPaMan prototype built at LARM, Cassino: the paper's Application 1.
# Values from the paper are marked (paper); every other value is an assumption made
# here because the paper does not give it, and says why.
name: capaman_prototype
geometry: {a: 0.200, b: 0.080, h: 0.116, r_p: 0.1095, r_b: 0.1095, stroke: [-0.050, 0.050]}  # m (paper, Table 1)
masses: {platform: 2.912, crank: 0.103, coupler: 0.547, bar: 0.100}   # kg (paper); crank = each of b_i, d_i (assumption: m_d = m_b)
# platform_inertia: omitted -> thin uniform triangular plate, M r_p^2 (1/8, 1/8, 1/4) (assumption)
gravity: 9.81                          # m/s^2
trajectory:
  control_points: 10                   # assumption: 10 per angle = 4 free after the smooth ends (3 fixed each end)
  boundary: acceleration               # v = a = 0 at both ends (the default); the paper's is velocity (v = 0 only)
  degree: 3                            # cubic (paper)
  # Assumption: start/end not given. Chosen inside the paper's angle box, strokes
  # within 23 mm along the initial path, leg 2 moving most (as Table 7 suggests). The
  # 15 deg travel of leg 2 gives J0 = 848 rad/s^3 on the paper's initial trajectory (8 points, v = 0 ends; 665 with these 10 and smooth ends),
  # close to the paper's 826-827 rad/s^3.
  start_deg: [70.0, 60.0, 85.0]
  end_deg: [85.0, 75.0, 95.0]
  initial_time: 0.3                    # T0, s (paper)
limits:
  alpha_deg: [[60, 90], [50, 120], [80, 100]]   # deg (paper, eq. 16)
  time: [0.1, 0.5]                              # s (paper)
  # Assumption: the paper gives no torque limits. +-5 N m is about 5x the peak
  # torque of the initial trajectory (complete model, 0.99 N m on leg 2), within reach
  # of a small geared DC motor; it binds only for very fast motions.
  torque: [-5.0, 5.0]                           # N m, every leg
objective:
  weights: [0.3, 0.3, 0.4]             # K1 energy, K2 time, K3 jerk (paper)
  energy: absolute                     # integral of sum |tau_i alpha_i'| dt (docs/model.md; the paper's eq. 17 is trajectory-independent)
transcription:
  nodes_per_span: 5                    # Gauss-Legendre nodes on each of the 5 knot spans
