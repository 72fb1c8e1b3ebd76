# Solve once, execute many: the simplified model's plan for the prototype, executed in
# MuJoCo on the complete mechanism (every body, as the robot is) under computed torque, for
# three closed-loop bandwidths and a payload the plan did not know of (docs/studies.md).
# The six points share one plan: they differ only in execution.* keys.
name: execution_gains
problem: ../capaman_prototype.yaml
model: simplified
vary:
  execution.bandwidth: [5.0, 10.0, 20.0]          # Hz: Kp = M_ii w^2, Kd = 2 zeta M_ii w
  execution.perturb.masses.payload: [0.0, 0.5]    # kg on the simulated platform; the plan's is 0
execution:                                        # fixed settings of every execution
  control: computed-torque
  mechanism: complete
  settle: 0.2                                     # s held at the end pose after the motion
