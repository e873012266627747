# The benchmark programme (car-sim bench --mode composed|processes): first
# gear, a half-throttle launch on the clutch, second gear, then a light
# cruise; straight ahead, so a grid of cars keeps its spacing.  Times in s.
name: bench
steps:
  - {t_s: 0.0, gear_request: 1}
  - {t_s: 0.2, throttle: 0.5}
  - {t_s: 4.0, shift: 1}
  - {t_s: 8.0, throttle: 0.25}
