# Mechanical vs electrical energy, with and without regeneration, lifting and lowering:
# the prototype with geared DC motors (capaman_prototype_motors.yaml), complete model.
# Points 0-3 lift the platform (start -> end of the problem), points 4-7 lower it back.
# In each half: the plan for the mechanical |tau alpha'| work (the paper's kind of E), then
# the plans for the electrical energy from the supply with the braking energy burnt,
# 60 % and 100 % returned. summary.md compares every plan by its net supply energy
# E_supply, whatever its objective counted, and by how far its crank angles are from the
# first plan's.
name: motors_energy
problem: ../capaman_prototype_motors.yaml
model: complete
combine: zip
vary:
  objective.energy: [absolute, electrical, electrical, electrical, absolute, electrical, electrical, electrical]
  actuators.regeneration: [none, none, 0.6, 1.0, none, none, 0.6, 1.0]
  trajectory.start_deg: [[70, 60, 85], [70, 60, 85], [70, 60, 85], [70, 60, 85],
                         [85, 75, 95], [85, 75, 95], [85, 75, 95], [85, 75, 95]]
  trajectory.end_deg: [[85, 75, 95], [85, 75, 95], [85, 75, 95], [85, 75, 95],
                       [70, 60, 85], [70, 60, 85], [70, 60, 85], [70, 60, 85]]
# each point normalised by its own initial trajectory's E0: the energy modes differ in scale
reference: per-point
block: 4
