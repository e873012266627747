# Launch in first, two up-shifts, a weave, then a full stop: exercises the
# clutch, the gearbox, steering and the brakes.  Times in seconds.
name: launch_brake_slalom
steps:
  - {t_s: 0.2, gear_request: 1}
  - {t_s: 0.8, throttle: 1.0}
  - {t_s: 3.0, shift: 1}
  - {t_s: 5.5, shift: 1}
  - {t_s: 7.0, throttle: 0.4, steer: 0.15}
  - {t_s: 8.0, steer: -0.15}
  - {t_s: 9.0, steer: 0.0}
  - {t_s: 9.5, throttle: 0.0, brake: 1.0}
  - {t_s: 13.0, brake: 0.0, handbrake: 1.0}
