# How a payload on the platform and the travel-time bound change the optimum
# (robust machine, complete model, the paper's weights).
name: payload_and_time
problem: ../robust_hypothetical.yaml
model: complete
vary:
  masses.payload: {range: [0.0, 10.0, 5]}     # kg
  limits.time.1: [0.3, 0.4, 0.5]              # s
block: 3
