# Filtered controls of one vehicle for one tick (input_mapper -> powertrain,
# drivetrain, world).  Stamped with the tick's sim time.
std_msgs/Header header
uint64 tick                 # lockstep tick this answers
float64 throttle            # [0, 1] accelerator as requested (the engine filters it)
float64 brake               # [0, 1] brake pedal after its filter
float64 clutch              # [0, 1] clutch pedal, 1 = disengaged
float64 handbrake           # [0, 1]
float64 steer               # [-1, 1] steering input, +left
float64 steer_angle_rad     # [rad] reference road-wheel angle after limit and rate limit, +left
float64[] wheel_angle_rad   # [rad] per wheel (axle order, left then right), Ackermann
int8 gear_request           # -1 reverse, 0 neutral, 1..n, DriverInputs.GEAR_NONE = none
int8 shift                  # -1 down, 0 none, +1 up
