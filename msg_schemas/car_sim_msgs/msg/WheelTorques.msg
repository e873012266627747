# Drive and brake torque per wheel for one tick (drivetrain node -> world).
# Wheels in axle order (front to rear), left then right.
std_msgs/Header header
uint64 tick                          # lockstep tick this answers
float64[] drive_torque_nm            # [N*m] signed, +forward
float64[] brake_torque_nm            # [N*m] magnitude (Coulomb: never reverses a wheel)
float64[] reflected_inertia_kg_m2    # [kg*m^2] driveline inertia added to each wheel
float64 output_torque_nm             # [N*m] gearbox output torque these were split from
float64 throttle_scale               # [0, 1] traction control's throttle cut for the next tick
