# The price of robustness: one pick-and-place plan for parts of 0 kg up to a heaviest part
# that grows from the nominal 0.2 kg to 1 kg, set beside the plan for the nominal part
# alone (compare: nominal), which is checked on the same payloads. On +-0.85 N m drives the
# nominal plan breaks leg 2's torque limit once the heaviest part is heavy enough; the
# robust plan holds it, and pays for it in f* and in cycle time (docs/robust.md).
name: robust_payload
problem: ../pick_and_place_payloads.yaml
model: complete
vary:
  scenarios.ranges.masses.payload.1: [0.2, 0.4, 0.6, 0.8, 1.0]   # kg, the heaviest part
compare: nominal
block: 5
