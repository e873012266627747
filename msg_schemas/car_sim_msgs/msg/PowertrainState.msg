# Engine, clutch and gearbox of one vehicle after one tick (powertrain node).
std_msgs/Header header
uint64 tick                       # lockstep tick this answers
float64 rpm                       # [rpm] engine speed
float64 engine_torque_nm          # [N*m] net engine torque at the crank
float64 clutch_torque_nm          # [N*m] torque through the clutch
float64 clutch_engagement         # [0, 1]
bool clutch_locked
int8 gear                         # engaged gear: -1 reverse, 0 neutral (also while shifting), 1..n
int8 target_gear                  # gear being shifted into
bool shifting
bool fuel_cut                     # rev limiter active
bool stalled
float64 throttle                  # [0, 1] filtered throttle the engine used
float64 total_ratio               # [1] gearbox x final drive, signed, 0 in neutral
float64 output_torque_nm          # [N*m] at the gearbox output (after the final drive)
float64 reflected_inertia_kg_m2   # [kg*m^2] engine inertia seen at the driveshaft (clutch locked)
