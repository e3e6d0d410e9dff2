# A figure-eight, 3 m long and 1.5 m wide, one lap in 30 s, with the robot keeping a
# fixed heading (it is holonomic) and its controller sampled at 5 ms.
#
#   python run.py run examples/figure8.yaml
case: figure8
trajectory: !FigureEightReference
  size: 3.0                 # length along x [m]
  period: 30.0              # one lap [s]
  heading: fixed
  heading_angle: 0.0        # [rad]
initial_error: [0.1, -0.1, 0.2]
initial_z2: [0.0, 0.0, 0.0]
duration: 30.0
period: 0.005
