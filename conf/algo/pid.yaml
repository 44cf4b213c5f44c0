# PID baseline: rudder = kp*e + ki*int(e) - kd*r, propeller at maximum; gains in rad units.
# Fields and defaults: marine_rl.config.algo.PIDConfig.
defaults:
  - pid_schema
  - _self_
