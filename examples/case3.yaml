# Case 3 of the paper: a straight line at 0.3 m/s over a hump, on the MultibodyPlant
# robot with roller-carrier mecanum wheels, contact and gravity.
#
#   python run.py run examples/case3.yaml
case: case3
trajectory: !StraightLineReference
  velocity: [0.3, 0.0]      # [m/s]
  start: [0.0, 0.0]         # [m]
initial_error: [0.0, 0.0, 0.0]
initial_z2: [-0.3, 0.0, 0.0]   # nu(0) = z2(0) + Psi(0) = 0: the robot starts at rest
duration: 15.0
plant: !MultibodyRobotPlant
  hump:                     # a circular hump across the path [m]
    height: 0.025
    length: 0.3
    x: 1.5
    width: 2.0
  contact_approximation: lagged   # Drake's discrete contact approximation
  time_step: 0.0025         # the MultibodyPlant's discrete step [s]
