"""The rigid-body dynamics of a URDF arm compiled (numba): Pinocchio's model as two flat arrays,
and the recursions over its tree in the base frame.

:func:`~passivearm.models.urdf.load_urdf` gives arms whose joints are all single-axis revolute or
prismatic joints (Pinocchio's reduced model, continuous joints made revolute). For such a model a
call into Pinocchio from Python costs 0.3-0.9 us beyond its arithmetic, and a NumPy call on a
6-vector 0.5 us; the coupling law needs six Pinocchio passes a sample and the plant eight ``aba``
(issue 12). Here the same quantities come from one compiled call each:

- kinematics: each joint's rotation, origin and axis in the base frame;
- ``M`` by composite rigid bodies (spatial inertias summed about the base origin), armature on
  its diagonal;
- ``b`` by the recursive Newton-Euler equations (gravity as an acceleration of each link's
  centre of mass), plus the viscous friction;
- the tip's spatial Jacobian and ``Jdot qd`` (classical acceleration) in Pinocchio's
  ``LOCAL_WORLD_ALIGNED`` convention: linear rows, then angular;
- forward dynamics by articulated bodies with any joints held (what ``M_FF qdd_F = u_F - b_F`` gives);
- the native plant's RK4 sub-steps with every brake holding, the same stages as
  :func:`passivearm.sim.integrate.rk4_step`.

Pinocchio stays the reference: ``PinocchioArm(..., dynamics="pinocchio")`` calls it for every
quantity, and ``tests/test_tree.py`` compares the two on the stock arms of example-robot-data.
Models with other joints (helical, spherical, free-flyer; none of them comes out of
:func:`load_urdf`) are not compiled: :func:`tree_arrays` returns None and the arm calls Pinocchio.
"""

from __future__ import annotations

import numba
import numpy as np
import pinocchio as pin

#: Layout of one joint's block in the float array: axis (3, in the joint frame), the rotation (9,
#: row-major) and translation (3) of its placement in its parent's frame at q = 0, link mass,
#: centre of mass (3, joint frame), rotational inertia about it (9, joint frame), armature,
#: viscous friction.
AXIS, ROTATION, TRANSLATION, MASS, COM, INERTIA, ARMATURE, FRICTION, JOINT_SIZE = 0, 3, 12, 15, 16, 19, 28, 29, 30
#: After the joints: gravity (3), the tip frame's rotation (9) and translation (3) in its joint's frame.
GRAVITY, TIP_ROTATION, TIP_TRANSLATION, TAIL_SIZE = 0, 3, 12, 15
REVOLUTE, PRISMATIC = 0, 1


def tree_arrays(model: pin.Model, tip_frame: int, friction) -> tuple[np.ndarray, np.ndarray] | None:
    """The model as the kernels read it: ``(P, I)``, or None for a joint they do not know.

    Parameters
    ----------
    model : pinocchio.Model
        One single-DOF joint per coordinate, parents before children (Pinocchio's order).
    tip_frame : int
        Index of the tip frame.
    friction : (n,) array_like
        Viscous friction per joint [N m s/rad or N s/m].

    Returns
    -------
    P : (n * JOINT_SIZE + TAIL_SIZE,) ndarray
        The float block (module constants give its layout).
    I : (2 + 3 n,) ndarray of int64
        ``[n, tip joint, parents, kinds, on the tip's chain]``, joints counted from 0 and the base
        as -1.
    """
    n = model.njoints - 1
    if model.nq != n or model.nv != n:
        return None
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    P = np.zeros(n * JOINT_SIZE + TAIL_SIZE)
    kinds, parents = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    friction = np.asarray(friction, dtype=float)
    for k in range(n):
        joint = k + 1
        if model.joints[joint].nq != 1 or model.joints[joint].nv != 1:
            return None
        # The joint's motion subspace in its own frame: [0; axis] turning, [axis; 0] sliding.
        S = np.reshape(pin.getJointJacobian(model, data, joint, pin.LOCAL), (6, model.nv))[:, model.joints[joint].idx_v]
        linear, angular = S[:3], S[3:]
        if np.allclose(linear, 0.0, atol=1e-14) and abs(np.linalg.norm(angular) - 1.0) < 1e-12:
            kinds[k], axis = REVOLUTE, angular
        elif np.allclose(angular, 0.0, atol=1e-14) and abs(np.linalg.norm(linear) - 1.0) < 1e-12:
            kinds[k], axis = PRISMATIC, linear
        else:
            return None  # helical, or a joint whose subspace depends on q
        placement, inertia = model.jointPlacements[joint], model.inertias[joint]
        block = P[k * JOINT_SIZE:(k + 1) * JOINT_SIZE]
        block[AXIS:AXIS + 3] = axis
        block[ROTATION:ROTATION + 9] = placement.rotation.ravel()
        block[TRANSLATION:TRANSLATION + 3] = placement.translation
        block[MASS] = inertia.mass
        block[COM:COM + 3] = inertia.lever
        block[INERTIA:INERTIA + 9] = inertia.inertia.ravel()
        block[ARMATURE] = model.armature[k]
        block[FRICTION] = friction[k]
        parents[k] = model.parents[joint] - 1
    tail = P[n * JOINT_SIZE:]
    tail[GRAVITY:GRAVITY + 3] = model.gravity.linear
    frame = model.frames[tip_frame]
    tail[TIP_ROTATION:TIP_ROTATION + 9] = frame.placement.rotation.ravel()
    tail[TIP_TRANSLATION:TIP_TRANSLATION + 3] = frame.placement.translation
    tip_joint = frame.parentJoint - 1
    chain = np.zeros(n, dtype=np.int64)
    k = tip_joint
    while k >= 0:
        chain[k] = 1
        k = parents[k]
    return P, np.concatenate([[n, tip_joint], parents, kinds, chain]).astype(np.int64)


