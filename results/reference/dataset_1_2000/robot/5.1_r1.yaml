# trajectory_msgs/msg/JointTrajectory (ROS 2) written by raffaello 0.1.0: leg 5.1, robot 1 only (the coordinated message's points), 121.800 s.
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
joint_names: [r1_rail, r1_joint_1_s, r1_joint_2_l, r1_joint_3_u, r1_joint_4_r, r1_joint_5_b, r1_joint_6_t]
points:
  - positions: [0.0, 1.0, -0.6, -1.0, 0.0, -2.0, 0.0]
    velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    accelerations: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    effort: []
    time_from_start:
      sec: 0
      nanosec: 0
  - positions: [0.0, 0.7772948436184186, 0.39001682657013415, -0.6105718474049111, 1.8895717294879868, -1.8186126401739084, -0.922312234706306]
    velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    accelerations: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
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
joint_names: [r1_rail, r1_joint_1_s, r1_joint_2_l, r1_joint_3_u, r1_joint_4_r, r1_joint_5_b, r1_joint_6_t]
points:
  - positions: [0.0, 0.7772948436184186, 0.39001682657013415, -0.6105718474049111, 1.8895717294879868, -1.8186126401739084, -0.922312234706306]
    velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    accelerations: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    effort: []
    time_from_start:
      sec: 0
      nanosec: 0
  - positions: [0.0, 0.7776842283575349, 0.38942068819572917, -0.6117756933266454, 1.8896744328277926, -1.8186477631689864, -0.9224469622111666]
    velocities: [0.0, 0.0007779252125233605, -0.0011916183774212724, -0.0024067091487494498, 0.0002060446373361777, -6.992764494472752e-5, -0.00026907750826985085]
    accelerations: [0.0, -5.065594254970705e-6, 3.950228332395703e-6, 5.896168314887661e-6, 3.827746349078246e-6, 1.910071265533026e-6, 2.265008708154443e-6]
    effort: []
    time_from_start:
      sec: 1
      nanosec: 0
  - positions: [0.0, 0.7944572851452586, 0.36299310807037743, -0.6662425537646828, 1.8953080674123761, -1.8209129864091507, -0.9273631013499894]
    velocities: [0.0, 0.0006559304239745114, -0.001070158949220056, -0.002251234826580297, 0.00027500742523410787, -0.00012170339479229304, -0.0001518845324461637]
    accelerations: [0.0, -5.1775883875757305e-6, 4.754976844186529e-6, 6.284510686781989e-6, 2.9291247043477717e-6, -1.8161411334269778e-6, 4.831037120877967e-6]
    effort: []
    time_from_start:
      sec: 24
      nanosec: 400000000
  - positions: [0.0, 0.8315574188030156, 0.28592537349296965, -0.8363894723789744, 1.929533344226659, -1.8344059761859128, -0.9235183058197789]
    velocities: [0.0, 0.00022165613633615025, -0.0007910084922237275, -0.0017895820247214326, 0.0005427742044187709, -0.0001627646279663553, 0.00024490851763921465]
    accelerations: [0.0, -5.1315832181907984e-6, 1.9556420408370443e-6, 4.951464773469928e-6, 3.524933165261618e-6, 6.676526174386995e-7, 4.946825565775386e-6]
    effort: []
    time_from_start:
      sec: 109
      nanosec: 0
  - positions: [0.0, 0.8318197111351614, 0.284977563425322, -0.8385334072421146, 1.9301872146011396, -1.834600807837385, -0.9232208498426706]
    velocities: [0.0, 0.00021550795616872399, -0.0007890155883905191, -0.0017838909908803843, 0.0005474486888665985, -0.00016120816457653036, 0.00025017233350220204]
    accelerations: [0.0, -5.1070266140338565e-6, 1.0889752512896651e-6, 4.328047532232114e-6, 4.630144882736276e-6, 2.540812793662764e-6, 3.2577251575121625e-6]
    effort: []
    time_from_start:
      sec: 110
      nanosec: 200000000
  - positions: [0.0, 0.8319270395276946, 0.28458314637906434, -0.8394249920669271, 1.9304613247909799, -1.8346812001852737, -0.923095492198823]
    velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    accelerations: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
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
joint_names: [r1_rail, r1_joint_1_s, r1_joint_2_l, r1_joint_3_u, r1_joint_4_r, r1_joint_5_b, r1_joint_6_t]
points:
  - positions: [0.0, 0.8319270395276946, 0.28458314637906434, -0.8394249920669271, 1.9304613247909799, -1.8346812001852737, -0.923095492198823]
    velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    accelerations: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    effort: []
    time_from_start:
      sec: 0
      nanosec: 0
  - positions: [0.0, 1.0, -0.6, -1.0, 0.0, -2.0, 0.0]
    velocities: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    accelerations: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    effort: []
    time_from_start:
      sec: 5
      nanosec: 400000000
