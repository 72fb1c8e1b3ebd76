# Mechanical vs electrical energy, with and without regeneration: the prototype with
# geared DC motors (capaman_prototype_motors.yaml), complete model. Point 0 minimises the
# mechanical |tau alpha'| work (the paper's kind of E), point 1 its motoring part only,
# points 2-4 the electrical energy from the supply with the braking energy burnt,
# 60 % and 100 % returned. table.csv shows, for every plan, E as its objective counts it
# and the net supply energy E_supply of the same plan, so the plans compare.
name: motors_energy
problem: ../capaman_prototype_motors.yaml
model: complete
combine: zip
vary:
  objective.energy: [absolute, positive, electrical, electrical, electrical]
  actuators.regeneration: [none, none, none, 0.6, 1.0]
# each point normalised by its own initial trajectory's E0: the energy modes differ in scale
reference: per-point
block: 5
