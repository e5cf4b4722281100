"""Kinematics core: the paper's numbers, DPK completeness, Jacobians, errors."""
import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from spm_control import kinematics as kin
from spm_control.config import default_geometry

DEG = math.pi / 180.0


def workspace_sample(n, seed=0, box=25 * DEG):
    """n feasible user-frame orientations drawn uniformly from a box, fixed seed."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        phi = rng.uniform(-box, box, 3)
        if kin.in_workspace(phi):
            out.append(phi)
    return np.array(out)


@pytest.mark.parametrize('phi_deg, a_mm', [
    ((0, 0, 0), (490.0, 490.0, 490.0)),
    ((-15, -15, -15), (516.4, 430.6, 445.6)),      # eqs. (16), (18)
    ((15, 0, 0), (470.2, 533.2, 470.2)),           # eqs. (19), (20)
])
def test_ipk_reproduces_paper_strokes(phi_deg, a_mm):
    a = kin.ipk(np.radians(phi_deg))
    np.testing.assert_allclose(a * 1e3, a_mm, atol=0.1, err_msg=f'phi={phi_deg} deg')


def test_home_is_identity_and_isotropic():
    np.testing.assert_allclose(kin.base_rotation(np.zeros(3)), np.eye(3), atol=1e-15)
    assert kin.singularity_measure(np.zeros(3)) == pytest.approx(1.0)
    np.testing.assert_allclose(kin.prismatic_strokes(kin.ipk(np.zeros(3))), 0.210)


def test_cardan_round_trip():
    for phi in workspace_sample(50, seed=3):
        np.testing.assert_allclose(kin.cardan_angles(kin.cardan_rotation(phi)), phi, atol=1e-13)


def test_dpk_inverts_ipk_over_workspace():
    for phi in workspace_sample(300, seed=1):
        a = kin.ipk(phi)
        got = kin.dpk(a)
        assert np.abs(got - phi).max() < 1e-9, f'phi={phi.tolist()} got {got.tolist()}'


def test_dpk_tracking_with_hint_matches_full_solve():
    phis = np.linspace([0, 0, 0], [-15 * DEG, -15 * DEG, -15 * DEG], 200)
    hint = None
    for phi in phis:
        hint = kin.dpk(kin.ipk(phi), hint=hint)
        assert np.abs(hint - phi).max() < 1e-9, f'lost track at {np.degrees(phi)} deg'


def test_every_dpk_solution_satisfies_ipk():
    for phi in workspace_sample(40, seed=2):
        a = kin.ipk(phi)
        sols = kin.dpk_all(a)
        assert 1 <= len(sols) <= 8
        for s in sols:
            assert np.abs(kin.ipk(s) - a).max() < 1e-9, f'a={a.tolist()} sol={s.tolist()}'
            assert abs(s[1]) <= math.pi / 2
        # solutions are distinct rotations
        rots = [kin.base_rotation(s) for s in sols]
        for i in range(len(rots)):
            for j in range(i):
                assert np.abs(rots[i] - rots[j]).max() > 1e-6


def test_exactly_one_feasible_branch_and_it_is_the_true_one():
    for phi in workspace_sample(200, seed=4, box=40 * DEG):
        sols = kin.dpk_solutions(kin.ipk(phi))
        ok = [s for s, bad in sols if not bad]
        assert len(ok) == 1, f'phi={np.degrees(phi)} deg: {len(ok)} feasible'
        np.testing.assert_allclose(ok[0], phi, atol=1e-9)


def _quaternion_rotation(q):
    q0, q1, q2, q3 = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (q2**2 + q3**2), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1**2 + q3**2), 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1**2 + q2**2)]])


def _oracle_strokes(rot, g):
    """Eq. (3) from its definition, a_i = c + e_i . R p_i0, independent of the kernels."""
    return g.c + np.einsum('ji,ji->i', g.axes, rot @ g.u_joints)


def _multistart_rotations(a, starts, rng, g=None):
    """Independent brute force: least squares on eq. (3) in quaternions from random starts."""
    g = default_geometry() if g is None else g

    def residual(q):
        return np.append(_oracle_strokes(_quaternion_rotation(q), g) - a, np.dot(q, q) - 1.0)

    found = []
    for _ in range(starts):
        sol = least_squares(residual, rng.normal(size=4), xtol=1e-15, ftol=1e-15, gtol=1e-15)
        if np.abs(sol.fun[:3]).max() > 1e-10:
            continue
        rot = _quaternion_rotation(sol.x)
        if all(np.abs(rot - f).max() > 1e-6 for f in found):
            found.append(rot)
    return found


def test_dpk_all_count_matches_independent_multistart_search():
    rng = np.random.default_rng(7)
    poses = [np.zeros(3), np.radians([-15, -15, -15]), np.radians([15, 0, 0])]
    poses += list(workspace_sample(4, seed=5, box=35 * DEG))
    for phi in poses:
        a = kin.ipk(phi)
        brute = _multistart_rotations(a, 150, rng)
        ours = kin.dpk_rotations(a)
        assert len(ours) == len(brute), f'phi={np.degrees(phi)}: {len(ours)} vs {len(brute)}'
        for r in brute:
            assert min(np.abs(r - o).max() for o in ours) < 1e-7


def _fd_jacobian(fun, phi, h=1e-6):
    return np.column_stack([(fun(phi + h * e) - fun(phi - h * e)) / (2 * h) for e in np.eye(3)])


def test_analytic_jacobian_equals_finite_differences():
    for phi in workspace_sample(30, seed=6):
        np.testing.assert_allclose(kin.analytic_jacobian(phi), _fd_jacobian(kin.ipk, phi),
                                   atol=1e-6, err_msg=f'phi={phi.tolist()}')


def test_geometric_jacobian_maps_angular_velocity():
    """J_G omega* = a_dot for omega* = T phi_dot (eqs. 5-6), and J_G = J_A T^-1."""
    rng = np.random.default_rng(8)
    for phi in workspace_sample(30, seed=9):
        jg, ja, t = kin.geometric_jacobian(phi), kin.analytic_jacobian(phi), kin.rate_matrix(phi)
        np.testing.assert_allclose(jg, ja @ np.linalg.inv(t), atol=1e-12)
        # omega* of the user frame from finite differences of the rotation
        phid = rng.normal(size=3)
        h = 1e-6
        rdot = (kin.cardan_rotation(phi + h * phid)
                - kin.cardan_rotation(phi - h * phid)) / (2 * h)
        w = rdot @ kin.cardan_rotation(phi).T
        omega = np.array([w[2, 1], w[0, 2], w[1, 0]])
        np.testing.assert_allclose(t @ phid, omega, atol=1e-7)
        np.testing.assert_allclose(jg @ omega, ja @ phid, atol=1e-7)


def test_paper_jacobian_form_in_base_frame():
    """In the base frame with (alpha, beta, gamma), J_G has the zero pattern of eq. (7)."""
    alpha, beta, gamma = 0.3, -0.2, 0.4
    rot = kin.cardan_rotation([alpha, beta, gamma])
    jg = kin.base_geometric_jacobian(rot)
    d = default_geometry().d
    ca, sa, cb, sb, cg, sg = (math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta),
                              math.cos(gamma), math.sin(gamma))
    paper = d * np.array([[0, -ca * sb * sg - sa * cg, ca * cg - sa * sb * sg],
                          [ca * cb, 0, -sb],
                          [-sa * sb * cg - ca * sg, cb * cg, 0]])
    np.testing.assert_allclose(jg, paper, atol=1e-14)


@pytest.mark.parametrize('a, match', [
    ([0.300, 0.49, 0.49], 'stroke a1 = 300.00 mm outside'),
    ([0.49, 0.70, 0.49], 'stroke a2'),
    ([0.49, 0.49, 0.32], 'prismatic stroke b3 = 123.29 mm outside'),
    ([0.49, float('nan'), 0.49], 'finite'),
    ([0.49, 0.49], '3 elements'),
    ('abc', '3 numbers'),
])
def test_dpk_refuses_bad_strokes(a, match):
    with pytest.raises(ValueError, match=match):
        kin.dpk(a)


def test_workspace_error_is_value_error_subclass():
    assert issubclass(kin.WorkspaceError, ValueError)
    assert issubclass(kin.SingularityError, ValueError)


def test_workspace_check_names_violated_limit():
    assert kin.in_workspace(np.radians([-15, -15, -15]))
    bad = kin.workspace_violations(np.radians([50, 50, 0]))
    assert bad[0].startswith('stroke a2 = 663.08 mm outside'), bad
    assert any(b.startswith('prismatic stroke b2') for b in bad), bad
    bad = kin.workspace_violations(np.radians([-50, -50, -50]))
    assert any('assembly mode' in b for b in bad), bad


def perturbed_geometry(seed=0, angle=0.5 * DEG, offset=2e-3):
    """The nominal geometry with tilted axes (by ``angle``) and moved U joints (by ``offset``)."""
    rng = np.random.default_rng(seed)
    g = default_geometry()
    axes = np.column_stack([kin.cardan_rotation(rng.normal(0.0, angle, 3)) @ e
                            for e in np.eye(3)])
    return g.replace(c=g.c + 1e-3, axes=axes,
                     u_joints=g.u_joints + rng.uniform(-offset, offset, (3, 3)))


def test_nominal_geometry_fields_and_hash():
    g = default_geometry()
    np.testing.assert_array_equal(g.axes, np.eye(3))
    np.testing.assert_array_equal(g.u_joints, -g.d * np.eye(3)[:, [1, 2, 0]])
    assert g.is_nominal and hash(g) == hash(g.replace()) and g == g.replace()
    moved = g.replace(d=0.2)
    np.testing.assert_allclose(moved.u_joints, -0.2 * np.eye(3)[:, [1, 2, 0]])
    assert moved != g and not perturbed_geometry().is_nominal
    assert len({g, g.replace(), moved}) == 2


@pytest.mark.parametrize('changes, match', [
    ({'axes': np.ones((3, 3))}, 'axes columns must be unit vectors'),
    ({'axes': np.eye(2)}, 'axes must be a finite 3 x 3'),
    ({'u_joints': np.full((3, 3), np.nan)}, 'u_joints must be a finite 3 x 3'),
    ({'u_joints': np.zeros((3, 3))}, 'home prismatic strokes'),
])
def test_bad_geometry_refused(changes, match):
    with pytest.raises(ValueError, match=match):
        default_geometry().replace(**changes)


def test_perturbed_geometry_ipk_jacobian_and_joint_angles():
    g = perturbed_geometry()
    np.testing.assert_allclose(kin.ipk(np.zeros(3), g), _oracle_strokes(np.eye(3), g),
                               atol=1e-15)
    theta, psi = kin.joint_angles(np.eye(3), g)
    np.testing.assert_allclose(np.concatenate([theta, psi]), 0.0, atol=1e-15)
    for phi in workspace_sample(10, seed=22):
        np.testing.assert_allclose(kin.ipk(phi, g), _oracle_strokes(kin.base_rotation(phi, g), g),
                                   atol=1e-15)
        np.testing.assert_allclose(kin.analytic_jacobian(phi, g),
                                   _fd_jacobian(lambda p: kin.ipk(p, g), phi), atol=1e-6,
                                   err_msg=f'phi={phi.tolist()}')


def test_perturbed_geometry_dpk_inverts_ipk_and_tracks():
    g = perturbed_geometry(seed=1)
    hint = None
    for phi in workspace_sample(100, seed=23, box=30 * DEG):
        a = kin.ipk(phi, g)
        assert np.abs(kin.dpk(a, geom=g) - phi).max() < 1e-9, f'phi={phi.tolist()}'
        assert np.abs(kin.dpk(a, hint=phi + 1e-3, geom=g) - phi).max() < 1e-9
    for phi in np.linspace([0, 0, 0], [-15 * DEG, -15 * DEG, -15 * DEG], 50):
        hint = kin.dpk(kin.ipk(phi, g), hint=hint, geom=g)
        assert np.abs(hint - phi).max() < 1e-9, f'lost track at {np.degrees(phi)} deg'


def test_perturbed_geometry_dpk_all_matches_multistart_search():
    rng = np.random.default_rng(24)
    g = perturbed_geometry(seed=2)
    for phi in [np.radians([-15, -15, -15]), np.radians([15, 0, 0])] + \
            list(workspace_sample(2, seed=25, box=30 * DEG)):
        a = kin.ipk(phi, g)
        brute = _multistart_rotations(a, 150, rng, g)
        ours = kin.dpk_rotations(a, g)
        assert len(ours) == len(brute), f'phi={np.degrees(phi)}: {len(ours)} vs {len(brute)}'
        for r in brute:
            assert min(np.abs(r - o).max() for o in ours) < 1e-7
        assert np.abs(kin.dpk_all(a, g)[0] - phi).max() < 1e-9
