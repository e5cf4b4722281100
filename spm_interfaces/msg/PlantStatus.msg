# plant_status: the simulated robot's counters and contact, latched (status_rate_hz of wall
# time, and on reset).

# the plant run: new at every start and reset (sim time 0), published before its first state
string run_id
# realtime or lockstep
string mode
# the plant's sim time [s]
float64 sim_time
# steps taken since start
uint64 steps
# steps that had a command answering their state
uint64 fresh_steps
# steps held by the brakes
uint64 braked_steps
# 1 - fresh_steps / (steps - braked_steps)
float64 missed_fraction
# the brakes hold the strokes
bool brake
# id of the controller in charge (empty before the first command)
string owner
# commands of a second controller refused
uint64 refused_foreign
# those controllers' ids (seen in the last 10 command_timeout)
string[] refused_controllers
# the owner went silent and another took over
uint64 handovers
# command losses (no force_command for command_timeout)
uint64 timeouts
# resets (the reset service)
uint64 resets
# commands answering a state not sent, or an older one
uint64 stale
# commands accepted
uint64 commands
# commands refused (malformed)
uint64 refused
# lockstep: states re-sent after lockstep_resend
uint64 resends
# states published
uint64 published
# sim time of the last state published [s]
float64 last_published_time
# wall time from a state to its command, median and 99th percentile of the last
# latency_window commands [ms] (NaN before the first)
float64 latency_ms_p50
float64 latency_ms_p99
uint32 latency_window
# the environment: none or plane
string environment
# the plane: a point [m] and its unit normal, base frame O
float64[3] plane_point
float64[3] plane_normal
# the true force on the tool's tip, base frame [N]
float64[3] contact_force
# the largest |F| on the tip since the last status [N]
float64 contact_force_peak
# penetration of the tip into the plane [m]
float64 contact_depth
bool in_contact
# the sensor fault injected: none, silent or frozen
string sensor_fault
