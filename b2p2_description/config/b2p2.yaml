# B2P2 robot description: the one source of truth for every model in this project.
#
# Read by the core library (b2p2_core.robot.load_robot), by the URDF generator
# (b2p2_core.description, which writes ../urdf/b2p2.urdf) and by every node.
# SI units throughout: metres, kilograms, radians, seconds.
#
# Frames (REP 103): x forward, y left, z up. The chassis frame `base_link` sits on the
# rear axle (axle 1), which is also the origin of the thesis frame R6; axle 2 (the
# front-part hinge) is at +L1 along x, axle 3 at axle 2 + (L2 + l)(cos θ, 0, sin θ).
#
# Angle conventions (thesis §3.2.1, Table 3.2, checked by composing the DH table):
#   θ > 0 lifts the front part (rotation from the chassis x axis towards z), θ = 0 is
#   the front part in line with the chassis. The chassis inclination β and the front
#   inclination γ of chapter 5 are nose-up positive, so β = γ − θ (5.5). They are the
#   NEGATIVE of the REP 103 pitch (a rotation about +y pitches the nose down); every
#   standard message (sensor_msgs/Imu, JointState) keeps REP 103, our own fields say
#   "inclination" when they carry the nose-up angle.
#
# Each value states where it comes from: "thesis <section>" or "chosen: <why>".

name: b2p2

geometry:
  pulley_radius: 0.06            # thesis Table 2.1: wheel diameter 0.12 m
  # L1: distance axle 1 - axle 2. thesis Table 3.2 (d7 = L1, the length of solid 1)
  # and B.3 (solid 1 length 0.32 m).
  axle_1_2: 0.32
  # L2: minimum distance axle 2 - axle 3 (thesis §3.1.1.3, Table 3.2 r8 = L2 + l);
  # B.3 solid 2 length 0.23 m.
  axle_2_3_min: 0.23
  # Overall size: the thesis gives 80x45 cm (§3.1.1.1), 55x37x12 cm (Table 2.1) and
  # 0.60 m x 0.37 m (B.3). chosen: width 0.37 m (Table 2.1 and B.3 agree), height of
  # the chassis body 0.12 m (Table 2.1, the pulley diameter); the length follows from
  # the axles: 0.32 + 0.23 + l + 2 r = 0.67 m (l = 0) to 0.87 m (l = 0.20), which
  # brackets the 80 cm of §3.1.1.1.
  width: 0.37
  body_height: 0.12
  track_width: 0.06              # chosen: a 6 cm track belt, typical for this size
  # Lateral distance between the two track centre lines: width - track_width.
  track_gauge: 0.31

track:
  # K, nominal track length (3.1). The thesis does not give it. chosen: K such that the
  # tensioned law gives l = f(0) = 0.10 m, the middle of the lead-screw travel, so that
  # relaxed mode can slacken the track at every θ and the tensioned mode covers
  # |θ| <= 86.8 deg (f reaches 0.20 m there). K = D + 2 L1 + 2 (L2 + 0.10).
  nominal_length: 1.6769911184307752
  # D: wheel circumference 2 π r (3.1).
  wheel_circumference: 0.37699111843077515
  # The hull perimeter (pulley-centre triangle + D) must stay in [min_length, max_length].
  # chosen: the belt stretches 5 mm before it is over-stretched (0.3 % of K, a stiff
  # reinforced rubber belt); it can take 8 cm of slack (≈ 5 %) before it leaves the
  # pulleys' guides. Relaxed mode lives in [min_length, nominal_length].
  min_length: 1.5969911184307752
  max_length: 1.6819911184307752

joints:
  front:                          # θ, the front-part revolute joint at axle 2
    name: front_joint
    # chosen: ±1.5 rad (86 deg), inside the ±86.8 deg over which the tensioned law keeps
    # l <= 0.20 m, and the ±π/2 the controller of §5 can ask for is saturated to it
    # ("saturation de la commande θ", §3.1.1.3).
    lower: -1.5
    upper: 1.5
    velocity: 1.0                 # rad/s, chosen: a geared DC motor, 1 rad/s at the hinge
    effort: 80.0                  # N m, chosen: lifts the whole robot on the front part
  elongation:                     # l, the lead-screw prismatic joint
    name: elongation_joint
    lower: 0.0                    # thesis §3.1.1.3: l from 0 to 20 cm
    upper: 0.20
    velocity: 0.05                # m/s, chosen: a lead screw, 4 s for the full travel
    effort: 300.0                 # N, chosen
  tracks:
    left: left_track_joint
    right: right_track_joint
    max_speed: 1.5                # m/s, thesis §3.1.1 (max speed 1.5 m/s)

# Inertial data: thesis Appendix B.3 (SolidWorks 2007), kg, kg m^2, m.
# The thesis gives each centre of gravity in a DH frame: R6 (solid 1), R7 (solid 2), R8
# (solid 3). Composing Table 3.2 at θ = 0 gives, in REP 103 robot axes:
#   R6 at axle 1: x6 forward, y6 up, z6 right   -> link (x, y, z) = ( x6, -z6, y6)
#   R7 at axle 2: x7 up, y7 backward, z7 right  -> link (x, y, z) = (-y7, -z7, x7)
#   R8:           x8 up, y8 right, z8 forward   -> link (x, y, z) = ( z8, -y8, x8)
# so y6 is up: the chassis CoG is 3.5 cm above the axle line, and R7's -0.104 m on y7 is
# 0.104 m forward along the front part (both physical).
# Solid 3: the DH origin of R8 would be axle 3, which puts the CoG (z8 = 0.15268) 15 cm
# beyond the front pulley, outside the robot. chosen: read it from the rear end of
# solid 3 (the lead-screw nut, at axle 2 + l), i.e. 0.077 m behind axle 3 (solid 3 is
# 0.226 m long, its pulley end the heavier). The URDF's extension_link frame sits at
# axle 2 + l on the front part, so its pulley (axle 3) is at x = L2 in that frame.
# Inertia tensors are about each CoG, expressed in the link axes with the permutation
# and sign changes above (I_link[a][b] = s_a s_b I_DH[perm a][perm b]).
masses:
  chassis: 6.356067               # thesis B.3 solid 1
  front: 0.897066                 # thesis B.3 solid 2
  extension: 1.06215              # thesis B.3 solid 3
  total: 8.315283                 # sum; the thesis text says "8 kg"
