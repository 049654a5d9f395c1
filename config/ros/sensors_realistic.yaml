# sensors node parameters from config/sensors/realistic.yaml, as the node declares them.
# Generated: edit config/ and run `make ros-params`.
# tests/test_ros_params.py checks that the two agree.
sensors:
  ros__parameters:
    config: realistic
    seed: 20260101
    body_acceleration:
      noise_density: 37.0
      bias: 1.0
      bandwidth: 70.0
      range: 3.0
      resolution: 0.37037
      delay: 1
    deflection:
      noise_density: 2.0e-06
      bias: 0.0
      bandwidth: 0.0
      range: 0.1
      resolution: 4.8828e-05
      delay: 0
    wheel_acceleration:
      noise_density: 0.0
      bias: 0.0
      bandwidth: 0.0
      range: 0.0
      resolution: 0.0
      delay: 0
