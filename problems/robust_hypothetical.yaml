# Robust hypothetical manipulator: the paper's Application 2.
# Values from the paper are marked (paper); every other value is an assumption.
name: robust_hypothetical
geometry: {a: 0.800, b: 0.400, h: 0.600, r_p: 0.500, r_b: 0.500, stroke: [-0.100, 0.100]}  # m (paper, Table 4)
masses: {platform: 10.0, crank: 0.60, coupler: 1.0, bar: 1.0}   # kg (paper); crank = each of b_i, d_i (assumption: m_d = m_b)
# platform_inertia: omitted -> thin uniform triangular plate, M r_p^2 (1/8, 1/8, 1/4) (assumption)
gravity: 9.81                          # m/s^2
trajectory:
  control_points: 10                   # assumption, as for the prototype (4 free per angle)
  boundary: acceleration               # v = a = 0 at both ends (the default); the paper's is velocity
  degree: 3
  # Assumption: only ~41 % of the paper's angle box keeps |s_i| <= 100 mm on this
  # machine (docs/model.md), so start/end are chosen inside the stroke-feasible region:
  # strokes stay within [-68, 31] mm along the initial path. Leg 2 travels 18 deg:
  # J0 = 1018 rad/s^3 (paper: 1059).
  start_deg: [75.0, 70.0, 85.0]
  end_deg: [88.0, 88.0, 90.0]
  initial_time: 0.3                    # T0, s (paper)
limits:
  alpha_deg: [[60, 90], [50, 120], [80, 100]]   # deg (paper)
  time: [0.1, 0.5]                              # s (paper)
  # Assumption: no limits in the paper. +-250 N m is about 5x the initial peak
  # (complete model, 53 N m on leg 2).
  torque: [-250.0, 250.0]                       # N m, every leg
objective:
  weights: [0.3, 0.3, 0.4]             # K1, K2, K3 (paper)
  energy: absolute
transcription:
  nodes_per_span: 5
