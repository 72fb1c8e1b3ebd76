# A pick-and-place cycle on the CaPaMan prototype (the paper's Application 1 machine):
# rest at the pick pose, lift, fly over to the place point (given as a point of the
# platform centre, in metres) and rest there while the part is released, then come back
# to the pick pose, again and again. Machine data as capaman_prototype.yaml (paper); the
# task itself is an assumption, a small cell motion inside the paper's crank box.
name: pick_and_place
geometry: {a: 0.200, b: 0.080, h: 0.116, r_p: 0.1095, r_b: 0.1095, stroke: [-0.050, 0.050]}  # m (paper, Table 1)
masses: {platform: 2.912, crank: 0.103, coupler: 0.547, bar: 0.100, payload: 0.2}   # kg (paper); payload 0.2 kg: the part (assumption)
gravity: 9.81
trajectory:
  control_points: 8                    # per segment: 3 fixed at each end, 2 free per leg
  boundary: acceleration               # v = a = 0 at every stop
  degree: 3
  start_deg: [70.0, 60.0, 85.0]        # the pick pose (rest)
  waypoints:
    - alpha_deg: [80.0, 72.0, 92.0]    # lift: flown through, rate and acceleration continuous
    - platform_m: [-0.0136, 0.0005, 0.1954]   # place: P of the platform centre [m], inverse kinematics
      stop: true
      dwell_s: 0.2                     # s at rest to release the part (assumption)
      time_s: [0.0, 0.5]               # arrive within 0.5 s of the start
  cycle: true                          # back to the pick pose; one cycle = these three segments
  initial_time: 0.9                    # s of motion in the initial task, split by crank distance
limits:
  alpha_deg: [[60, 90], [50, 120], [80, 100]]   # deg (paper, eq. 16)
  time: [0.3, 3.0]                              # s, the whole cycle, dwell included
  torque: [-5.0, 5.0]                           # N m (as capaman_prototype.yaml)
objective:
  weights: [0.3, 0.3, 0.4]             # K1 energy, K2 time, K3 jerk (paper)
  energy: absolute
transcription:
  nodes_per_span: 5
