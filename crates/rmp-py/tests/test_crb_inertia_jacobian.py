"""The CRB inertia Jacobian (eqs. 24-37) against central finite differences of
Pinocchio's CRB inertia (every column to 1e-6 relative),
free floating, single and double support, world / centroidal / base frames."""

import numpy as np
import pytest

from oracle import assert_close, base_exp, base_keeping_contact, pin, pin_frame_pose, pin_strung

H = 1e-5  # central differences: truncation ~H^2, round-off ~1e-16 / H
FD_RTOL = 1e-6


def fd_column(f, h=H):
    return (f(h) - f(-h)) / (2 * h)


def check_columns(ours, ref, what):
    """Column by column, each relative to the Jacobian's scale (a column that
    should vanish is then checked absolutely against that scale)."""
    scale = max(1.0, np.linalg.norm(ref))
    for k in range(ref.shape[1]):
        err = np.linalg.norm(ours[:, k] - ref[:, k])
        assert err <= FD_RTOL * max(scale, np.linalg.norm(ref[:, k])) and err <= FD_RTOL * scale, (
            f"{what}: column {k} error {err:.3e} (|ref col| {np.linalg.norm(ref[:, k]):.3e}, scale {scale:.3e})\n"
            f"ours={ours[:, k]}\nref={ref[:, k]}"
        )


@pytest.mark.parametrize("frame", ["world", "centroidal", "base"])
def test_free_floating(robot, states, frame):
    for q, base in states[:3]:
        jac = robot.model.crb_inertia_jacobian(q, base, frame=frame)
        assert jac.shape == (9, 6 + robot.nq)
        ref = np.zeros_like(jac)
        for k in range(6):
            xi = np.eye(6)[k]
            ref[:, k] = fd_column(lambda s: pin_strung(robot, q, base_exp(base, s * xi), frame))
        for j in range(robot.nq):
            dq = np.eye(robot.nq)[j]
            ref[:, 6 + j] = fd_column(lambda s: pin_strung(robot, q + s * dq, base, frame))
        check_columns(jac, ref, f"{robot.name} free floating ({frame})")
        if frame == "base":
            assert np.all(jac[:, :6] == 0.0)


def test_default_frame_is_world_and_no_contacts(talos, rng):
    from oracle import random_base

    q, base = talos.random_q(rng), random_base(rng)
    ref = talos.model.crb_inertia_jacobian(q, base, contacts=[], frame="world")
    assert np.array_equal(talos.model.crb_inertia_jacobian(q, base), ref)
    assert np.array_equal(talos.model.crb_inertia_jacobian(q, base, contacts=None), ref)


def test_bottom_rows_are_mass_times_com_jacobian(robot, states):
    """Eq. 28: ``J_G = M J_com`` (world and centroidal frames alike)."""
    for q, base in states:
        mj = robot.model.total_mass * robot.model.com_jacobian(q, base)
        for frame in ("world", "centroidal"):
            jac = robot.model.crb_inertia_jacobian(q, base, frame=frame)
            assert_close(jac[6:], mj, what=f"{robot.name} eq. 28 ({frame})")


@pytest.mark.parametrize("frame", ["world", "centroidal"])
def test_single_support(robot, states, frame):
    """The base moves so that the stance contact stays put (eqs. 32-35)."""
    stance = robot.soles[0]
    for q, base in states[:3]:
        jac = robot.model.crb_inertia_jacobian(q, base, contacts=[stance], frame=frame)
        assert jac.shape == (9, robot.nq)
        held = pin_frame_pose(robot, q, base, stance)
        ref = np.zeros_like(jac)
        for j in range(robot.nq):
            dq = np.eye(robot.nq)[j]

            def f(s):
                qs = q + s * dq
                return pin_strung(robot, qs, base_keeping_contact(robot, qs, stance, held), frame)

            ref[:, j] = fd_column(f)
        check_columns(jac, ref, f"{robot.name} single support on {stance} ({frame})")


def closure_matrix(robot, q, base, contacts):
    """Pinocchio-side constraint: the first-order motion (log, angular-first) of
    each other contact when the base follows the first, per joint."""
    first, others = contacts[0], contacts[1:]
    held = pin_frame_pose(robot, q, base, first)
    rows = []
    for other in others:
        at_q = pin_frame_pose(robot, q, base, other)
        block = np.zeros((6, robot.nq))
        for j in range(robot.nq):
            dq = np.eye(robot.nq)[j]

            def motion(s):
                qs = q + s * dq
                pose = pin_frame_pose(robot, qs, base_keeping_contact(robot, qs, first, held), other)
                m = pin.log6(at_q.inverse() * pose)
                return np.concatenate([m.angular, m.linear])

            block[:, j] = fd_column(motion)
        rows.append(block)
    return np.vstack(rows)


