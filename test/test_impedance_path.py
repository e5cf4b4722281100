"""C4's compiled update against docs/c4.md's equations, evaluated one public function each.

A closed loop (C4 and SpmPlant against the plane of robot.yaml, 1e4 N/m) records the states
C4 saw: free space without a sensor, a moving reference, the approach, the touch, the ramp,
the press with the integral on, the release.  The same states, replayed through the
equations of docs/c4.md (steps 1-5 and the force loop, written below with the public
functions of spm_control.impedance, kinematics and dynamics), give the same thrusts.
"""
import math

import numpy as np
import pytest

from spm_control import impedance as imp
from spm_control import kinematics as kin
from spm_control.config import controller_parameters
from spm_control.controllers import (GUARD_FRACTION, RobotState, controller_from_params,
                                     damped_inverse_transpose, tool_geometry)
from spm_control.trajectory import ReferenceSampler, Segment
from spm_sim.contact_case import case_environment, pose_at_gap
from spm_sim.plant import SpmPlant

DT = 1e-3
#: (first step, what happens): no sensor, then the sensor with F_D = 20 N, then F_D = 0
NO_SENSOR, PRESS, RELEASE, END = 0, 20, 560, 640


class DocumentedC4:
    """docs/c4.md's law, one public function per step (a reference, not fast)."""

    def __init__(self, ctrl):
        self.ctrl, self.cfg, self.model = ctrl, ctrl.config, ctrl.model
        self.phi = None
        self.integral, self.touched, self.t_touch, self.s_touch = 0.0, False, 0.0, 0.0
        self.k_hat, self.f_touch = self.cfg.env_stiffness_prior, 0.0
        self.integrated = False
        self.approach = 0.0                 # the approach servo's integral [N]
        self.f_ramp0, self.starting = 0.0, True
        self.f_d = 0.0

    def thrust(self, state, ref, f_d_set, dt):
        """Thrust f [N] (saturated) of one update, docs/c4.md steps 1-5 and the force loop."""
        ctrl, cfg, model = self.ctrl, self.cfg, self.model
        self.phi = phi = kin.dpk(state.a, hint=self.phi, geom=ctrl.geom)
        grav, ja = model.statics(phi)
        jinv_t, _ = damped_inverse_transpose(ja, ctrl.sigma0)
        phi_dot = jinv_t.T @ state.a_dot                          # J_A^-1 a_dot
        rot, rot_d = kin.base_rotation(phi), kin.base_rotation(ref.phi)
        jw = imp.angular_velocity_jacobian(phi, model.q)
        omega = jw @ phi_dot
        omega_d = imp.angular_velocity_jacobian(ref.phi, model.q) @ ref.phi_dot
        lam = imp.task_inertia(model.mass_matrix(phi), jw)         # step 2
        lam_t = rot.T @ lam @ rot
        d_t = imp.damping_matrix(cfg.stiffness, 0.5 * (lam_t + lam_t.T), cfg.damping_ratio)
        e = imp.rotation_error(rot_d, rot)                        # step 1
        tau = rot @ (imp.elastic_torque(cfg.stiffness, e)         # step 4
                     - d_t @ (rot.T @ (omega - omega_d)))
        n = np.asarray(cfg.contact_normal)
        tip = rot @ ctrl.tip_home
        w = imp.normal_lever(tip, n)
        rw = math.sqrt(w @ w)
        tau_w = tau @ w / rw
        limit = ctrl.max_contact_force
        f_d = min(f_d_set, limit)
        integral = self.integral
        retarget = f_d_set != self.f_d
        self.f_d = f_d_set
        if state.wrench is None or f_d <= 0.0:                    # pure impedance
            self.touched = False
            self.approach = 0.0
            f_n = math.nan if state.wrench is None else n @ (rot @ ctrl.sensor_home
                                                             @ state.wrench[:3])
            if -tau_w / rw > limit and f_n > cfg.contact_threshold:   # the guard's cap
                tau = tau - w * (limit + tau_w / rw)
        else:
            f_n = n @ (rot @ ctrl.sensor_home @ state.wrench[:3])
            u = self.push(state.t, f_n, n @ tip, imp.normal_mass(w, lam), -(omega @ w), f_d,
                          dt, -tau_w / rw, retarget)
            tau = tau - w * (tau_w / rw + u)                      # selection
        f = jinv_t @ (imp.generalized_force(jw, tau) + grav)      # step 5
        if np.any(np.abs(f) >= ctrl.force_limit) and self.integrated:
            self.integral = integral                              # anti-windup
        return np.clip(f, -ctrl.force_limit, ctrl.force_limit)

    def push(self, t, f_n, s_tip, m_n, v_push, f_d, dt, u_imp, retarget):
        """Push u [N] along -n of the force loop (docs/c4.md, "The force loop").

        u_imp: the impedance's own push along -n [N]; retarget: a new set force.
        """
        cfg, limit = self.cfg, self.ctrl.max_contact_force
        self.integrated = False
        zeta, wf = cfg.damping_ratio, cfg.force_bandwidth
        in_contact = f_n > cfg.contact_threshold
        if in_contact and not self.touched:
            self.touched, self.t_touch, self.s_touch, self.f_touch = True, t, s_tip, f_n
            self.approach = 0.0
            self.f_ramp0 = f_n if self.starting else 0.0
        elif in_contact and retarget:
            self.t_touch, self.s_touch, self.f_touch = t, s_tip, f_n
            self.f_ramp0 = f_n
            self.integral = 0.0
        elif not in_contact:
            self.touched = False
        self.starting = False
        if not self.touched:                                      # free space: approach
            servo = 2 * zeta * m_n * wf * (cfg.approach_speed - v_push)
            self.approach = min(max(self.approach + dt * servo / cfg.force_ti, 0.0), f_d)
            return min(max(servo + self.approach, u_imp), f_d if v_push >= 0.0 else math.inf)
        depth = self.s_touch - s_tip
        if depth > cfg.stiffness_min_depth:
            self.k_hat = min(max((f_n - self.f_touch) / depth, 1.0), 1e9)
        k_p = max(m_n * wf ** 2 / self.k_hat - 1.0, 0.0)
        b = 2 * zeta * math.sqrt(m_n * self.k_hat * (1.0 + k_p))
        s = (t - self.t_touch) / cfg.force_ramp_time if cfg.force_ramp_time > 0.0 else 1.0
        f_r = self.f_ramp0 + (f_d - self.f_ramp0) * s ** 3 * (10 - 15 * s + 6 * s ** 2) \
            if s < 1.0 else f_d
        if s >= 1.0 and abs(f_r - f_n) < 0.05 * f_d:
            self.integral += dt * (f_r - f_n) / cfg.force_ti
            self.integrated = True
        self.integral = min(max(self.integral, -limit), limit)
        u = f_r + k_p * (f_r - f_n) + (1.0 + k_p) * self.integral - b * v_push
        return limit if f_n >= GUARD_FRACTION * limit and u > limit else u


