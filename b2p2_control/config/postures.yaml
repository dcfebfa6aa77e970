# Named postures of B2P2's front part, reached through the planner (plan_path, robot b2p2) in
# relaxed mode: teleop's posture buttons and anything else that asks for one by name.
# theta: front_joint, rad (> 0 lifts the front part); elongation: elongation_joint, m, or
# "tensioned": the elongation that keeps the track at its nominal length at that theta.
postures:
  flat:                # front part in line with the chassis: the longest footprint
    theta: 0.0
    elongation: tensioned
  stair_approach:      # front part raised to meet a nosing (thesis Fig. 5.3: the approach phase)
    theta: 0.6
    elongation: tensioned
  stowed:              # front part folded up over the chassis: the shortest footprint, to carry
    theta: 1.2
    elongation: tensioned
