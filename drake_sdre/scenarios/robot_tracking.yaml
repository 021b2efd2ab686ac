# Tracking on any fully actuated arm (docs/method.md §10, "Your own robot"): give its file
# as for robot_regulation. The end effector runs one turn of a 5 cm circle in the
# horizontal plane in 3 s (quintic timing, at rest at both ends). It starts where the end
# effector is at robot_regulation's target pose (the default pose plus 0.3 rad a joint)
# or at the middle of the joint ranges, whichever path asks the smaller joint
# accelerations (each pose kept 0.1 rad inside the limits; motion.initial_position to
# choose it, motion.start to start elsewhere); the joints by Drake's InverseKinematics
# every 10 ms within the joint limits, each knot the closest to the one before.
# motion.path: line (to motion.target) or waypoints (motion.waypoints) instead. The
# weights sized to the arm as robot_regulation's. The rule is norm-optimal ILC on the
# loop linearised along each measured trial with its gains held (docs/method.md §15 e,
# an update costs a fraction of a trial), the table's change weighed by the joint error
# it equals under the nominal position gain (norm_input_weight relative, §16); [E33]
# (learning: tracking) floors at about 0.14 mm on a 1 ms discrete plant (measured on the
# UR5 with beta_T = 0.9), whose discretisation S_d [E25] does not see.
base: robot_regulation
description: "SDDRE + ILC tracking of a 5 cm circle on any arm (--set model.file=FILE)"
trials: 10
t_final: 4.0
motion:
  trajectory_duration: 3.0
  path: circle
  circle_radius: 0.05
  circle_normal: [0.0, 0.0, 1.0]
learning:
  rule: norm_optimal
  lifted_linearization: frozen_gains
  norm_input_weight: 1.0e-3
