# Per-wheel state and forces of one vehicle after one tick (world node).
# Wheels in axle order (front to rear), left then right.  Forces are the
# ground's reaction on the tire in the wheel frame (x along the wheel's
# heading on the ground, y to its left, z along the ground normal).
std_msgs/Header header
uint64 tick
string[] name                        # e.g. front_left
float32[] fx_n                       # [N] longitudinal force
float32[] fy_n                       # [N] lateral force
float32[] fz_n                       # [N] normal load (suspension force)
float32[] slip_ratio                 # [1] relaxed longitudinal slip
float32[] slip_angle_rad             # [rad] SAE sign: positive when the contact slides left
float32[] omega_rad_s                # [rad/s] wheel spin
float32[] drive_torque_nm            # [N*m]
float32[] brake_torque_nm            # [N*m]
float32[] steer_angle_rad            # [rad] +left
float32[] suspension_length_m        # [m] spring length
bool[] contact
string[] surface                     # surface name under the wheel
float32 driveshaft_omega_rad_s       # [rad/s] share-weighted mean driven-wheel speed
