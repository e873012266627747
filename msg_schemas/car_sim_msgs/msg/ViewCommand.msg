# One view toggle for a vehicle, sent by teleop (keys V, Tab, T) to the
# world, which keeps the view state: camera mode (GUI), force arrows
# (MarkerArray and GUI debug lines), visual wheels hidden or shown (GUI).
uint8 CYCLE_CAMERA=1          # chase -> cockpit -> free -> chase
uint8 TOGGLE_FORCE_ARROWS=2   # per-wheel Fx/Fy/Fz arrows on or off
uint8 TOGGLE_WHEELS=3         # hide/show the visual wheels (rays stay visible)
std_msgs/Header header
uint8 command
