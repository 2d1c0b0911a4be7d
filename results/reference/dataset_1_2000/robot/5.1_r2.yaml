# trajectory_msgs/msg/JointTrajectory (ROS 2) written by raffaello 0.1.0: leg 5.1, robot 2 only (the coordinated message's points), 121.800 s.
# 3 goals, one YAML document each, sent in order, each when the one before has finished: approach (2 points), run (6 points), return (2 points); at most 200 points per goal ([motion] max_goal_points).
# Each goal starts and ends at rest; its first point is at time_from_start 0. The run starts and ends at the park pose ([motion] park_r1, park_r2; rail at the piece's position).
# approach: 0.000 s .. 5.200 s of the run
#  lead_in: 5.200 s .. 6.200 s of the run
#   mapped: 6.200 s .. 115.400 s of the run
# lead_out: 115.400 s .. 116.400 s of the run
#   return: 116.400 s .. 121.800 s of the run
# Mapped sample k at 6.200000000 + (t_facility_k - 0) s of the run; 4 of 183 samples are knots (every frame's among them); frames only in the mapped span.
# Positions rad (rail m), velocities rad/s (m/s), accelerations rad/s^2 (m/s^2).
# Joint names as in raffaello_cell.urdf (`raffaello urdf`).
---
# goal 1 of 3: approach, 2 points, 5.200 s (from 0.000 s of the run)
header:
  stamp:
    sec: 0
    nanosec: 0
  frame_id: world
joint_names: [r2_joint_1_s, r2_joint_2_l, r2_joint_3_u, r2_joint_4_r, r2_joint_5_b, r2_joint_6_t]
points:
  - positions: [1.0, -0.6, -1.0, 0.0, -2.0, 0.0]
    velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    accelerations: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    effort: []
    time_from_start:
      sec: 0
      nanosec: 0
  - positions: [-0.24920948036298546, -0.04582713425432718, -0.22469369795807653, -0.13877252363796155, -1.5543597155768936, 0.8377392592005771]
    velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    accelerations: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    effort: []
    time_from_start:
      sec: 5
      nanosec: 200000000
---
# goal 2 of 3: run, 6 points, 111.200 s (from 5.200 s of the run)
header:
  stamp:
    sec: 0
    nanosec: 0
  frame_id: world
joint_names: [r2_joint_1_s, r2_joint_2_l, r2_joint_3_u, r2_joint_4_r, r2_joint_5_b, r2_joint_6_t]
points:
  - positions: [-0.24920948036298546, -0.04582713425432718, -0.22469369795807653, -0.13877252363796155, -1.5543597155768936, 0.8377392592005771]
    velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    accelerations: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    effort: []
    time_from_start:
      sec: 0
      nanosec: 0
  - positions: [-0.24943280749653687, -0.045554589841285686, -0.22451354055370504, -0.139444004315199, -1.555019515330134, 0.8307976478643027]
    velocities: [-0.00044736304954436003, 0.0005440070772132628, 0.00035909799537149124, -0.0013451713764787003, -0.0013172165940645165, -0.013882764640042788]
    accelerations: [-4.252694649310837e-6, -6.49049321838264e-6, -7.300880229054753e-6, -1.3260132022849865e-5, 1.4297474499393474e-5, 2.748195036745768e-6]
    effort: []
    time_from_start:
      sec: 1
      nanosec: 0
  - positions: [-0.2597829580402161, -0.03292379868126716, -0.21654127841246618, -0.17069655349792523, -1.5857180646936098, 0.5054091347092737]
    velocities: [-0.0004352228957102278, 0.0005378857407789291, 0.0003245323450945927, -0.001320580148879281, -0.0013118813095440917, -0.013929833136674102]
    accelerations: [6.119681312844209e-7, -1.7572828315333845e-7, -1.3906162619663556e-6, 1.2358694322905234e-6, 3.1706273068187255e-8, -2.0476756445817618e-6]
    effort: []
    time_from_start:
      sec: 24
      nanosec: 400000000
  - positions: [-0.29434047052526885, 0.01176606489016363, -0.1941746740585868, -0.2785323075414432, -1.696219261894706, -0.6799986901859558]
    velocities: [-0.0003809823962122923, 0.0005164581631276843, 0.000203029197570702, -0.001234748746066252, -0.0012963909572145601, -0.014089730445917156]
    accelerations: [6.644211689009081e-7, -3.265552083569741e-7, -1.474671013475178e-6, 8.044258632798357e-7, 3.146225466738907e-7, -1.743800240464402e-6]
    effort: []
    time_from_start:
      sec: 109
      nanosec: 0
  - positions: [-0.2947971822511154, 0.012385594501176822, -0.19393209496475694, -0.28001346503014357, -1.6977747424234504, -0.6969076088764314]
    velocities: [-0.00038214004728831286, 0.0005136498392869776, 0.00019886402044482854, -0.0012396932047487026, -0.00129072225174291, -0.014090795424948151]
    accelerations: [-4.223223521961604e-6, -6.36672318660267e-6, -7.463159848863834e-6, -1.3967176093680148e-5, 1.3540922517957677e-5, 8.232448884051835e-7]
    effort: []
    time_from_start:
      sec: 110
      nanosec: 200000000
  - positions: [-0.2949886042100531, 0.01264188886055476, -0.19383328488452192, -0.28063447556385906, -1.698418975139112, -0.7039529379851648]
    velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    accelerations: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    effort: []
    time_from_start:
      sec: 111
      nanosec: 200000000
---
# goal 3 of 3: return, 2 points, 5.400 s (from 116.400 s of the run)
header:
  stamp:
    sec: 0
    nanosec: 0
  frame_id: world
joint_names: [r2_joint_1_s, r2_joint_2_l, r2_joint_3_u, r2_joint_4_r, r2_joint_5_b, r2_joint_6_t]
points:
  - positions: [-0.2949886042100531, 0.01264188886055476, -0.19383328488452192, -0.28063447556385906, -1.698418975139112, -0.7039529379851648]
    velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    accelerations: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    effort: []
    time_from_start:
      sec: 0
      nanosec: 0
  - positions: [1.0, -0.6, -1.0, 0.0, -2.0, 0.0]
    velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    accelerations: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    effort: []
    time_from_start:
      sec: 5
      nanosec: 400000000
