# ROS parameters of the spm_control nodes (ros2 run ... --ros-args --params-file config/spm.yaml).
# Physical values (masses, thrust limit, friction, the home pose) live in robot.yaml only; the
# values here are the nodes' operating settings.  Every default of every node is here, once:
# the nodes read this file (installed with the package) for their defaults, so they behave the
# same with or without --params-file.  Types, ranges and descriptions of every parameter:
# spm_control/nodes/parameters.py (docs/interface.md, "Parameters").
spm_plant:
  ros__parameters:
    mode: realtime              # realtime (wall clock at rate_hz) | lockstep (one step per command)
    rate_hz: 1000.0             # simulation / publication rate [Hz]
    command_timeout: 0.1        # [s] without a valid force_command -> on_command_loss
    # brake: the brakes hold the strokes at rest (what a real drive does when its controller
    # vanishes; also from start until the first command); free: zero thrust, the robot falls
    on_command_loss: brake
    lockstep_resend: 0.05       # [s] lockstep: re-publish the state when no command came
    clock_rate_hz: 100.0        # /clock publication rate [Hz of sim time]
    publish_clock: true
    status_rate_hz: 1.0         # plant_status (JSON counters) [Hz]
    mass_scale: 1.0             # model mismatch: true masses / nominal
    stroke_offsets: [0.0, 0.0, 0.0]       # [m] encoder calibration offsets
    encoder_resolution: 0.0     # [m] 0 = ideal
    encoder_noise: 0.0          # [m] standard deviation
    seed: 0
    low_latency: false          # true: CPUs kept out of deep idle while running (root; power)
    stats_file: ''              # write the final counters (JSON) here at exit
    stop_time: 0.0              # [s of sim time] freeze the plant then; 0 = never
    start_after_subscribers: 0  # lockstep start gate: joint_states subscribers to wait for
    hold_start: false           # true: the start gate stays closed until set false (ros2 param)

spm_kinematics:
  ros__parameters:
    orientation_rate_hz: 100.0  # [Hz of joint_states time]; 0 = every message
    feedback_reliable: false    # true in lockstep graphs: no state missed

spm_controller:
  ros__parameters:
    controller: C1              # C1 joint PID | C2 joint PID + gravity | C3 task PID + gravity
    # Table 1 of the paper, per axis.  C1/C2: K_P [N/m]; C3: K'_P [N m/rad] (task space).
    C1:
      kp: [25000.0, 25000.0, 25000.0]
      ti: [200.0, 200.0, 200.0]         # [s]
      td: [1.0, 1.0, 1.0]               # [s]
    C2:
      kp: [15000.0, 15000.0, 15000.0]
      ti: [100.0, 100.0, 100.0]
      td: [0.2, 0.2, 0.2]
    C3:
      kp: [1000.0, 1000.0, 1000.0]
      ti: [100.0, 100.0, 100.0]
      td: [0.25, 0.25, 0.25]
    derivative_filter_n: 10.0   # N of eq. (15)
    # conditional | back_calculation | off.  conditional by default: with the derivative kick
    # of a step (v ~ 1800 N against 184 N) back-calculation winds the integrator backwards by
    # ~40 N, which T_I = 100 s takes a minute to undo (C2, case A: 0.98 deg left after 2.5 s,
    # against 0.015 deg with conditional integration; python -m spm_sim.closed_loop).
    antiwindup: conditional
    tracking_time: 0.0          # [s] back-calculation T_t; 0 = sqrt(T_I T_D) per axis
    derivative_on: error        # error (eq. 12 as written) | measurement (no set-point kick)
    # [s of sim time] after a switch, a plant reset or a watchdog hold, the new controller
    # starts fresh and its output is blended in from the last thrust over this long
    transfer_time: 0.1
    rate_hz: 1000.0             # nominal update rate: dt of the first update after a (re)start
    watchdog_timeout: 0.05      # [s] without joint_states -> gravity hold, re-sent 5x per timeout
    state_rate_hz: 100.0        # controller_state decimation [Hz of sim time]
    feedback_reliable: false    # true in lockstep graphs: joint_states over reliable QoS
    low_latency: false          # true: CPUs kept out of deep idle while running (root; power)

spm_commander:
  ros__parameters:
    profile: step               # step (the paper's experiments) | quintic | trapezoid
    duration: 0.0               # [s] of smooth profiles; 0 = shortest within the limits below
    start_time: -1.0            # [s of sim time] start of the next set point; < 0 = on receipt
    publish_rate_hz: 50.0       # set points are coalesced: the newest valid one wins
    # ASSUMPTION: fractions of the motor limits a smooth profile may use (Table 2: nominal
    # speed 6 m/s; thrust headroom above gravity for acceleration).
    speed_fraction: 0.1         # of the nominal speed v_n
    thrust_fraction: 0.5        # of (force_limit - |f_g|), divided by the axis' effective mass

spm_visualizer:
  ros__parameters:
    rate_hz: 30.0               # robot_markers [Hz]
    frame_id: spm_base          # origin O, z up (against gravity), x towards axis a1

spm_recorder:
  ros__parameters:
    output: ''                  # bag directory; '' = spm_bag_<date>_<time>
    topics: [joint_states, force_command, controller_state, reference, setpoint,
             joint_setpoint, orientation, commander_status, controller_status, plant_status,
             kinematics_status, robot_markers, /clock]
    stats_file: ''              # write the message counts (JSON) here at exit
