"""Compiled kernel of the path IK: serial-chain kinematics and the hot loop, with numba.

:mod:`~sprayplan.kinematics.ik` imports this module only when it uses the kernel, so
``import sprayplan`` does not import numba. What the first use costs a process (2-core
machine): numba's import (0.1 s) and loading the compiled functions from numba's cache
(0.17 s, most of it numba's own start-up). They are compiled at install time by
``python -m sprayplan.warmup`` (beside the stage kernels, 61-74 s on an empty cache), cached in
``__pycache__`` beside this file or numba's user-wide cache; where neither is writable,
:data:`CACHED`, AUTO never loads them.

The kernel repeats, operation for operation, the floating-point arithmetic of the code it
replaces, so that both give the same bits (tested in ``tests/test_ik_kernel.py``):

* forward kinematics and the ``LOCAL_WORLD_ALIGNED`` TCP Jacobian as pinocchio computes them
  (``computeFrameJacobian``: the joint transforms of each joint model, then the products of
  placements; in Eigen's 3 x 3 products, rows 0 and 1 are summed left to right and row 2 as
  ``a0 b0 + (a1 b1 + a2 b2)``);
* pinocchio's ``log3`` (renormalisation, trace, Taylor branch and the branch near pi);
* NumPy's ``R_target @ R.T``, which OpenBLAS computes with fused multiply-adds
  (:func:`product_mode` checks that at load time and the IK falls back to pinocchio if NumPy
  differs);
* the hot loop's 6 x 6 LU solve through the same LAPACK ``dgesv`` as
  ``scipy.linalg.lapack.dgesv``;
* the rates' solves (``q'(s) = J^-1 x tangent`` at every sample) by the project's own
  elimination, :func:`sprayplan.kinematics.ik.solve_square`, operation for operation (no
  LAPACK on either side: the same bits on any machine, and 3x faster than NumPy's loop of
  LAPACK calls).

Joint kinds are those of :class:`sprayplan.kinematics.robot.SerialChain`.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from llvmlite import binding as _llvm
from llvmlite import ir as _ir
from numba import types
from numba.extending import get_cython_function_address, intrinsic

__all__ = ["CACHED", "Kernel", "product_mode"]

#: Whether numba caches the compiled functions (a writable cache directory exists); if not,
#: they are compiled in every process that uses them.
CACHED = True

# LAPACK's dgesv, the one behind scipy.linalg.lapack.dgesv, called by name from compiled
# code (a name, not an address: numba can cache the functions that call it)
_llvm.add_symbol(
    "sprayplan_dgesv", get_cython_function_address("scipy.linalg.cython_lapack", "dgesv")
)
_INT_P = types.CPointer(types.intc)
_DBL_P = types.CPointer(types.float64)
_dgesv = types.ExternalFunction(
    "sprayplan_dgesv", types.void(_INT_P, _INT_P, _DBL_P, _INT_P, _INT_P, _DBL_P, _INT_P, _INT_P)
)

_EPS = float(np.finfo(float).eps)
_PREC = _EPS ** (1.0 / 3.0)  # pinocchio's TaylorSeriesExpansion<double>::precision<2>()


def _jit(func=None, *, inline: str = "never"):
    """``numba.njit(cache=True)(func)``, or uncached where no cache directory is writable.

    Numba looks for a writable ``__pycache__`` beside this file, then for its user-wide cache
    directory (``NUMBA_CACHE_DIR`` or the user's cache folder), and raises ``RuntimeError``
    when neither works (a read-only install run by a user without a home directory): then the
    kernel is compiled in every process instead. No numba setting is changed. The small
    helpers are inlined in numba's IR (``inline="always"``): a call that passes arrays costs
    reference counting, more than the helper's arithmetic.
    """
    global CACHED
    if func is None:
        return lambda f: _jit(f, inline=inline)
    try:
        return numba.njit(cache=True, inline=inline)(func)
    except RuntimeError:
        CACHED = False
        return numba.njit(cache=False, inline=inline)(func)


@intrinsic
def _fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (LLVM's fma; the hardware instruction where there is one)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        dbl = _ir.DoubleType()
        fnty = _ir.FunctionType(dbl, [dbl, dbl, dbl])
        fn = builder.module.declare_intrinsic("llvm.fma", [dbl], fnty)
        return builder.call(fn, args)

    return sig, codegen


# ---------------------------------------------------------------------- Eigen's small products
# The helpers address matrices as (stack, index) pairs, never as views: in compiled code a view
# costs reference counting, more than a 3 x 3 product.
@_jit(inline="always")
def _row(A, a, i, b0, b1, b2):
    """Row ``i`` of Eigen's ``A[a] @ b``: rows 0-1 summed left to right, row 2 as pairs."""
    if i < 2:
        return (A[a, i, 0] * b0 + A[a, i, 1] * b1) + A[a, i, 2] * b2
    return A[a, i, 0] * b0 + (A[a, i, 1] * b1 + A[a, i, 2] * b2)


@_jit(inline="always")
def _mul33(A, a, B, b, C, c):
    """``C[c] = A[a] @ B[b]`` (3 x 3), in pinocchio's (Eigen's) order of operations."""
    for j in range(3):
        b0, b1, b2 = B[b, 0, j], B[b, 1, j], B[b, 2, j]
        r0, r1, r2 = _row(A, a, 0, b0, b1, b2), _row(A, a, 1, b0, b1, b2), _row(A, a, 2, b0, b1, b2)
        C[c, 0, j], C[c, 1, j], C[c, 2, j] = r0, r1, r2


@_jit(inline="always")
def _affine(A, a, p, pa, b0, b1, b2, out, o):
    """``out[o] = p[pa] + A[a] @ (b0, b1, b2)``, in Eigen's order."""
    r0, r1, r2 = _row(A, a, 0, b0, b1, b2), _row(A, a, 1, b0, b1, b2), _row(A, a, 2, b0, b1, b2)
    out[o, 0], out[o, 1], out[o, 2] = p[pa, 0] + r0, p[pa, 1] + r1, p[pa, 2] + r2


@_jit(inline="always")
def _cross_cols(R, r, a, b, c):
    """Column ``c`` of ``R[r]`` = column ``a`` x column ``b`` (Eigen's ``cross``)."""
    x0, x1, x2 = R[r, 0, a], R[r, 1, a], R[r, 2, a]
    y0, y1, y2 = R[r, 0, b], R[r, 1, b], R[r, 2, b]
    R[r, 0, c] = x1 * y2 - x2 * y1
    R[r, 1, c] = x2 * y0 - x0 * y2
    R[r, 2, c] = x0 * y1 - x1 * y0


@_jit(inline="always")
def _norm3(x0, x1, x2):
    """Eigen's ``norm()`` of a 3-vector: ``sqrt((x0^2 + x1^2) + x2^2)``."""
    return math.sqrt((x0 * x0 + x1 * x1) + x2 * x2)


# ---------------------------------------------------------------------- kinematics
@_jit(inline="always")
def _joint_transform(kind, axis, rot, trans, j, qj, W, V):
    """Placement of joint ``j`` in its parent at position ``qj``: pinocchio's ``liMi``.

    Into ``W[0]`` (rotation) and ``V[0]`` (translation); ``W[1]`` is scratch space.
    ``rot[j], trans[j]`` are the joint's fixed placement (``model.jointPlacements``).
    """
    if kind <= 2:  # revolute about a frame axis (TransformRevolute::se3Action)
        s, c = math.sin(qj), math.cos(qj)
        # the axis column stays, the next one turns, the third is their cross product
        a, t, x = kind, (kind + 1) % 3, (kind + 2) % 3
        for i in range(3):
            W[0, i, a] = rot[j, i, a]
            W[0, i, t] = c * rot[j, i, t] + s * rot[j, i, x]
        _cross_cols(W, 0, a, t, x)
        V[0, 0], V[0, 1], V[0, 2] = trans[j, 0], trans[j, 1], trans[j, 2]
    elif kind == 3:  # revolute about any axis: placement * SE3(toRotationMatrix(axis, q), 0)
        s, c = math.sin(qj), math.cos(qj)
        ax0, ax1, ax2 = axis[j, 0], axis[j, 1], axis[j, 2]
        sa0, sa1, sa2 = s * ax0, s * ax1, s * ax2
        c1 = 1.0 - c
        ca0, ca1, ca2 = c1 * ax0, c1 * ax1, c1 * ax2
        tmp = ca0 * ax1
        W[1, 0, 1] = tmp - sa2
        W[1, 1, 0] = tmp + sa2
        tmp = ca0 * ax2
        W[1, 0, 2] = tmp + sa1
        W[1, 2, 0] = tmp - sa1
        tmp = ca1 * ax2
        W[1, 1, 2] = tmp - sa0
        W[1, 2, 1] = tmp + sa0
        W[1, 0, 0] = ca0 * ax0 + c
        W[1, 1, 1] = ca1 * ax1 + c
        W[1, 2, 2] = ca2 * ax2 + c
        _mul33(rot, j, W, 1, W, 0)
        _affine(rot, j, trans, j, 0.0, 0.0, 0.0, V, 0)
    elif kind <= 6:  # prismatic along a frame axis (TransformPrismatic::se3Action)
        a = kind - 4
        for i in range(3):
            for k in range(3):
                W[0, i, k] = rot[j, i, k]
            V[0, i] = trans[j, i] + rot[j, i, a] * qj
    else:  # prismatic along any axis (TransformTranslation::se3Action)
        for i in range(3):
            for k in range(3):
                W[0, i, k] = rot[j, i, k]
        _affine(rot, j, trans, j, axis[j, 0] * qj, axis[j, 1] * qj, axis[j, 2] * qj, V, 0)


@_jit(inline="always")
def _fk(rot, trans, kind, axis, frot, ftrans, nj, Q, k, oR, op, W, V):
    """Forward kinematics at ``Q[k]``: joint placements and the TCP's pose.

    Joint placements into ``oR, op`` (n, 3, 3), (n, 3), the TCP's rotation into ``W[2]`` and
    its position into ``V[2]``; ``W[0:2]`` and ``V[0:2]`` are scratch space. Only the ``nj``
    joints that move the TCP are computed.
    """
    for j in range(nj):
        _joint_transform(kind[j], axis, rot, trans, j, Q[k, j], W, V)
        if j == 0:
            for i in range(3):
                for c in range(3):
                    oR[0, i, c] = W[0, i, c]
                op[0, i] = V[0, i]
        else:
            _mul33(oR, j - 1, W, 0, oR, j)
            _affine(oR, j - 1, op, j - 1, V[0, 0], V[0, 1], V[0, 2], op, j)
    if nj == 0:
        for i in range(3):
            for c in range(3):
                W[2, i, c] = frot[0, i, c]
            V[2, i] = ftrans[0, i]
    else:
        _mul33(oR, nj - 1, frot, 0, W, 2)
        _affine(oR, nj - 1, op, nj - 1, ftrans[0, 0], ftrans[0, 1], ftrans[0, 2], V, 2)


@_jit(inline="always")
def _jacobian(kind, axis, nj, oR, op, V, J, jk):
    """TCP Jacobian ``J[jk]`` (6, n), ``LOCAL_WORLD_ALIGNED``, from :func:`_fk`'s output.

    ``oR, op`` are the joint placements, ``V[2]`` the TCP's position.
    """
    n = J.shape[2]
    for j in range(n):
        for i in range(6):
            J[jk, i, j] = 0.0
    for j in range(nj):
        k = kind[j]
        if k <= 2 or (k >= 4 and k <= 6):
            a = k % 4
            w0, w1, w2 = oR[j, 0, a], oR[j, 1, a], oR[j, 2, a]
        else:
            ax0, ax1, ax2 = axis[j, 0], axis[j, 1], axis[j, 2]
            w0 = _row(oR, j, 0, ax0, ax1, ax2)
            w1 = _row(oR, j, 1, ax0, ax1, ax2)
            w2 = _row(oR, j, 2, ax0, ax1, ax2)
        if k <= 3:  # revolute: [p x w; w], p from the TCP to the joint
            d0, d1, d2 = op[j, 0] - V[2, 0], op[j, 1] - V[2, 1], op[j, 2] - V[2, 2]
            J[jk, 0, j] = d1 * w2 - d2 * w1
            J[jk, 1, j] = d2 * w0 - d0 * w2
            J[jk, 2, j] = d0 * w1 - d1 * w0
            J[jk, 3, j], J[jk, 4, j], J[jk, 5, j] = w0, w1, w2
        else:  # prismatic: [w; 0]
            J[jk, 0, j], J[jk, 1, j], J[jk, 2, j] = w0, w1, w2


@_jit
def _sigma_bound(J, k, A):
    """A lower bound of the smallest singular value of ``J[k]`` (6, 6): ``|det J| / |J|_F^5``.

    As ``sigma_min >= |det J| / sigma_max^5``; the determinant by an LU with partial
    pivoting in ``A`` (6, 6) (scratch). Only compared with thresholds far above its rounding.
    """
    fro2 = 0.0
    for i in range(6):
        for j in range(6):
            A[i, j] = J[k, i, j]
            fro2 += A[i, j] * A[i, j]
    det = 1.0
    for c in range(6):
        p = c
        for i in range(c + 1, 6):
            if abs(A[i, c]) > abs(A[p, c]):
                p = i
        if A[p, c] == 0.0:
            return 0.0
        if p != c:
            det = -det
            for j in range(6):
                A[c, j], A[p, j] = A[p, j], A[c, j]
        det *= A[c, c]
        for i in range(c + 1, 6):
            f = A[i, c] / A[c, c]
            for j in range(c + 1, 6):
                A[i, j] -= f * A[c, j]
    fro = math.sqrt(fro2)
    return abs(det) / fro**5


@_jit
def fk_jacobians(rot, trans, kind, axis, frot, ftrans, nj, Q, pos, R_out, jac, bound):
    """TCP positions (m, 3), rotations (m, 3, 3) and Jacobians (m, 6, n) at every row of Q.

    With 6 joints, also :func:`_sigma_bound` of each Jacobian into ``bound`` (m,) (else 0).
    """
    n = Q.shape[1]
    oR = np.empty((n, 3, 3))
    op = np.empty((n, 3))
    W = np.empty((3, 3, 3))
    V = np.empty((3, 3))
    A = np.empty((6, 6))
    for k in range(Q.shape[0]):
        _fk(rot, trans, kind, axis, frot, ftrans, nj, Q, k, oR, op, W, V)
        _jacobian(kind, axis, nj, oR, op, V, jac, k)
        for i in range(3):
            for c in range(3):
                R_out[k, i, c] = W[2, i, c]
            pos[k, i] = V[2, i]
        bound[k] = _sigma_bound(jac, k, A) if n == 6 else 0.0


@_jit
def solve_square(A, b, out):
    """``out[k]`` with ``A[k] out[k] = b[k]``: A (m, n, n), b and out (m, n).

    Gaussian elimination with partial pivoting (the first of equal pivots), then back
    substitution summed left to right: the operations of
    :func:`sprayplan.kinematics.ik.solve_square`, one sample at a time, the same bits.
    """
    m, n = b.shape
    M = np.empty((n, n))
    y = np.empty(n)
    for s in range(m):
        for i in range(n):
            y[i] = b[s, i]
            for j in range(n):
                M[i, j] = A[s, i, j]
        for c in range(n):
            p = c
            best = abs(M[c, c])
            for i in range(c + 1, n):
                if abs(M[i, c]) > best:
                    best = abs(M[i, c])
                    p = i
            if p != c:
                for j in range(n):
                    M[c, j], M[p, j] = M[p, j], M[c, j]
                y[c], y[p] = y[p], y[c]
            for i in range(c + 1, n):
                f = M[i, c] / M[c, c]
                for j in range(c + 1, n):
                    M[i, j] = M[i, j] - f * M[c, j]
                y[i] = y[i] - f * y[c]
        for i in range(n - 1, -1, -1):
            acc = y[i]
            for j in range(i + 1, n):
                acc = acc - M[i, j] * y[j]
            y[i] = acc / M[i, i]
        for i in range(n):
            out[s, i] = y[i]


@_jit
def orthonormal(E, tol):
    """Whether every E[k] (m, 3, 3) has ``|E E^T - I| <= tol`` entrywise and ``det E > 0``."""
    for k in range(E.shape[0]):
        for i in range(3):
            for j in range(3):
                g = E[k, i, 0] * E[k, j, 0] + E[k, i, 1] * E[k, j, 1] + E[k, i, 2] * E[k, j, 2]
                if abs(g - (1.0 if i == j else 0.0)) > tol:
                    return False
        det = (
            E[k, 0, 0] * (E[k, 1, 1] * E[k, 2, 2] - E[k, 1, 2] * E[k, 2, 1])
            - E[k, 0, 1] * (E[k, 1, 0] * E[k, 2, 2] - E[k, 1, 2] * E[k, 2, 0])
            + E[k, 0, 2] * (E[k, 1, 0] * E[k, 2, 1] - E[k, 1, 1] * E[k, 2, 0])
        )
        if not det > 0.0:
            return False
    return True


# ---------------------------------------------------------------------- rotation error
@_jit
def _rot_error(A, a, B, b, mode, E, e):
    """``E[e] = A[a] @ B[b].T`` as NumPy computes it.

    Mode 0: OpenBLAS's fused multiply-adds along the inner index; mode 1: plain products
    summed left to right.
    """
    for i in range(3):
        for j in range(3):
            if mode == 0:
                E[e, i, j] = _fma(
                    A[a, i, 2], B[b, j, 2], _fma(A[a, i, 1], B[b, j, 1], A[a, i, 0] * B[b, j, 0])
                )
            else:
                first = A[a, i, 0] * B[b, j, 0] + A[a, i, 1] * B[b, j, 1]
                E[e, i, j] = first + A[a, i, 2] * B[b, j, 2]


@_jit
def _theta_axis(i0, val, R, r):
    """Pinocchio's ``internal::compute_theta_axis`` on ``R[r]``: (angle, unit axis)."""
    i1 = (i0 + 1) % 3
    i2 = (i0 + 2) % 3
    sign = 1.0 if R[r, i2, i1] >= R[r, i1, i2] else -1.0
    s = math.sqrt(val + _EPS + _EPS * _EPS) * sign
    ax = np.empty(3)  # only near pi: the allocation does not matter
    ax[i0] = s / 2.0
    ax[i1] = 1.0 / (2.0 * s) * (R[r, i1, i0] + R[r, i0, i1])
    ax[i2] = 1.0 / (2.0 * s) * (R[r, i2, i0] + R[r, i0, i2])
    w = 1.0 / (2.0 * s) * (R[r, i2, i1] - R[r, i1, i2])
    norm = _norm3(ax[0], ax[1], ax[2])
    angle = 2.0 * math.atan2(norm, w)
    return angle, ax[0] / norm, ax[1] / norm, ax[2] / norm


@_jit
def _log3(R, r, W, w):
    """Pinocchio's ``log3`` of ``R[r]``: the rotation vector (3 floats) [rad].

    ``W[w]`` is scratch space.
    """
    n0 = _norm3(R[r, 0, 0], R[r, 1, 0], R[r, 2, 0])
    n1 = _norm3(R[r, 0, 1], R[r, 1, 1], R[r, 2, 1])
    for i in range(3):
        W[w, i, 0] = R[r, i, 0] / n0
        W[w, i, 1] = R[r, i, 1] / n1
    _cross_cols(W, w, 0, 1, 2)
    _cross_cols(W, w, 1, 2, 0)
    tr = W[w, 0, 0] + (W[w, 1, 1] + W[w, 2, 2])
    cos_value = (tr - 1.0) / 2.0
    if cos_value < -1.0 + _PREC:  # near pi: the axis from the largest diagonal entry
        v0 = 2.0 * W[w, 0, 0] - tr + 1.0
        v1 = 2.0 * W[w, 1, 1] - tr + 1.0
        v2 = 2.0 * W[w, 2, 2] - tr + 1.0
        if v0 >= v1:
            i0 = 0 if v0 >= v2 else 2
        else:
            i0 = 1 if v1 >= v2 else 2
        val = v0 if i0 == 0 else (v1 if i0 == 1 else v2)
        theta, x0, x1, x2 = _theta_axis(i0, val, W, w)
        return theta * x0, theta * x1, theta * x2
    acos_expansion = math.sqrt(2.0 * (1.0 - cos_value) + _EPS * _EPS)
    if tr <= 3.0 - _PREC:
        theta = math.acos(cos_value) if tr >= -1.0 + _PREC else math.pi - acos_expansion
    else:
        theta = acos_expansion
    a0 = 0.5 * (W[w, 2, 1] - W[w, 1, 2])
    a1 = 0.5 * (W[w, 0, 2] - W[w, 2, 0])
    a2 = 0.5 * (W[w, 1, 0] - W[w, 0, 1])
    nsq = (a0 * a0 + a1 * a1) + a2 * a2
    if theta >= _PREC:
        t = theta / math.sin(theta)
    else:
        t = 1.0 + nsq / 6.0 + nsq * nsq * 3.0 / 40.0
    return t * a0, t * a1, t * a2


@_jit
def log3(R, out):
    """Pinocchio's ``log3`` of each rotation R (m, 3, 3) into ``out`` (m, 3) [rad]."""
    W = np.empty((1, 3, 3))
    for k in range(R.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = _log3(R, k, W, 0)


@_jit
def rotation_products(A, B, mode, out):
    """``out[k] = A[k] @ B[k].T`` for stacks (m, 3, 3), the arithmetic of :func:`_rot_error`."""
    for k in range(A.shape[0]):
        _rot_error(A, k, B, k, mode, out, k)


# ---------------------------------------------------------------------- the path loop
@_jit
def path_loop(
    k0, k1, q_pred, P, mats, Q, iterations, rot, trans, kind, axis, frot, ftrans, nj,
    corr_tol2, jump_tol2, mode,
):  # fmt: skip
    """Samples ``k0 .. k1 - 1`` of :func:`sprayplan.kinematics.ik.solve_path`'s hot loop (6 joints).

    At the predictor ``q_pred`` (6,) of sample k: one FK + Jacobian, the pose errors to the
    targets of samples k and k + 1, one LU solve for both; the first is the Newton
    correction (``Q[k] = q_pred + x0``), the second the predictor of sample k + 1
    (``q_pred += x1``, in place). Returns the first sample that needs the robust path (a
    singular LU, a correction beyond the branch tolerance or a joint jump beyond the
    largest step), with ``Q`` and ``q_pred`` left as they were before it; ``k1`` if none.
    """
    m = P.shape[0]
    n = Q.shape[1]
    oR = np.empty((n, 3, 3))
    op = np.empty((n, 3))
    W = np.empty((5, 3, 3))  # 0-1 FK scratch, 2 TCP rotation, 3 rotation error, 4 log3
    V = np.empty((3, 3))  # 0-1 FK scratch, 2 TCP position
    J = np.empty((1, 6, n))
    Qp = np.empty((1, n))
    a = np.empty((n, 6))  # column-major J for LAPACK
    b = np.empty((2, 6))  # column-major right-hand sides, then solutions
    piv = np.empty(6, np.intc)
    six = np.full(1, 6, np.intc)
    two = np.full(1, 2, np.intc)
    info = np.empty(1, np.intc)
    q_k = np.empty(n)
    for i in range(n):
        Qp[0, i] = q_pred[i]
    stop = k1
    for k in range(k0, k1):
        _fk(rot, trans, kind, axis, frot, ftrans, nj, Qp, 0, oR, op, W, V)
        _jacobian(kind, axis, nj, oR, op, V, J, 0)
        nxt = min(k + 1, m - 1)
        for r in range(2):
            t = k if r == 0 else nxt
            b[r, 0] = P[t, 0] - V[2, 0]
            b[r, 1] = P[t, 1] - V[2, 1]
            b[r, 2] = P[t, 2] - V[2, 2]
            _rot_error(mats, t, W, 2, mode, W, 3)
            b[r, 3], b[r, 4], b[r, 5] = _log3(W, 3, W, 4)
        for j in range(n):
            for i in range(6):
                a[j, i] = J[0, i, j]
        _dgesv(
            six.ctypes, two.ctypes, a.ctypes, six.ctypes, piv.ctypes, b.ctypes, six.ctypes,
            info.ctypes,
        )  # fmt: skip
        if info[0] != 0:
            stop = k
            break
        corr2 = 0.0
        jump2 = 0.0
        for i in range(n):
            c = b[0, i]
            q_k[i] = Qp[0, i] + c
            corr2 += c * c
            d = q_k[i] - Q[k - 1, i]
            jump2 += d * d
        if corr2 > corr_tol2 or jump2 > jump_tol2:
            stop = k
            break
        for i in range(n):
            Q[k, i] = q_k[i]
            Qp[0, i] = Qp[0, i] + b[1, i]
        iterations[k] = 1
    for i in range(n):
        q_pred[i] = Qp[0, i]
    return stop


# ---------------------------------------------------------------------- checks and wrapper
def product_mode() -> int | None:
    """How NumPy's ``A @ B.T`` rounds for 3 x 3 matrices here, for :func:`_rot_error`.

    Returns:
        0 (fused multiply-adds), 1 (plain), or ``None`` (neither: the kernel cannot repeat
        the NumPy path's bits).
    """
    rng = np.random.default_rng(12345)
    A = rng.standard_normal((64, 3, 3))
    B = [np.asfortranarray(rng.standard_normal((3, 3))) for _ in range(64)]  # pinocchio's layout
    want = np.array([A[k] @ B[k].T for k in range(64)])  # as the solver's R_target @ R.T
    for mode in (0, 1):
        got = np.empty_like(want)
        rotation_products(A, np.array(B), mode, got)
        if np.array_equal(got, want):
            return mode
    return None


def _arg(a: np.ndarray) -> np.ndarray:
    """``a`` as a C-contiguous, writable float64 array (one compiled signature for all)."""
    a = np.ascontiguousarray(a, dtype=float)
    return a if a.flags.writeable else a.copy()


class Kernel:
    """The compiled kinematics of one robot's chain (from :attr:`Robot.serial_chain`).

    Args:
        chain: the chain.
        mode: :func:`product_mode`, for :meth:`path_loop`.
    """

    def __init__(self, chain, mode: int | None = None) -> None:
        self.n = len(chain.kind)
        self.mode = mode
        self.args = (
            _arg(chain.rotation),
            _arg(chain.translation),
            np.array(chain.kind, dtype=np.int64),
            _arg(chain.axis),
            _arg(chain.tcp_rotation)[None],
            _arg(chain.tcp_translation)[None],
            int(chain.tcp_joints),
        )

    def fk_jacobians(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """TCP positions, rotations, Jacobians and singular-value bounds at Q (m, n).

        Returns:
            ``(pos, R, jac, bound)``: (m, 3) [m], (m, 3, 3), (m, 6, n), and (m,) a lower
            bound of each Jacobian's smallest singular value (0 unless 6 joints).
        """
        Q = _arg(Q)
        m = len(Q)
        pos, R, jac = np.empty((m, 3)), np.empty((m, 3, 3)), np.empty((m, 6, self.n))
        bound = np.empty(m)
        fk_jacobians(*self.args, Q, pos, R, jac, bound)
        return pos, R, jac, bound

    @staticmethod
    def solve_square(A: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The solutions x (m, n) of ``A[k] x[k] = b[k]``, A (m, n, n): :func:`solve_square`."""
        out = np.empty(np.shape(b))
        solve_square(_arg(A), _arg(b), out)
        return out

    @staticmethod
    def orthonormal(E: np.ndarray, tol: float = 1e-13) -> bool:
        """Whether every matrix of E (m, 3, 3) is orthonormal within ``tol``, right-handed."""
        return bool(orthonormal(_arg(E), tol))

    def fk_positions(self, Q: np.ndarray) -> np.ndarray:
        """TCP positions (m, 3) at Q (m, n).

        By :func:`fk_jacobians` (0.3 instead of 0.2 us per row, and one function less to
        compile and load).
        """
        return self.fk_jacobians(np.atleast_2d(Q))[0]

    def path_loop(
        self,
        k0: int,
        k1: int,
        q_pred: np.ndarray,
        P: np.ndarray,
        mats: np.ndarray,
        Q: np.ndarray,
        iterations: np.ndarray,
        corr_tol2: float,
        jump_tol2: float,
    ) -> int:
        """:func:`path_loop` on this chain.

        ``q_pred``, ``Q`` and ``iterations`` are updated in place (float64, int64,
        C-contiguous, as :func:`sprayplan.kinematics.ik.solve_path` makes them).
        """
        if self.mode is None:
            raise RuntimeError("NumPy's rounding of R @ R.T is not one the kernel repeats")
        return int(
            path_loop(
                k0,
                k1,
                q_pred,
                _arg(P),
                _arg(mats),
                Q,
                iterations,
                *self.args,
                float(corr_tol2),
                float(jump_tol2),
                self.mode,
            )  # fmt: skip
        )
