# The pick-and-place cycle of pick_and_place.yaml, for parts of 0 to 1 kg: one plan that
# holds on every payload (robust planning over machine scenarios, docs/problem-files.md).
# Machine and task as pick_and_place.yaml (paper, and the assumptions said there); the
# nominal part is 0.2 kg. Assumption: smaller drives, +-0.85 N m at every crank, enough to
# hold the heaviest part at rest (0.806 N m on leg 2 at the place pose), not enough for the
# nominal plan to carry it (0.924 N m). `python -m capaman_nlp solve` on this file and on
# its nominal problem (`scenarios` removed) shows the difference.
name: pick_and_place_payloads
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
  torque: [-0.85, 0.85]                         # N m, every leg (assumption, see above)
objective:
  weights: [0.3, 0.3, 0.4]             # K1 energy, K2 time, K3 jerk (paper)
  energy: absolute
transcription:
  nodes_per_span: 5
scenarios:                             # the two ends of the payload range; the nominal (0.2 kg) is always one
  ranges: {masses.payload: [0.0, 1.0]} # kg
