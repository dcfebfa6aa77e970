# Named robot configurations of the constrained joint-space planner (b2p2_planning).
# q = [q1, ..., q2n]: odd entries angles (rad), even entries lengths (unit of base_length).
# track: [L_min, L_max] on the perimeter of the convex hull of the wheel centres, the 2πR of
# the wheels dropped (thesis 4.14). epsilon: default paving precision (relative box width,
# a power of 1/2 is exact). Angle strings may use "pi".
robots:
  # B2P2 itself, derived at load time from b2p2_description/config/b2p2.yaml
  # (q1 = θ, q2 = L2 + l, B = L1, band = belt [min_length, max_length] − 2πr). Joint values in
  # requests and trajectories are the robot's joints (front_joint θ, rad; elongation_joint l, m).
  b2p2:
    from_description: true
    epsilon: 0.00390625           # 1/256
  # Thesis Fig. 4.21 a): two components. B is not in the thesis; 9.75 reproduces the figure (SPEC §4).
  thesis_1stage:
    stages: 1
    base_length: 9.75
    lower: [-pi/2, 16]
    upper: [pi/2, 20]
    track: [49, 50]
    epsilon: 0.00390625
  # Thesis Fig. 4.21 b): one component, joined through the flat posture L = 2 (B + q2).
  thesis_1stage_joined:
    stages: 1
    base_length: 9.75
    lower: [-pi/2, 15]
    upper: [pi/2, 20]
    track: [49, 50]
    epsilon: 0.00390625
  # Thesis §4.5 (4.34, 4.35): B is not given; chosen B = 12.5: with B = 10 the H123 region (wheel 4 inside
  # the triangle 1-2-3, Fig. 4.23) is a sliver of one box at 1/64, B = 15 shrinks the main component
  # (see b2p2_planning/doc/planner.md).
  thesis_2stage:
    stages: 2
    base_length: 12.5
    lower: [-pi, 5, -pi, 5]
    upper: [pi, 20, pi, 20]
    track: [59, 62]
    epsilon: 0.015625             # 1/64: about 3.5 s the first time, then read from the cache
