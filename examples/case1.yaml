# Case 1 of the paper: point stabilization from a large initial error.
#
#   python run.py run examples/case1.yaml            # writes results/case1/
#
# A scenario file is a fwmr_drake.core.config.SimulationConfig in Drake's typed YAML
# (pydrake.common.yaml.yaml_load_typed). A type tag such as !PointReference picks one of
# the classes a field can hold. Since `case` names one of the paper's cases, every key
# left out takes that case's value: this file spells them all out to show them.
case: case1

# The reference eta_d(t): a constant pose (x, y, theta) [m, m, rad].
trajectory: !PointReference
  pose: [0.0, 0.0, 0.0]

# e(0) = eta(0) - eta_d(0) and z2(0) = nu(0) - Psi(0), as printed in the paper.
initial_error: [5.0, -4.0, 0.7853981633974483]   # theta error pi/4
initial_z2: [1.0, 0.5, -0.5]
duration: 25.0                                    # simulated time [s]

# The law: alpha in (0.5, 1] (1 is the asymptotic controller); K_eta and K_z are
# symmetric positive definite, given as 3 diagonal entries or a 3x3 matrix.
gains:
  alpha: 0.75
  k_eta: [2.0, 2.0, 1.0]
  k_z: [2.0, 2.0, 1.0]

period: 0.01          # the controller's zero-order hold [s]; 0 is continuous control
motor: ideal          # the DC-motor stage: ideal, or limited (12 V, back-EMF)

# The plant that closes the loop: !PlanarPlant {}, !MultibodyRobotPlant {...} or
# !GazeboPlant {...}, each with its own options (see case3.yaml).
plant: !PlanarPlant {}

# The robot, the Nexus 4WD mecanum robot the paper simulated (docs/parameters.md)
# [kg, kg m^2, m, N m s/rad].
robot:
  mass: 4.6016
  yaw_inertia: 0.153
  wheel_radius: 0.05
  half_wheelbase: 0.15
  half_track: 0.15
  wheel_spin_inertia: 0.00048
  wheel_viscous_friction: 0.001

# The controller's model of the robot; leave it out (or null) for a matched model.
controller_robot: null

# A constant wheel-torque disturbance tau_d [N m], one per wheel.
disturbance_torque: [0.0, 0.0, 0.0, 0.0]