@pytest.mark.parametrize("frame", ["world", "centroidal"])
def test_double_support(robot, states, frame):
    """Along every feasible motion (columns of N), ``J N`` is the rate of
    Pinocchio's inertia with the base carried by the first foot; N is an
    orthonormal basis of the closure constraint's null space."""
    contacts = list(robot.soles)
    for q, base in states[:2]:
        n_basis = robot.model.contact_nullspace(q, base, contacts=contacts)
        assert n_basis.shape[0] == robot.nq
        assert_close(n_basis.T @ n_basis, np.eye(n_basis.shape[1]), what="N orthonormal")
        c = closure_matrix(robot, q, base, contacts)
        sv = np.linalg.svd(c, compute_uv=False)
        rank = int(np.sum(sv > 1e-6 * sv.max()))
        assert n_basis.shape[1] == robot.nq - rank, (n_basis.shape, rank)
        assert np.linalg.norm(c @ n_basis) <= FD_RTOL * max(1.0, np.linalg.norm(c))

        jac = robot.model.crb_inertia_jacobian(q, base, contacts=contacts, frame=frame)
        assert jac.shape == (9, robot.nq)
        held = pin_frame_pose(robot, q, base, contacts[0])
        reduced = jac @ n_basis
        ref = np.zeros_like(reduced)
        for k in range(n_basis.shape[1]):
            def f(s):
                qs = q + s * n_basis[:, k]
                return pin_strung(robot, qs, base_keeping_contact(robot, qs, contacts[0], held), frame)

            ref[:, k] = fd_column(f)
        check_columns(reduced, ref, f"{robot.name} double support ({frame})")


def test_nullspace_at_straight_knees(talos):
    """The zero pose of Talos has straight knees: a singular leg, yet N must
    still be an exact basis of the feasible motions."""
    q, base = np.zeros(talos.nq), np.eye(4)
    contacts = list(talos.soles)
    n_basis = talos.model.contact_nullspace(q, base, contacts)
    c = closure_matrix(talos, q, base, contacts)
    sv = np.linalg.svd(c, compute_uv=False)
    rank = int(np.sum(sv > 1e-6 * sv.max()))
    assert n_basis.shape == (talos.nq, talos.nq - rank)
    assert np.linalg.norm(c @ n_basis) <= FD_RTOL * max(1.0, np.linalg.norm(c))
    assert_close(n_basis.T @ n_basis, np.eye(n_basis.shape[1]))


def test_rate_along_trajectory(talos, rng):
    """``dI/dt = J_I dTheta/dt`` along a smooth free-floating motion."""
    from oracle import random_base, random_twist

    q0, base0 = talos.random_q(rng), random_base(rng)
    qd, xi = rng.normal(scale=0.3, size=talos.nq), random_twist(rng, 0.3)
    path = lambda t: (q0 + t * qd, base_exp(base0, t * xi))  # noqa: E731  (body twist xi constant)
    for t in (0.0, 0.05, 0.1):
        q, base = path(t)
        rate = talos.model.crb_inertia_jacobian(q, base) @ np.concatenate([xi, qd])
        ref = fd_column(lambda s: pin_strung(talos, *path(t + s), "world"))
        assert np.linalg.norm(rate - ref) <= FD_RTOL * max(1.0, np.linalg.norm(ref))


def test_contact_errors(talos):
    q, base = np.zeros(talos.nq), np.eye(4)
    with pytest.raises(ValueError, match="no_such_foot"):
        talos.model.crb_inertia_jacobian(q, base, contacts=["no_such_foot"])
    with pytest.raises(ValueError, match="twice"):
        talos.model.crb_inertia_jacobian(q, base, contacts=["left_sole_link", "left_sole_link"])
    with pytest.raises(ValueError, match="contacts"):
        talos.model.contact_nullspace(q, base, contacts=[1, 2])
    with pytest.raises(ValueError, match="frame"):
        talos.model.crb_inertia_jacobian(q, base, frame="sole")
    # a single name is one contact
    assert np.array_equal(talos.model.crb_inertia_jacobian(q, base, contacts="left_sole_link"),
                          talos.model.crb_inertia_jacobian(q, base, contacts=["left_sole_link"]))
