# The whole trade-off between energy, time and jerk: every weight vector on the simplex
# with step 0.1 (66 points), prototype, simplified model.
name: weights_simplex
problem: ../capaman_prototype.yaml
model: simplified
vary:
  objective.weights: {simplex: 0.1}
