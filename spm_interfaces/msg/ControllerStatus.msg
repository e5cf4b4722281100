# controller_status: what the controller is doing, latched, published on every change.

# the controller in charge (C1, C2, ...)
string controller
# this controller process's id (the sender named in force_command's label)
string id
# seq of the last accepted reference segment
uint32 reference_seq
# sim time the segment in force starts [s]; -1 when not known yet
float64 reference_t0
# the goal of that segment (strokes [m] or orientation [rad]); empty before the first
float64[] goal
# the plant run followed (plant_status.run_id); empty before one is named
string run_id
# the watchdog holds (no joint_states for watchdog_timeout)
bool watchdog
# mode lockstep: silences longer than watchdog_timeout so far
uint32 silences
# messages ignored or refused so far (states, readings, set forces)
uint64 invalid_messages
# the contact guard holds or saturates
bool contact_guard
# the contact force set point in force [N]
float64 contact_force_setpoint
# the contact guard's limit [N]
float64 max_contact_force
# empty, or why the tool_wrench reading is not used (stale, missing, frozen)
string sensor_fault
# what happened last, in words
string event