centres_of_gravity:               # in each link's URDF frame, m
  chassis: [0.160894, 0.002784, 0.034997]
  front: [0.104083, -0.014127, -0.000723]
  extension: [0.15268, 0.00001, 0.00009]
inertias:                         # [ixx, ixy, ixz, iyy, iyz, izz] about the CoG, link axes
  # R6 -> link: x = x6, y = -z6, z = y6. I6 = [[.128728,-.033872,.002259],[.,.363749,.001158],[.,.,.283586]]
  chassis: [0.128728, -0.002259, -0.033872, 0.283586, -0.001158, 0.363749]
  # R7 -> link: x = -y7, y = -z7, z = x7. I7 = [[.016485,-.000107,.000002],[.,.003941,.001773],[.,.,.012863]]
  front: [0.003941, 0.001773, 0.000107, 0.012863, -0.000002, 0.016485]
  # R8 -> link: x = z8, y = -y8, z = x8. I8 = diag(.05229,.02964,.02523), ixz8 = -.00002
  extension: [0.02523, 0.0, -0.00002, 0.02964, 0.0, 0.05229]

# Model calibration: what the simulators need and the thesis does not give. NOT the robot's
# data (the URDF keeps the B.3 values above); one value, read by both simulators (pybullet:
# b2p2_sim mass model "calibrated"; the quasi-static stair simulator: b2p2_core.climbing).
model_calibration:
  # m, chassis (base_link) axes, added to the S1 CoG. With the B.3 CoG (mid-chassis, 3.5 cm
  # above the axle line) neither simulator gets the robot over a 0.20 m riser (the CoG cannot
  # pass a 0.20 m nosing while pulley 1 is still below), yet the real B2P2 climbed
  # 10 x (0.20 x 0.25) and clears 0.35 m steps. +10 cm forward, 3 cm down is what a battery
  # pack mounted low at the front would do; it is the value the pybullet model was validated
  # with (b2p2_sim/doc/simulator.md) and the quasi-static model uses the same.
  chassis_cog_offset: [0.10, 0.0, -0.03]
  # m, deepest a nosing presses into the slack belly span (axles 1-2) in relaxed mode (thesis
  # §3.1.2.1: the slack track "hugs the obstacle" and lowers the CoG): the belt's slack puts the
  # nosing on an ellipse whose foci are the tangent points (the climber's 1 cm of slack allows
  # 4 cm at mid-span), capped here, tapering to 0 over belly_hug_taper toward each pulley. With
  # it the scripted climb in pybullet clears single curbs up to 0.24 m at every speed, where the
  # taut (rigid) belly tips over at 0.22 m (`./b2p2 bench sim --iterations --risers`), and the
  # shipped climber the grid's 0.25 m rises; the quasi-static model uses the same law.
  belly_hug_depth: 0.04
  belly_hug_taper: 0.10
  # rad (68 deg), the steepest track tangent along which the belt hauls the robot: grousers
  # hook stair nosings. The thesis grid's steepest stairs are 59 deg (0.25 x 0.15), 53 and
  # 51 deg; pybullet takes the belt's friction coefficient as tan of it (2.48): at μ = 1.5 the
  # robot stalls, tracks slipping, on the 53 and 51 deg stairs of the grid.
  max_climb_angle: 1.1868238913561442

sensors:
  # Mounting poses (parent frame, xyz in m, rpy in rad). chosen where the thesis has no
  # figure: the stabilised infrared support sits on the front-part hinge, 8 cm above
  # axle 2, on a servo (ir_support_joint, about -y like θ: > 0 tilts the beams up),
  # slaved to the front inclinometer γ so it looks level (chapter 5); its four SHARP
  # sensors look along its +x. The lateral sensors at mid-chassis on each side look
  # sideways (§5.7: keep the heading square to the stair): +x of their frames points
  # left / right (REP 103: Range beams along +x). The chassis inclinometer at the CoG.
  ir_support: {frame: ir_support_link, xyz: [0.32, 0.0, 0.08], rpy: [0.0, 0.0, 0.0],
               joint: {name: ir_support_joint, lower: -1.5708, upper: 1.5708, velocity: 5.0, effort: 1.0}}
  lateral_left: {frame: ir_lateral_left_link, xyz: [0.16, 0.185, 0.03], rpy: [0.0, 0.0, 1.5707963267948966]}
  lateral_right: {frame: ir_lateral_right_link, xyz: [0.16, -0.185, 0.03], rpy: [0.0, 0.0, -1.5707963267948966]}
  chassis_inclinometer: {frame: chassis_imu_link, xyz: [0.16, 0.0, 0.035], rpy: [0.0, 0.0, 0.0]}
  front_inclinometer: {frame: front_imu_link, parent: front_link, xyz: [0.10, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
