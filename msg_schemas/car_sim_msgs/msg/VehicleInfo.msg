# Static description of one vehicle (latched: transient local).
std_msgs/Header header
string name
float32 mass_kg                      # [kg]
float32 wheelbase_m                  # [m] front to rear axle
float32 cg_x_m                       # [m] centre of mass ahead of base_link
float32 cg_height_m                  # [m]
string[] axle_name
float32[] axle_x_m                   # [m] ahead of base_link
float32[] track_m                    # [m] per axle
float32[] wheel_radius_m             # [m] per axle
float32[] drive_share                # [1] per axle
float32[] brake_share                # [1] per axle
float32 max_steer_angle_rad          # [rad] at standstill
float32 min_steer_angle_rad          # [rad] limit at speed
float32[] gear_ratios                # [1] forward gears 1..n
float32 reverse_ratio                # [1] magnitude
float32 final_drive                  # [1]
float32 idle_rpm                     # [rpm]
float32 rev_limit_rpm                # [rpm]
float32[] torque_curve_rpm           # [rpm]
float32[] torque_curve_nm            # [N*m] full load
string gearbox_mode                  # manual | automatic
