# ROS parameters of the spm_control nodes (ros2 run ... --ros-args --params-file config/spm.yaml).
# Physical values (masses, limits, friction) live in robot.yaml; the values here are the
# nodes' operating settings.  The nodes fall back to the same defaults when this file is not
# given.
spm_plant:
  ros__parameters:
    mode: realtime              # realtime (wall clock at rate_hz) | lockstep (one step per command)
    rate_hz: 1000.0             # simulation / publication rate [Hz]
    command_timeout: 0.1        # [s] without a valid force_command -> zero thrust
    lockstep_resend: 0.05       # [s] lockstep: re-publish the state when no command came
    clock_rate_hz: 100.0        # /clock publication rate [Hz of sim time]
    publish_clock: true
    status_rate_hz: 1.0         # plant_status (JSON counters) [Hz]
    initial_strokes: [0.49, 0.49, 0.49]   # [m] start and reset pose (home)
    mass_scale: 1.0             # model mismatch: true masses / nominal
    stroke_offsets: [0.0, 0.0, 0.0]       # [m] encoder calibration offsets
    encoder_resolution: 0.0     # [m] 0 = ideal
    encoder_noise: 0.0          # [m] standard deviation
    seed: 0

spm_kinematics:
  ros__parameters:
    orientation_rate_hz: 100.0  # [Hz of joint_states time]; 0 = every message
