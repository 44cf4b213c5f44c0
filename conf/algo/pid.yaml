# PID baseline (SPEC L3): rudder = kp*e + ki*int(e) - kd*r, propeller at maximum. Gains in rad units.
name: pid
kp: 2.0
ki: 0.0
kd: 8.0
