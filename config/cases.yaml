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
