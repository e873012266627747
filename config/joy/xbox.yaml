# Xbox (360 / One / Series) pad under the Linux joy driver, as the ROS
# joy_node reports it.  Keys are the fields of car_sim.inputs.JoyMapping;
# indices are 0-based into sensor_msgs/Joy axes[] and buttons[]; -1 = unused.
#
# Sticks read +1.0 pushed left / up and -1.0 right / down.  Triggers read
# +1.0 released and -1.0 fully pressed (joy_node reports 0.0 until a trigger
# first moves; trigger_released_until_moved reads that as released).

# axes[0]: left stick, horizontal.  Pushed left = +1.0 = steer full left
# (REP 103: + is left), so no inversion.
steer_axis: 0
steer_invert: false
steer_deadzone: 0.05          # of stick travel around the centre

# axes[5]: right trigger (RT) = accelerator.
throttle_axis: 5
throttle_rest: 1.0
throttle_pressed: -1.0

# axes[2]: left trigger (LT) = brake.
brake_axis: 2
brake_rest: 1.0
brake_pressed: -1.0

# No clutch axis on a pad: launching is left to the automatic launch clutch
# (clutch.auto in the vehicle preset).
clutch_axis: -1
clutch_rest: 1.0
clutch_pressed: -1.0

pedal_deadzone: 0.05          # of trigger travel, at the released end
trigger_released_until_moved: true

# Buttons: 0 A, 1 B, 2 X, 3 Y, 4 LB, 5 RB, 6 Back, 7 Start, 8 Guide,
# 9 left stick press, 10 right stick press.
handbrake_button: 2           # X, held
shift_up_button: 0            # A, one gear up per press
shift_down_button: 1          # B, one gear down per press (1 -> N -> R)
