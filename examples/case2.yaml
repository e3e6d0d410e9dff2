# Case 2 of the paper: tracking an S-curve, p(t) = (v t, A sin(2 pi t / T)), with the
# heading along its tangent.
#
#   python run.py run examples/case2.yaml
#
# The keys left out (gains, period, motor, plant, robot, ...) take Case 2's values,
# which are those spelled out in case1.yaml.
case: case2
trajectory: !SCurveReference
  speed: 0.3          # v [m/s]
  amplitude: 1.0      # A [m]
  period: 20.0        # T [s]
  heading: tangent    # tangent, or fixed (with heading_angle [rad])
initial_error: [-1.0, -2.0, 0.7853981633974483]
initial_z2: [-1.0, 2.0, 1.0]
duration: 25.0