@pytest.fixture(scope='module')
def recorded():
    """A closed loop of C4 and the plant: [(state, ref, F_D)], the outputs, the controller."""
    params = controller_parameters()
    ctrl = controller_from_params(params, 'C4')
    env = case_environment(1e4)
    plant = SpmPlant(force_limit=params['force_limit'], environment=env)
    start = pose_at_gap(0.0002, env.point, env.normal, tool_geometry()['tip'], ctrl.geom)
    plant.reset(kin.ipk(start))
    sampler = ReferenceSampler(ctrl.geom)
    sampler.hold(start + np.radians([0.3, -0.2, 0.1]))
    sampler.set_segment(Segment(t0=0.0, duration=0.02, start=sampler.sample(0.0).phi,
                                goal=start, profile='quintic'))
    steps, outs = [], []
    for k in range(END):
        a, v = plant.measured()
        f, m = plant.tool_wrench()
        t = plant.time
        f_d = 20.0 if PRESS <= k < RELEASE else 0.0
        state = RobotState(a, v, t, None if k < PRESS else np.concatenate([f, m]))
        ref = sampler.sample(t)
        if k == 0:
            ctrl.reset(state, ref)
        ctrl.set_force_setpoint(f_d)
        out = ctrl.update(state, ref, DT)
        plant.step(out.thrust, DT)
        steps.append((state, ref, f_d))
        outs.append(out)
    return steps, outs, ctrl


def test_the_recorded_run_touches_presses_integrates_and_releases(recorded):
    """The run covers every branch the replay compares (else the comparison proves little)."""
    steps, outs, ctrl = recorded
    f_n = np.array([o.contact_force for o in outs])
    touched = np.array([o.integral[2] for o in outs]) > 0.5
    integral = np.array([o.integral[0] for o in outs])
    assert np.all(np.isnan(f_n[:PRESS]))
    assert not touched[PRESS] and touched[RELEASE - 1], 'free space, then contact'
    assert np.any(np.diff(integral[PRESS:RELEASE]) != 0.0), 'the integral never moved'
    assert 15.0 < f_n[RELEASE - 1] < 25.0, f_n[RELEASE - 1]
    assert np.any(np.abs(np.array([r.phi_dot for _, r, _ in steps[:PRESS]])) > 0.0)
    assert not touched[-1]


def test_c4_thrusts_are_those_of_the_documented_equations(recorded):
    """Each update's thrusts equal docs/c4.md's on the same state, within 1e-12 of their size.

    Relative, not absolute: the stiffness estimate (F_n - F_touch) / depth divides by a depth
    of 50 um, so a last-bit difference of n . p (1e-17 m, numpy's @ against the kernels'
    loops) reaches the thrusts (75 N) as ~4e-11 N, i.e. 5e-13 of them.
    """
    steps, outs, ctrl = recorded
    doc = DocumentedC4(controller_from_params(controller_parameters(), 'C4'))
    for k, ((state, ref, f_d), out) in enumerate(zip(steps, outs)):
        expect = doc.thrust(state, ref, f_d, DT)
        size = max(np.abs(expect).max(), 1.0)
        assert np.abs(out.thrust - expect).max() <= 1e-12 * size, \
            f'step {k}, t = {state.t} s, F_D = {f_d} N: {out.thrust} vs {expect}'
        assert doc.touched == bool(out.integral[2]), k
        assert doc.k_hat == out.integral[1] or abs(doc.k_hat / out.integral[1] - 1) < 1e-9, k