# --- the kernels (compiled on first use and cached on disk). They allocate nothing but their
# results: every intermediate lives in a caller's workspace (``workspace(n)``), and 3-vectors and
# 3x3 matrices are read from ``P`` by offset, so a call on a 6-joint arm is arithmetic.

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


def workspace(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Scratch space ``(R, V, X, Y)`` for the kernels of an ``n``-joint arm (one per thread).

    Parameters
    ----------
    n : int
        Number of joints.

    Returns
    -------
    R, V, X, Y : ndarray
        ``R`` (n, 3, 3): each joint's rotation. ``V`` (9, n + 4, 3): per joint its origin, axis,
        angular velocity, a spare slot, angular and linear acceleration, force and moment (slots
        0-7); slot 8 holds the tip's origin (row 0) and rotation (rows 1-3). ``X`` (n, 12, 6): each
        link's spatial inertia (rows 0-5), motion subspace (row 6) and the recursions' 6-vectors
        (rows 7-11). ``Y`` (2 n + 13, n): ``M`` (rows 0 to n - 1), the articulated-body scalars
        (rows n, n + 1), then n-vectors (zero, ``b``, spare, RK4's stages and torques, the applied
        torques). The kernels take views into them by integer index, not by reshape (which costs
        numba about 60 ns a view).
    """
    return np.empty((n, 3, 3)), np.empty((9, n + 4, 3)), np.empty((n, 12, 6)), np.empty((2 * n + 13, n))


@_jit
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@_jit
def _row_dot(X, k, i, v):
    """Row ``i`` of the 6x6 block ``X[k, :6]`` times the 6-vector ``v``."""
    return (X[k, i, 0] * v[0] + X[k, i, 1] * v[1] + X[k, i, 2] * v[2]
            + X[k, i, 3] * v[3] + X[k, i, 4] * v[4] + X[k, i, 5] * v[5])


@_jit
def _dot6(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@_jit
def _kinematics(P, I, q, R, p, z):
    """Each joint's rotation ``R[k]``, origin ``p[k]`` and axis ``z[k]`` in the base frame."""
    n = I[0]
    for k in range(n):
        o = k * JOINT_SIZE
        parent = I[2 + k]
        L, t, ax = o + ROTATION, o + TRANSLATION, o + AXIS
        for i in range(3):
            if parent < 0:
                for j in range(3):
                    R[k, i, j] = P[L + 3 * i + j]
                p[k, i] = P[t + i]
            else:
                r0, r1, r2 = R[parent, i, 0], R[parent, i, 1], R[parent, i, 2]
                for j in range(3):
                    R[k, i, j] = r0 * P[L + j] + r1 * P[L + 3 + j] + r2 * P[L + 6 + j]
                p[k, i] = p[parent, i] + r0 * P[t] + r1 * P[t + 1] + r2 * P[t + 2]
        a0, a1, a2 = P[ax], P[ax + 1], P[ax + 2]
        for i in range(3):
            z[k, i] = R[k, i, 0] * a0 + R[k, i, 1] * a1 + R[k, i, 2] * a2
        if I[2 + n + k] == REVOLUTE:
            # Rodrigues: E = 1 + s K + (1 - c) K^2 for the unit axis a (K = [a]x); then R = R0 E.
            c, s = np.cos(q[k]), np.sin(q[k])
            d = 1.0 - c
            e00, e01, e02 = 1.0 - d * (a1 * a1 + a2 * a2), -s * a2 + d * a0 * a1, s * a1 + d * a0 * a2
            e10, e11, e12 = s * a2 + d * a0 * a1, 1.0 - d * (a0 * a0 + a2 * a2), -s * a0 + d * a1 * a2
            e20, e21, e22 = -s * a1 + d * a0 * a2, s * a0 + d * a1 * a2, 1.0 - d * (a0 * a0 + a1 * a1)
            for i in range(3):
                r0, r1, r2 = R[k, i, 0], R[k, i, 1], R[k, i, 2]  # the placed frame, then E
                R[k, i, 0] = r0 * e00 + r1 * e10 + r2 * e20
                R[k, i, 1] = r0 * e01 + r1 * e11 + r2 * e21
                R[k, i, 2] = r0 * e02 + r1 * e12 + r2 * e22
        else:
            for i in range(3):
                p[k, i] += z[k, i] * q[k]


@_jit
def _tip(P, I, R, p, pt, Rt):
    """The tip frame's origin ``pt`` and rotation ``Rt`` in the base frame."""
    n, k = I[0], I[1]
    L, t = n * JOINT_SIZE + TIP_ROTATION, n * JOINT_SIZE + TIP_TRANSLATION
    for i in range(3):
        pt[i] = p[k, i] + R[k, i, 0] * P[t] + R[k, i, 1] * P[t + 1] + R[k, i, 2] * P[t + 2]
        for j in range(3):
            Rt[i, j] = R[k, i, 0] * P[L + j] + R[k, i, 1] * P[L + 3 + j] + R[k, i, 2] * P[L + 6 + j]


@_jit
def _jacobian(I, p, z, pt, J):
    """The tip's spatial Jacobian, ``LOCAL_WORLD_ALIGNED``: [z x (pt - p_k); z] turning, [z; 0] sliding."""
    n = I[0]
    for k in range(n):
        for i in range(6):
            J[i, k] = 0.0
        if I[2 + 2 * n + k] == 0:
            continue
        if I[2 + n + k] == REVOLUTE:
            c = _cross(z[k, 0], z[k, 1], z[k, 2], pt[0] - p[k, 0], pt[1] - p[k, 1], pt[2] - p[k, 2])
            for i in range(3):
                J[i, k] = c[i]
                J[3 + i, k] = z[k, i]
        else:
            for i in range(3):
                J[i, k] = z[k, i]


@_jit
def _motion(I, p, z, qd, qdd, w, alpha, a):
    """Angular velocity ``w``, angular acceleration ``alpha`` and origin acceleration ``a`` of each
    joint's link in the base frame (no gravity). The origins' velocities are not needed: the
    acceleration of a point fixed in a link follows from ``w`` and ``alpha`` alone."""
    n = I[0]
    for k in range(n):
        parent = I[2 + k]
        if parent < 0:
            for i in range(3):
                w[k, i] = alpha[k, i] = a[k, i] = 0.0
            zd = (0.0, 0.0, 0.0)
        else:
            r0, r1, r2 = p[k, 0] - p[parent, 0], p[k, 1] - p[parent, 1], p[k, 2] - p[parent, 2]
            w0, w1, w2 = w[parent, 0], w[parent, 1], w[parent, 2]
            t1 = _cross(w0, w1, w2, r0, r1, r2)  # w_p x r
            t2 = _cross(alpha[parent, 0], alpha[parent, 1], alpha[parent, 2], r0, r1, r2)
            t3 = _cross(w0, w1, w2, t1[0], t1[1], t1[2])  # w_p x (w_p x r)
            for i in range(3):
                w[k, i] = w[parent, i]
                alpha[k, i] = alpha[parent, i]
                a[k, i] = a[parent, i] + t2[i] + t3[i]
            zd = _cross(w0, w1, w2, z[k, 0], z[k, 1], z[k, 2])  # the axis turns with the parent
        if I[2 + n + k] == REVOLUTE:
            for i in range(3):
                w[k, i] += z[k, i] * qd[k]
                alpha[k, i] += zd[i] * qd[k] + z[k, i] * qdd[k]
        else:
            for i in range(3):  # sliding: the Coriolis term of the slide, 2 w_p x z qd
                a[k, i] += 2.0 * zd[i] * qd[k] + z[k, i] * qdd[k]


@_jit
def _rnea(P, I, R, p, z, qd, qdd, w, alpha, a, F, N, tau):
    """Joint torques for ``qdd`` at the motion ``w, alpha, a`` (Newton-Euler, gravity on every link),
    armature and viscous friction included."""
    n = I[0]
    g = n * JOINT_SIZE + GRAVITY
    for k in range(n):
        o = k * JOINT_SIZE
        m, c, Ic = P[o + MASS], o + COM, o + INERTIA
        rc0 = R[k, 0, 0] * P[c] + R[k, 0, 1] * P[c + 1] + R[k, 0, 2] * P[c + 2]
        rc1 = R[k, 1, 0] * P[c] + R[k, 1, 1] * P[c + 1] + R[k, 1, 2] * P[c + 2]
        rc2 = R[k, 2, 0] * P[c] + R[k, 2, 1] * P[c + 1] + R[k, 2, 2] * P[c + 2]
        w0, w1, w2 = w[k, 0], w[k, 1], w[k, 2]
        al0, al1, al2 = alpha[k, 0], alpha[k, 1], alpha[k, 2]
        t1 = _cross(al0, al1, al2, rc0, rc1, rc2)
        t2 = _cross(w0, w1, w2, rc0, rc1, rc2)
        t3 = _cross(w0, w1, w2, t2[0], t2[1], t2[2])
        for i in range(3):  # m times the centre of mass's acceleration, gravity as a base acceleration
            F[k, i] = m * (a[k, i] + t1[i] + t3[i] - P[g + i])
        # The moment about the centre of mass, R Ic R^T alpha + w x (R Ic R^T w), in the link's axes first.
        lw0 = R[k, 0, 0] * w0 + R[k, 1, 0] * w1 + R[k, 2, 0] * w2
        lw1 = R[k, 0, 1] * w0 + R[k, 1, 1] * w1 + R[k, 2, 1] * w2
        lw2 = R[k, 0, 2] * w0 + R[k, 1, 2] * w1 + R[k, 2, 2] * w2
        la0 = R[k, 0, 0] * al0 + R[k, 1, 0] * al1 + R[k, 2, 0] * al2
        la1 = R[k, 0, 1] * al0 + R[k, 1, 1] * al1 + R[k, 2, 1] * al2
        la2 = R[k, 0, 2] * al0 + R[k, 1, 2] * al1 + R[k, 2, 2] * al2
        h0 = P[Ic] * lw0 + P[Ic + 1] * lw1 + P[Ic + 2] * lw2
        h1 = P[Ic + 3] * lw0 + P[Ic + 4] * lw1 + P[Ic + 5] * lw2
        h2 = P[Ic + 6] * lw0 + P[Ic + 7] * lw1 + P[Ic + 8] * lw2
        e0 = P[Ic] * la0 + P[Ic + 1] * la1 + P[Ic + 2] * la2
        e1 = P[Ic + 3] * la0 + P[Ic + 4] * la1 + P[Ic + 5] * la2
        e2 = P[Ic + 6] * la0 + P[Ic + 7] * la1 + P[Ic + 8] * la2
        H0 = R[k, 0, 0] * h0 + R[k, 0, 1] * h1 + R[k, 0, 2] * h2
        H1 = R[k, 1, 0] * h0 + R[k, 1, 1] * h1 + R[k, 1, 2] * h2
        H2 = R[k, 2, 0] * h0 + R[k, 2, 1] * h1 + R[k, 2, 2] * h2
        gyro = _cross(w0, w1, w2, H0, H1, H2)
        lever = _cross(rc0, rc1, rc2, F[k, 0], F[k, 1], F[k, 2])
        N[k, 0] = R[k, 0, 0] * e0 + R[k, 0, 1] * e1 + R[k, 0, 2] * e2 + gyro[0] + lever[0]  # about the joint's origin
        N[k, 1] = R[k, 1, 0] * e0 + R[k, 1, 1] * e1 + R[k, 1, 2] * e2 + gyro[1] + lever[1]
        N[k, 2] = R[k, 2, 0] * e0 + R[k, 2, 1] * e1 + R[k, 2, 2] * e2 + gyro[2] + lever[2]
    for k in range(n - 1, -1, -1):
        o = k * JOINT_SIZE
        if I[2 + n + k] == REVOLUTE:
            tau[k] = z[k, 0] * N[k, 0] + z[k, 1] * N[k, 1] + z[k, 2] * N[k, 2]
        else:
            tau[k] = z[k, 0] * F[k, 0] + z[k, 1] * F[k, 1] + z[k, 2] * F[k, 2]
        tau[k] += P[o + ARMATURE] * qdd[k] + P[o + FRICTION] * qd[k]
        parent = I[2 + k]
        if parent >= 0:
            lever = _cross(p[k, 0] - p[parent, 0], p[k, 1] - p[parent, 1], p[k, 2] - p[parent, 2],
                           F[k, 0], F[k, 1], F[k, 2])
            for i in range(3):
                F[parent, i] += F[k, i]
                N[parent, i] += N[k, i] + lever[i]


@_jit
def _bodies(P, I, R, p, z, X):
    """Each link's 6x6 spatial inertia about the base origin (angular rows first) into ``X[k, :6]``
    and its joint's motion subspace there into ``X[k, 6]``: ``[z; p x z]`` turning, ``[0; z]`` sliding."""
    n = I[0]
    for k in range(n):
        o = k * JOINT_SIZE
        m, com, Ib = P[o + MASS], o + COM, o + INERTIA
        c0 = p[k, 0] + R[k, 0, 0] * P[com] + R[k, 0, 1] * P[com + 1] + R[k, 0, 2] * P[com + 2]
        c1 = p[k, 1] + R[k, 1, 0] * P[com] + R[k, 1, 1] * P[com + 1] + R[k, 1, 2] * P[com + 2]
        c2 = p[k, 2] + R[k, 2, 0] * P[com] + R[k, 2, 1] * P[com + 1] + R[k, 2, 2] * P[com + 2]
        cc = c0 * c0 + c1 * c1 + c2 * c2
        for i in range(3):
            for j in range(3):  # R Ib R^T
                X[k, i, j] = (R[k, i, 0] * (P[Ib] * R[k, j, 0] + P[Ib + 1] * R[k, j, 1] + P[Ib + 2] * R[k, j, 2])
                           + R[k, i, 1] * (P[Ib + 3] * R[k, j, 0] + P[Ib + 4] * R[k, j, 1] + P[Ib + 5] * R[k, j, 2])
                           + R[k, i, 2] * (P[Ib + 6] * R[k, j, 0] + P[Ib + 7] * R[k, j, 1] + P[Ib + 8] * R[k, j, 2]))
                X[k, 3 + i, 3 + j] = 0.0
        # + m ((c.c) 1 - c c^T); m [c]x upper right, its transpose lower left; m 1
        X[k, 0, 0] += m * (cc - c0 * c0)
        X[k, 1, 1] += m * (cc - c1 * c1)
        X[k, 2, 2] += m * (cc - c2 * c2)
        X[k, 0, 1] -= m * c0 * c1
        X[k, 1, 0] -= m * c0 * c1
        X[k, 0, 2] -= m * c0 * c2
        X[k, 2, 0] -= m * c0 * c2
        X[k, 1, 2] -= m * c1 * c2
        X[k, 2, 1] -= m * c1 * c2
        X[k, 0, 3], X[k, 0, 4], X[k, 0, 5] = 0.0, -m * c2, m * c1
        X[k, 1, 3], X[k, 1, 4], X[k, 1, 5] = m * c2, 0.0, -m * c0
        X[k, 2, 3], X[k, 2, 4], X[k, 2, 5] = -m * c1, m * c0, 0.0
        for i in range(3):
            for j in range(3):
                X[k, 3 + j, i] = X[k, i, 3 + j]
            X[k, 3 + i, 3 + i] = m
    for k in range(n):
        if I[2 + n + k] == REVOLUTE:
            pz = _cross(p[k, 0], p[k, 1], p[k, 2], z[k, 0], z[k, 1], z[k, 2])  # velocity at the base origin
            for i in range(3):
                X[k, 6, i], X[k, 6, 3 + i] = z[k, i], pz[i]
        else:
            for i in range(3):
                X[k, 6, i], X[k, 6, 3 + i] = 0.0, z[k, i]


@_jit
def _crba(P, I, R, p, z, X, M):
    """``M`` by composite rigid bodies: the links' spatial inertias (:func:`_bodies`) summed from
    the leaves; ``M[j, k] = S_j . (Ic_k S_k)`` for ``j`` on ``k``'s path, zero between branches."""
    n = I[0]
    _bodies(P, I, R, p, z, X)
    for k in range(n - 1, -1, -1):
        parent = I[2 + k]
        if parent >= 0:
            for i in range(6):
                for j in range(6):
                    X[parent, i, j] += X[k, i, j]
    for k in range(n):
        for j in range(n):
            M[k, j] = 0.0
    for k in range(n):
        f = X[k, 7]  # Ic_k S_k
        for i in range(6):
            f[i] = _row_dot(X, k, i, X[k, 6])
        j = k
        while j >= 0:
            value = _dot6(X[j, 6], f)
            M[j, k] = value
            M[k, j] = value
            j = I[2 + j]
        M[k, k] += P[k * JOINT_SIZE + ARMATURE]


@_jit
def _aba(P, I, R, p, z, X, qd, u, free, scalars, qdd):
    """Forward dynamics by articulated bodies, in the base frame about its origin: ``qdd`` under the
    joint torques ``u`` (viscous friction and armature from ``P``, gravity as the base's
    acceleration), the joints where ``free`` is 0 held (their ``qdd`` zero, their articulated
    inertia passed on whole). ``X[k]`` rows: 0-5 articulated inertia, 6 the subspace ``S``, 7 the
    velocity ``v``, 8 the bias acceleration ``c = v x S qd``, 9 the bias force, 10 ``U = IA S``,
    11 the acceleration; ``scalars`` (2, n): ``u - S . pA`` and ``D = S . U``."""
    n = I[0]
    g = n * JOINT_SIZE + GRAVITY
    _bodies(P, I, R, p, z, X)
    for k in range(n):
        parent = I[2 + k]
        S, v, c, pA = X[k, 6], X[k, 7], X[k, 8], X[k, 9]
        for i in range(6):
            v[i] = S[i] * qd[k] + (X[parent, 7, i] if parent >= 0 else 0.0)
        # c = v x_m (S qd): (w x s_w, w x s_v + v0 x s_w) qd
        t1 = _cross(v[0], v[1], v[2], S[0], S[1], S[2])
        t2 = _cross(v[0], v[1], v[2], S[3], S[4], S[5])
        t3 = _cross(v[3], v[4], v[5], S[0], S[1], S[2])
        for i in range(3):
            c[i] = t1[i] * qd[k]
            c[3 + i] = (t2[i] + t3[i]) * qd[k]
        # pA = v x_f (I v): (w x h_n + v0 x h_f, w x h_f) for h = I v
        h0 = _row_dot(X, k, 0, v)
        h1 = _row_dot(X, k, 1, v)
        h2 = _row_dot(X, k, 2, v)
        h3 = _row_dot(X, k, 3, v)
        h4 = _row_dot(X, k, 4, v)
        h5 = _row_dot(X, k, 5, v)
        t1 = _cross(v[0], v[1], v[2], h0, h1, h2)
        t2 = _cross(v[3], v[4], v[5], h3, h4, h5)
        t3 = _cross(v[0], v[1], v[2], h3, h4, h5)
        for i in range(3):
            pA[i] = t1[i] + t2[i]
            pA[3 + i] = t3[i]
    for k in range(n - 1, -1, -1):
        o = k * JOINT_SIZE
        parent = I[2 + k]
        S, c, pA, U = X[k, 6], X[k, 8], X[k, 9], X[k, 10]
        for i in range(6):
            U[i] = _row_dot(X, k, i, S)
        if free[k]:
            D = _dot6(S, U) + P[o + ARMATURE]
            uk = u[k] - P[o + FRICTION] * qd[k] - _dot6(S, pA)
            scalars[0, k], scalars[1, k] = uk, D
            for i in range(6):  # the articulated inertia seen through the joint: IA - U U^T / D
                for j in range(6):
                    X[k, i, j] -= U[i] * U[j] / D
        if parent < 0:
            continue
        for i in range(6):  # what the parent feels: Ia, and pa = pA + Ia c (+ U u / D through a free joint)
            total = pA[i] + _row_dot(X, k, i, c)
            if free[k]:
                total += U[i] * scalars[0, k] / scalars[1, k]
            X[parent, 9, i] += total
            for j in range(6):
                X[parent, i, j] += X[k, i, j]
    for k in range(n):
        parent = I[2 + k]
        S, c, U, acc = X[k, 6], X[k, 8], X[k, 10], X[k, 11]
        for i in range(6):
            acc[i] = c[i] + (X[parent, 11, i] if parent >= 0 else 0.0)
        if parent < 0:  # gravity: the base accelerates up at -g
            for i in range(3):
                acc[3 + i] -= P[g + i]
        if free[k]:
            qdd[k] = (scalars[0, k] - _dot6(U, acc)) / scalars[1, k]
            for i in range(6):
                acc[i] += S[i] * qdd[k]
        else:
            qdd[k] = 0.0


@_jit
def _tip_acceleration(I, p, w, alpha, a, pt, out):
    """The tip's classical acceleration [linear; angular] from its joint's motion (no gravity)."""
    k = I[1]
    r0, r1, r2 = pt[0] - p[k, 0], pt[1] - p[k, 1], pt[2] - p[k, 2]
    t1 = _cross(alpha[k, 0], alpha[k, 1], alpha[k, 2], r0, r1, r2)
    t2 = _cross(w[k, 0], w[k, 1], w[k, 2], r0, r1, r2)
    t3 = _cross(w[k, 0], w[k, 1], w[k, 2], t2[0], t2[1], t2[2])
    for i in range(3):
        out[i] = a[k, i] + t1[i] + t3[i]
        out[3 + i] = alpha[k, i]


@_jit
def _dynamics_into(P, I, R, V, X, Y, q, qd, qdd, b):
    """Kinematics, motion at ``qdd``, ``M`` (into ``Y[:n]``) and the torques for ``qdd`` (into ``b``)."""
    n = I[0]
    p, z, w, alpha, a, F, N = V[0], V[1], V[2], V[4], V[5], V[6], V[7]
    _kinematics(P, I, q, R, p, z)
    _motion(I, p, z, qd, qdd, w, alpha, a)
    _crba(P, I, R, p, z, X, Y[:n])
    _rnea(P, I, R, p, z, qd, qdd, w, alpha, a, F, N, b)


@_jit
def terms_into(P, I, R, V, X, Y, q, qd, J, Jdqd):
    """``M`` (into ``Y[:n]``), ``b`` (into ``Y[2 n + 1]``), ``J`` and ``Jdqd`` at ``(q, qd)``."""
    n = I[0]
    zero = Y[2 * n]
    zero[:] = 0.0
    _dynamics_into(P, I, R, V, X, Y, q, qd, zero, Y[2 * n + 1])
    tip = V[8]
    _tip(P, I, R, V[0], tip[0], tip[1:4])
    _jacobian(I, V[0], V[1], tip[0], J)
    _tip_acceleration(I, V[0], V[2], V[4], V[5], tip[0], Jdqd)


@_jit
def terms(P, I, R, V, X, Y, q, qd):
    """``(M, b, J, Jdqd)`` of :class:`~passivearm.models.base.Terms` (fresh arrays)."""
    n = I[0]
    J, Jdqd = np.empty((6, n)), np.empty(6)
    terms_into(P, I, R, V, X, Y, q, qd, J, Jdqd)
    return Y[:n].copy(), Y[2 * n + 1].copy(), J, Jdqd


@_jit
def tip_state(P, I, R, V, q):
    """The tip's position (3,), rotation (3, 3) and spatial Jacobian (6, n) at ``q`` (fresh arrays)."""
    n = I[0]
    p, z = V[0], V[1]
    _kinematics(P, I, q, R, p, z)
    pt, Rt, J = np.empty(3), np.empty((3, 3)), np.empty((6, n))
    _tip(P, I, R, p, pt, Rt)
    _jacobian(I, p, z, pt, J)
    return pt, Rt, J


@_jit
def coordinate_readout(P, I, R, V, S, E, q, qd, out):
    """Values (``out[0]``) and rates (``out[1]``) of the coordinates ``S [tip position; 0] + E q``
    and ``(S J + E) qd`` (:class:`~passivearm.coordinates.CoordinateSet`'s ``S`` (k, 6) and ``E``
    (k, n)): a control loop's readout in one call. Rotation rows' values are the caller's (they
    need ``log3``); their rates are the tip's angular velocity components."""
    n, k = I[0], S.shape[0]
    p, z = V[0], V[1]
    _kinematics(P, I, q, R, p, z)
    pt, Rt = V[8, 0], V[8, 1:4]
    _tip(P, I, R, p, pt, Rt)
    J = np.empty((6, n))
    _jacobian(I, p, z, pt, J)
    for i in range(k):
        value = S[i, 0] * pt[0] + S[i, 1] * pt[1] + S[i, 2] * pt[2]
        rate = 0.0
        for j in range(n):
            value += E[i, j] * q[j]
            column = E[i, j]
            for a in range(6):
                column += S[i, a] * J[a, j]
            rate += column * qd[j]
        out[0, i] = value
        out[1, i] = rate


@_jit
def tip_poses(P, I, R, V, Q):
    """The tip's positions (N, 3) and rotations (N, 3, 3) at the rows of ``Q`` (N, n): a run's record."""
    rows = Q.shape[0]
    positions, rotations = np.empty((rows, 3)), np.empty((rows, 3, 3))
    for row in range(rows):
        _kinematics(P, I, Q[row], R, V[0], V[1])
        _tip(P, I, R, V[0], positions[row], rotations[row])
    return positions, rotations


@_jit
def _forward(P, I, R, V, X, Y, q, qd, u, free, qdd):
    n = I[0]
    _kinematics(P, I, q, R, V[0], V[1])
    _aba(P, I, R, V[0], V[1], X, qd, u, free, Y[n:n + 2], qdd)


@_jit
def forward_dynamics(P, I, R, V, X, Y, q, qd, u, free):
    """Joint accelerations under ``u`` with the joints where ``free`` is 0 held (a fresh array)."""
    qdd = np.empty(I[0])
    _forward(P, I, R, V, X, Y, q, qd, u, free, qdd)
    return qdd


@_jit
def mass_matrix(P, I, R, V, X, Y, q):
    """``M(q)`` (a fresh array)."""
    n = I[0]
    _kinematics(P, I, q, R, V[0], V[1])
    M = np.empty((n, n))
    _crba(P, I, R, V[0], V[1], X, M)
    return M


@_jit
def inverse_dynamics(P, I, R, V, X, Y, q, qd, qdd):
    """Joint torques for ``qdd`` (Pinocchio's ``rnea`` plus the viscous friction; a fresh array)."""
    tau = np.empty(I[0])
    _dynamics_into(P, I, R, V, X, Y, q, qd, qdd, tau)
    return tau


@_jit
def advance(P, I, R, V, X, Y, q, qd, command, active, effort, coulomb, smoothing, h, substeps, free):
    """``substeps`` RK4 steps of length ``h``: the stages of :func:`passivearm.sim.integrate.rk4_step`
    with the torques ``u - coulomb tanh(qd / smoothing)``, held joints (``free[k] == 0``) still.
    ``u`` is zero but at the joints ``active``, where it is ``command`` clamped at ``effort``.
    Returns fresh ``(q, qd)``."""
    n = I[0]
    q, qd = q.copy(), qd.copy()
    o = 2 * n + 3
    k1, k2, k3, k4, x = Y[o], Y[o + 1], Y[o + 2], Y[o + 3], Y[o + 4]
    v2, v3, xd, tau, u = Y[o + 5], Y[o + 6], Y[o + 7], Y[o + 8], Y[o + 9]
    u[:] = 0.0
    for i in range(len(active)):
        value, limit = command[i], effort[i]
        if value > limit:  # comparisons, not min/max: a NaN command stays NaN
            value = limit
        elif value < -limit:
            value = -limit
        u[active[i]] = value
    half, sixth = 0.5 * h, h / 6.0
    for _ in range(substeps):
        _torques(u, coulomb, smoothing, qd, tau)
        _forward(P, I, R, V, X, Y, q, qd, tau, free, k1)
        for i in range(n):
            x[i] = q[i] + half * qd[i]
            v2[i] = qd[i] + half * k1[i]
        _torques(u, coulomb, smoothing, v2, tau)
        _forward(P, I, R, V, X, Y, x, v2, tau, free, k2)
        for i in range(n):
            x[i] = q[i] + half * v2[i]
            v3[i] = qd[i] + half * k2[i]
        _torques(u, coulomb, smoothing, v3, tau)
        _forward(P, I, R, V, X, Y, x, v3, tau, free, k3)
        for i in range(n):
            x[i] = q[i] + h * v3[i]
            xd[i] = qd[i] + h * k3[i]
        _torques(u, coulomb, smoothing, xd, tau)
        _forward(P, I, R, V, X, Y, x, xd, tau, free, k4)
        for i in range(n):
            q[i] = q[i] + sixth * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + xd[i])
            qd[i] = qd[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            if not free[i]:
                qd[i] = 0.0
    return q, qd


@_jit
def _torques(u, coulomb, smoothing, qd, tau):
    for i in range(len(u)):
        tau[i] = u[i] - coulomb[i] * np.tanh(qd[i] / smoothing) if coulomb[i] != 0.0 else u[i]


class CompiledTree:
    """One arm's model for the kernels and its scratch space: pass ``*arrays`` first to a kernel.

    Parameters
    ----------
    P, I : ndarray
        From :func:`tree_arrays`.

    Attributes
    ----------
    arrays : tuple
        ``(P, I, R, V, X, Y)``.
    n : int
        Number of joints.
    """

    __slots__ = ("arrays", "n")

    def __init__(self, P: np.ndarray, I: np.ndarray):
        self.n = int(I[0])
        self.arrays = (P, I, *workspace(self.n))
