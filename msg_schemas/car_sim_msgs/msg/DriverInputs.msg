# Raw driver inputs for one vehicle, as a pedal/steering rig would give them.
# All values are dimensionless fractions unless stated.
std_msgs/Header header
float32 throttle        # [0, 1] accelerator pedal
float32 brake           # [0, 1] brake pedal
float32 clutch          # [0, 1] clutch pedal, 1 = fully pressed (disengaged)
float32 handbrake       # [0, 1] handbrake lever
float32 steer           # [-1, 1] steering, +1 = full left (REP 103: +yaw left)
int8 gear_request       # requested gear: -1 reverse, 0 neutral, 1..n forward; see GEAR_NONE
int8 shift              # -1 shift down, 0 none, +1 shift up (edge-triggered)
int8 GEAR_NONE = -128   # gear_request value meaning "no explicit request"
