# Minimum-time planning on the CaPaMan prototype: weights (0, 1, 0) minimise Tt alone,
# under the kinematic limits every motion planner has (the same problem Ruckig solves:
# see benchmarks/bench_min_time.py) and the actuator torque limits (toppra's problem).
# Rest to rest with smooth ends (v = a = 0), 20 control points per crank angle.
name: min_time
geometry: {a: 0.200, b: 0.080, h: 0.116, r_p: 0.1095, r_b: 0.1095, stroke: [-0.050, 0.050]}   # m (paper, Table 1)
masses: {platform: 2.912, crank: 0.103, coupler: 0.547, bar: 0.100}   # kg (paper)
gravity: 9.81                          # m/s^2
trajectory:
  control_points: 20                   # 14 free per angle after the smooth ends
  boundary: acceleration               # v = a = 0 at both ends
  degree: 3
  start_deg: [70.0, 60.0, 85.0]        # as problems/capaman_prototype.yaml
  end_deg: [85.0, 75.0, 95.0]
  initial_time: 0.3                    # s: the initial guess's duration (and T0)
limits:
  alpha_deg: [[60.0, 90.0], [50.0, 120.0], [80.0, 100.0]]   # deg (paper)
  time: [0.05, 0.5]                    # s
  torque: [-5.0, 5.0]                  # N m (assumption, as the prototype file)
  velocity: 1.5                        # rad/s, every leg (assumption: a small geared motor)
  acceleration: 25.0                   # rad/s^2
  jerk: 600.0                          # rad/s^3
objective:
  weights: [0.0, 1.0, 0.0]             # time only
