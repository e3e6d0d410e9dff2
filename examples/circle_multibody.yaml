# A circle of radius 1.5 m at 0.4 m/s on the MultibodyPlant robot, with voltage-limited
# motors and the asymptotic controller, starting at rest at the start of the path.
#
#   python run.py run examples/circle_multibody.yaml
#
# `case` is only a name here (not one of the paper's cases), so the reference, the
# initial errors and the duration must be given; everything else has a default.
case: circle_multibody
trajectory: !CircleReference
  radius: 1.5               # [m]; the circle starts at the origin heading along +x
  speed: 0.4                # [m/s]
initial_error: [0.0, 0.0, 0.0]
initial_z2: [-0.4, 0.0, -0.26666666666666666]   # nu(0) = z2(0) + Psi(0) = 0: at rest
duration: 24.0              # about one lap, 2 pi R / v
gains:
  alpha: 1.0
motor: limited
plant: !MultibodyRobotPlant {}
