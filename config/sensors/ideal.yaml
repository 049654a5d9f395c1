# The paper's sensing: every channel passes the plant's true value, bit for bit (every stage
# of suspension_sim/sensors.py off). The default of `simulate` and of the sensors node.
seed: 0
body_acceleration: {}
deflection: {}
wheel_acceleration: {}
