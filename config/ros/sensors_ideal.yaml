# sensors node parameters from config/sensors/ideal.yaml, as the node declares them.
# Generated: edit config/ and run `make ros-params`.
# tests/test_ros_params.py checks that the two agree.
sensors:
  ros__parameters:
    config: ideal
    seed: 0
    body_acceleration:
      noise_density: 0.0
      bias: 0.0
      bandwidth: 0.0
      range: 0.0
      resolution: 0.0
      delay: 0
    deflection:
      noise_density: 0.0
      bias: 0.0
      bandwidth: 0.0
      range: 0.0
      resolution: 0.0
      delay: 0
    wheel_acceleration:
      noise_density: 0.0
      bias: 0.0
      bandwidth: 0.0
      range: 0.0
      resolution: 0.0
      delay: 0
