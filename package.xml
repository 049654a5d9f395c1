<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>active_suspension</name>
  <version>0.1.0</version>
  <description>
    Reference implementation of time-delay control with an adaptive RBF neural network
    (TDANNC) for a nonlinear quarter-car active suspension, as a ROS 2 node graph: road,
    1 kHz plant, swappable controller, MCAP recorder and scoring.
  </description>
  <maintainer email="maintainers@active-suspension.dev">Active Suspension Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- launch/graph.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- the report's figures (suspension experiment, suspension plot) -->
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- the model-based laws: Riccati solvers, ZOH discretisation (LQR, LQG, H-infinity) -->
  <exec_depend>python3-scipy</exec_depend>
  <!-- the model-based laws' gains: python-control and its SLICOT routines (rosdep's pip keys) -->
  <exec_depend>python-control-pip</exec_depend>
  <exec_depend>python-slycot-pip</exec_depend>
  <!-- No rosdep key: mcap (the bag container), zstandard and lz4 (its chunks'
       compressions), pymoo (suspension tune), dask and distributed (suspension study),
       osqp (the MPC laws), foxglove-sdk (graph -\-foxglove, optional). Install them with
       pip, pinned: pip install -c constraints.txt mcap zstandard lz4 pymoo dask
       distributed osqp (docs/ros-conventions.md). -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
