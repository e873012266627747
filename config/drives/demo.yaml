# The demo programme (car-sim demo): the thesis car on the proving ground's
# straight.  A full-throttle launch through four gears (shifts at fixed
# times, near the top of first, second and third), a stop from about
# 160 km/h on full brake, a restart in first, a weave at about 37 km/h in
# second, a stop and the handbrake.  Times in s; the inputs a step names
# stay until another changes them.
name: demo
description: launch, full stop from speed, weave, handbrake
steps:
  - {t_s: 0.2, gear_request: 1}
  - {t_s: 0.5, throttle: 1.0}
  - {t_s: 2.6, shift: 1}
  - {t_s: 8.8, shift: 1}
  - {t_s: 16.2, shift: 1}
  - {t_s: 22.0, throttle: 0.0, brake: 1.0}
  - {t_s: 28.0, gear_request: 1}
  - {t_s: 29.0, brake: 0.0, throttle: 0.6}
  - {t_s: 32.0, shift: 1}
  - {t_s: 34.0, throttle: 0.35}
  - {t_s: 35.0, steer: 0.10}     # a symmetric weave: half, 5 full, half
  - {t_s: 35.6, steer: -0.10}
  - {t_s: 36.8, steer: 0.10}
  - {t_s: 38.0, steer: -0.10}
  - {t_s: 39.2, steer: 0.10}
  - {t_s: 40.4, steer: -0.10}
  - {t_s: 41.6, steer: 0.10}
  - {t_s: 42.2, steer: 0.0}
  - {t_s: 43.0, throttle: 0.0, brake: 0.8}
  - {t_s: 48.0, brake: 0.0, handbrake: 1.0, gear_request: 0}
  - {t_s: 50.0}
