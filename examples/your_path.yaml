# Your own path: the waypoints of waypoints.csv (t, x, y; a theta column would set the
# heading), joined by a C^4 quintic spline, with the heading along the path.
#
#   python run.py run examples/your_path.yaml
#
# `csv` is read relative to this file. The scenario.yaml that the run leaves in its
# folder lists the waypoints themselves, so it reproduces the run without the CSV.
case: your_path
trajectory: !WaypointReference
  csv: waypoints.csv
  heading: tangent
initial_error: [0.0, -0.2, 0.2]
initial_z2: [0.0, 0.0, 0.0]
duration: 30.0
