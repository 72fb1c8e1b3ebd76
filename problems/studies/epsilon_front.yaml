# Epsilon-constraint Pareto front (catches non-convex parts a weighted sum misses):
# minimise E subject to J <= jerk and Tt <= time, prototype, complete model.
name: epsilon_front
problem: ../capaman_prototype.yaml
model: complete
mode: epsilon
epsilon:
  jerk: [60, 100, 150, 250, 400]      # rad/s^3
  time: [0.2, 0.3, 0.4, 0.5]          # s
block: 4
