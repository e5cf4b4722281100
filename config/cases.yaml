# The paper's case studies (Callegari et al. 2013, Sect. 5), read by spm_control.config
# (case_set_point(name), CASES, STEP_TIME; no ROS needed).  The ROS-free closed loop
# (spm_sim.closed_loop) and the case-study runner (spm_control.tools.case_study) take them
# from here.
case_studies:
  # [s] of sim time: the robot rests at home, held by the controller, until the set point
  # is applied as a step (the paper's figures start the step after a short rest).
  step_time: 0.5
  # set points phi_D in the user frame O* [deg] (Rx Ry Rz Cardan angles, eq. 9)
  cases:
    A: [-15.0, -15.0, -15.0]    # eq. (16), "close to a singular configuration"
    B: [15.0, 0.0, 0.0]         # eq. (19)

# Case study C (issue 21): the tool starts in free space, approaches the plane of robot.yaml
# (environment: the wall), presses with the desired force and releases.  Times in s of sim
# time.  A reference (quintic) first brings the tip to ``gap`` short of the plane; then
#  * C4: the contact force set point is applied at press_time (its force loop approaches at
#    C4.approach_speed and presses), and set to 0 at release_time (the impedance holds the
#    approach pose again, off the plane);
#  * C1-C3 (position control against the plane): the set point steps at press_time to the
#    pose whose tip lies ``position_depth`` beyond the plane, and back at release_time.
contact_case:
  C:
    approach_time: 0.3        # start of the quintic approach from home [s]
    approach_duration: 0.7    # [s]
    gap: 0.002                # tip -> plane at the approach pose [m]
    press_time: 1.2           # [s]
    release_time: 2.4         # [s]
    duration: 2.8             # [s]
    force_setpoint: 20.0      # default desired contact force [N] (--force-setpoint)
    position_depth: 0.01      # C1-C3: set point this far past the plane [m]
    # the environment stiffness of the case (--env-stiffness) defaults to robot.yaml's

# Case study E (issue 29): an identification excitation (spm_control.excitation, a finite
# Fourier series per Cardan angle about home, designed by seed) followed by the controller
# from start_time, recorded with the encoders as a real robot's are: quantised and noisy.
excitation_case:
  E:
    start_time: 0.5           # [s] of sim time
    period: 4.0               # T [s] of the series
    harmonics: 4              # H
    periods: 2                # whole periods run [-]; the bag lasts start_time + periods T + tail
    tail: 0.5                 # [s] at rest after the excitation
    candidates: 8             # seeded designs tried, the best conditioned kept
    # ASSUMPTION: a 1 um encoder (a typical linear scale) with 1 um of white noise.
    encoder_resolution: 1.0e-6   # [m]
    encoder_noise: 1.0e-6        # [m] standard deviation
