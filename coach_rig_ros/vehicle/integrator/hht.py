"""The compiled HHT-α step loop and its small dense kernels (numba): the scheme of
:mod:`coach_rig_ros.vehicle.integrator`, one call per block of output samples."""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from coach_rig_ros.vehicle.force_elements import eval_law


@numba.njit(cache=True)
def solve_small(J: np.ndarray, b: np.ndarray, x: np.ndarray) -> None:
    """x = J⁻¹ b by Gaussian elimination with partial pivoting (J, b overwritten; tiny n)."""
    n = b.shape[0]
    for k in range(n):
        piv = k
        big = abs(J[k, k])
        for i in range(k + 1, n):
            if abs(J[i, k]) > big:
                big = abs(J[i, k])
                piv = i
        if piv != k:
            for j in range(n):
                J[k, j], J[piv, j] = J[piv, j], J[k, j]
            b[k], b[piv] = b[piv], b[k]
        inv = 1.0 / J[k, k]
        for i in range(k + 1, n):
            f = J[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, n):
                    J[i, j] -= f * J[k, j]
                b[i] -= f * b[k]
    for k in range(n - 1, -1, -1):
        acc = b[k]
        for j in range(k + 1, n):
            acc -= J[k, j] * x[j]
        x[k] = acc / J[k, k]


@numba.njit(cache=True, fastmath=True)
def matvec(A: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[i, j] * x[j]
        out[i] = acc


class HHTSettings(NamedTuple):
    """Scheme settings of :func:`hht_block`: sub-steps per output sample, output sample rate
    [Hz], HHT α, Newton relative force tolerance and iteration limit."""

    nsub: int
    fs: float
    alpha: float
    tol: float
    max_iter: int


class Operators(NamedTuple):
    """The precomputed, read-only operators of :func:`hht_block`
    (``Simulator._precompute`` in :mod:`.simulator`,
    notation of the package docstring), all on the dynamic dofs: gravity force ``fg``, the
    diagonals of damping ``dc``, stiffness ``dk`` and :math:`S_D^{-1}` ``sinv``; the
    compliance :math:`W` and :math:`B M^{-1} B^T` (``WM``),
    :math:`M^{-1} B^T` (``MinvBT``); the linear rows ``li`` (their k, c, F0 ``kL``, ``cL``,
    ``f0L``, their input column ``inpL`` or -1), :math:`A`, :math:`P = W_{NL}A`,
    :math:`Q = A K_L W_{LN}` and the Schur complement :math:`\tilde W` (``Wt``); the
    nonlinear rows ``ni`` (law kinds ``kindN``, parameters ``parN``, tables ``tx``, ``ty``,
    ``tm``); the quasi-static modes' compliance ``Ws`` and gravity image ``sg`` (empty when
    there are none); rows touching the flexible body ``rows_m`` (``Bm``, ``BmT``) and rows on
    rigid parts only ``rows_p`` (``Bp``, ``BpT``: their part columns)."""

    fg: np.ndarray
    dc: np.ndarray
    dk: np.ndarray
    sinv: np.ndarray
    W: np.ndarray
    li: np.ndarray
    ni: np.ndarray
    kL: np.ndarray
    cL: np.ndarray
    f0L: np.ndarray
    inpL: np.ndarray
    A: np.ndarray
    P: np.ndarray
    Q: np.ndarray
    Wt: np.ndarray
    kindN: np.ndarray
    parN: np.ndarray
    tx: np.ndarray
    ty: np.ndarray
    tm: np.ndarray
    WM: np.ndarray
    MinvBT: np.ndarray
    Ws: np.ndarray
    sg: np.ndarray
    rows_m: np.ndarray
    rows_p: np.ndarray
    Bm: np.ndarray
    BmT: np.ndarray
    Bp: np.ndarray
    BpT: np.ndarray


class HHTState(NamedTuple):
    """The integration state :func:`hht_block` advances in place: z, ż, z̈ of the dynamic
    dofs (``x``, ``v``, ``a``), the row coordinates s, ṡ, s̈ and forces F (this and the last
    step: ``F``, ``Fold``), :math:`W F` (``WF``), the input and its rate at the last sample
    (``dprev``, ``ddprev``) and the quasi-static modes' row coordinates and :math:`W_s F`
    (``ss``, ``ssd``, ``ssdd``, ``WFs``)."""

    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    F: np.ndarray
    Fold: np.ndarray
    WF: np.ndarray
    dprev: np.ndarray
    ddprev: np.ndarray
    ss: np.ndarray
    ssd: np.ndarray
    ssdd: np.ndarray
    WFs: np.ndarray


class BlockRecord(NamedTuple):
    """What :func:`hht_block` records per output sample: z, ż, z̈ (samples x dynamic dofs),
    row coordinates and forces (samples x rows), Newton misses and the worst row (-1: none)."""

    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    s: np.ndarray
    f: np.ndarray
    nf: np.ndarray
    nrow: np.ndarray


@numba.njit(cache=True)
def hht_block(inputs: np.ndarray, fext: np.ndarray, settings: HHTSettings, ops: Operators,
              state: HHTState, rec: BlockRecord) -> tuple[int, int]:
    """Advance one block of output samples (rows of ``inputs``, the prescribed input at each
    sample; ``fext`` one row per sample or a single row held) by the HHT-α scheme of the
    package docstring, ``settings.nsub`` sub-steps per sample, updating ``state`` in place and
    filling ``rec``. Returns (sub-steps that missed the Newton tolerance, Newton iterations)."""
    nsub, fs, alpha, tol, max_iter = settings
    (fg, dc, dk, sinv, W, li, ni, kL, cL, f0L, inpL, A, P, Q, Wt, kindN, parN, tx, ty, tm,
     WM, MinvBT, Ws, sg, rows_m, rows_p, Bm, BmT, Bp, BpT) = ops
    (x, v, a, s, sd, sdd, F, Fold, WF, dprev, ddprev, ss, ssd, ssdd, WFs) = state
    (rec_x, rec_v, rec_a, rec_s, rec_f, rec_nf, rec_nrow) = rec
    n = x.shape[0]
    m = s.shape[0]
    mL = li.shape[0]
    mN = ni.shape[0]
    nin = dprev.shape[0]
    h = 1.0 / (fs * nsub)
    beta = 0.25 * (1.0 - alpha) ** 2
    gamma = 0.5 - alpha
    bp = (1.0 + alpha) * beta * h * h
    gp = (1.0 + alpha) * gamma * h
    fails = 0
    iters = 0
    has_qs = Ws.shape[0] == m
    es = np.zeros(m)
    sst = np.zeros(m)
    ssdt = np.zeros(m)
    WFns = np.zeros(m)
    kap = np.empty(mN)
    Jm = np.empty((mN, mN))
    r0 = np.empty(n)
    y = np.empty(n)
    e = np.empty(m)
    sbar = np.empty(m)
    sdbar = np.empty(m)
    st = np.empty(m)
    sdt = np.empty(m)
    bL = np.empty(mL)
    yL = np.empty(mL)
    Pb = np.empty(mN)
    sh = np.empty(mN)
    sdh = np.empty(mN)
    FN = np.empty(mN)
    WtF = np.empty(mN)
    G = np.empty(mN)
    dF = np.empty(mN)
    QF = np.empty(mL)
    WFn = np.empty(m)
    Fh = np.empty(m)
    bt = np.empty(n)
    d = np.empty(nin)
    dd = np.empty(nin)
    one_ext = fext.shape[0] == 1
    c0 = n - Bp.shape[1]
    em = np.empty(rows_m.shape[0])
    ep = np.empty(rows_p.shape[0])
    fm = np.empty(rows_m.shape[0])
    fpp = np.empty(rows_p.shape[0])
    btp = np.empty(n - c0)
    for k in range(inputs.shape[0]):
        fe = fext[0] if one_ext else fext[k]
        for c in range(nin):
            dd[c] = (inputs[k, c] - dprev[c]) * fs
        # the input velocity jumps at the sample instant (piecewise-linear motion): move the
        # left-end rod damping forces and accelerations to their right limits, so that the
        # trapezoidal average over the first sub-step sees the new ḋ on both ends
        for q in range(mL):
            c = inpL[q]
            if c >= 0 and cL[q] != 0.0:
                dF_r = -cL[q] * (dd[c] - ddprev[c])
                if dF_r != 0.0:
                    r = li[q]
                    F[r] += dF_r
                    for i in range(m):
                        WF[i] += W[i, r] * dF_r
                        sdd[i] -= WM[i, r] * dF_r
                    if has_qs:
                        for i in range(m):
                            WFs[i] += Ws[i, r] * dF_r
                    for i in range(n):
                        a[i] -= MinvBT[i, r] * dF_r
        for c in range(nin):
            ddprev[c] = dd[c]
        for j in range(1, nsub + 1):
            w = j / nsub
            for c in range(nin):
                d[c] = dprev[c] + w * (inputs[k, c] - dprev[c])
            # predictors and the diagonal part
            for i in range(n):
                xt = x[i] + h * v[i] + (0.5 - beta) * h * h * a[i]
                vt = v[i] + (1.0 - gamma) * h * a[i]
                r0[i] = (fg[i] + fe[i] + alpha * (dc[i] * v[i] + dk[i] * x[i])
                         - (1.0 + alpha) * (dc[i] * vt + dk[i] * xt))
                y[i] = r0[i] * sinv[i]
                x[i] = xt
                v[i] = vt
            # e = B y: body-coupled rows over all dofs, part-only rows over the part dofs
            matvec(Bm, y, em)
            matvec(Bp, y[c0:], ep)
            for q in range(rows_m.shape[0]):
                e[rows_m[q]] = em[q]
            for q in range(rows_p.shape[0]):
                e[rows_p[q]] = ep[q]
            if has_qs:
                # quasi-static modes (massless, undamped limit of the same scheme), in the
                # element space: e_s = (s_g + α s_s - (1+α) s̃_s) / ((1+α) β h²)
                for r in range(m):
                    sst[r] = ss[r] + h * ssd[r] + (0.5 - beta) * h * h * ssdd[r]
                    ssdt[r] = ssd[r] + (1.0 - gamma) * h * ssdd[r]
                    es[r] = (sg[r] + alpha * ss[r] - (1.0 + alpha) * sst[r]) / bp
            for r in range(m):
                st[r] = s[r] + h * sd[r] + (0.5 - beta) * h * h * sdd[r]
                sdt[r] = sd[r] + (1.0 - gamma) * h * sdd[r]
                g = e[r] + es[r] + alpha * (WF[r] + WFs[r])
                sbar[r] = st[r] + sst[r] + beta * h * h * g
                sdbar[r] = sdt[r] + ssdt[r] + gamma * h * g
            # linear rows: exact elimination
            for q in range(mL):
                r = li[q]
                if inpL[q] >= 0:
                    bL[q] = (kL[q] * (sbar[r] - d[inpL[q]]) + cL[q] * (sdbar[r] - dd[inpL[q]])
                             + f0L[q])
                else:
                    bL[q] = kL[q] * sbar[r] + cL[q] * sdbar[r] + f0L[q]
            matvec(A, bL, yL)
            matvec(P, bL, Pb)
            for q in range(mN):
                r = ni[q]
                sh[q] = sbar[r] - bp * Pb[q]
                sdh[q] = sdbar[r] - gp * Pb[q]
                # predictor: linear extrapolation of the force history
                FN[q] = 2.0 * F[r] - Fold[r]
            # nonlinear rows: Newton with the exact Jacobian J = I + diag(κ) W̃ (small, dense,
            # factorised in place each iteration), κ = β' k_t + γ' c_t
            conv = mN == 0
            worst = -1
            for _it in range(max_iter):
                iters += 1
                matvec(Wt, FN, WtF)
                scale = 1.0
                for q in range(mN):
                    fq, ktq, ctq = eval_law(kindN[q], parN, q, tx, ty, tm,
                                            sh[q] - bp * WtF[q], sdh[q] - gp * WtF[q])
                    G[q] = FN[q] - fq
                    kap[q] = bp * ktq + gp * ctq
                    if abs(fq) > scale:
                        scale = abs(fq)
                for q in range(mN):
                    for p in range(mN):
                        Jm[q, p] = kap[q] * Wt[q, p]
                    Jm[q, q] += 1.0
                solve_small(Jm, G, dF)
                big = 0.0
                worst = -1
                for q in range(mN):
                    FN[q] -= dF[q]
                    if abs(dF[q]) > big or worst < 0:
                        big = abs(dF[q])
                        worst = q
                if big <= tol * scale:
                    conv = True
                    break
            if not conv:
                fails += 1
                # divergence guard: missed sub-steps per sample and the worst nonlinear row
                # (NaN corrections compare false: the row stays the first one)
                rec_nf[k] += 1
                if rec_nrow[k] < 0 and worst >= 0:
                    rec_nrow[k] = ni[worst]
            for r in range(m):
                Fold[r] = F[r]
            matvec(Q, FN, QF)
            for q in range(mL):
                F[li[q]] = yL[q] - QF[q]
            for q in range(mN):
                F[ni[q]] = FN[q]
            matvec(W, F, WFn)
            if has_qs:
                matvec(Ws, F, WFns)
                for r in range(m):
                    ssdd_r = es[r] - ((1.0 + alpha) * WFns[r] - alpha * WFs[r])
                    ss[r] = sst[r] + beta * h * h * ssdd_r
                    ssd[r] = ssdt[r] + gamma * h * ssdd_r
                    ssdd[r] = ssdd_r
                    WFs[r] = WFns[r]
            for r in range(m):
                Fh[r] = (1.0 + alpha) * F[r] - alpha * Fold[r]
                sdd_r = e[r] - ((1.0 + alpha) * WFn[r] - alpha * WF[r])
                s[r] = st[r] + beta * h * h * sdd_r
                sd[r] = sdt[r] + gamma * h * sdd_r
                sdd[r] = sdd_r
            for q in range(rows_m.shape[0]):
                fm[q] = Fh[rows_m[q]]
            for q in range(rows_p.shape[0]):
                fpp[q] = Fh[rows_p[q]]
            matvec(BmT, fm, bt)
            matvec(BpT, fpp, btp)
            for i in range(n - c0):
                bt[c0 + i] += btp[i]
            for i in range(n):
                a[i] = y[i] - sinv[i] * bt[i]
                x[i] += beta * h * h * a[i]
                v[i] += gamma * h * a[i]
            for r in range(m):
                WF[r] = WFn[r]
        for c in range(nin):
            dprev[c] = inputs[k, c]
        for i in range(n):
            rec_x[k, i] = x[i]
            rec_v[k, i] = v[i]
            rec_a[k, i] = a[i]
        for r in range(m):
            rec_s[k, r] = s[r] + ss[r]
            rec_f[k, r] = F[r]
    return fails, iters


@numba.njit(cache=True, fastmath=True)
def rowwise_affine(X: np.ndarray, C: np.ndarray, offset: np.ndarray, scale: np.ndarray,
                   out: np.ndarray) -> None:
    """out[k, c] = (offset[c] + Σ_j X[k, j] C[c, j]) * scale[c], row by row in a fixed order,
    so that a sample's result does not depend on how many samples are processed together
    (BLAS may block differently by batch size; the vectorised reduction order here depends on
    the row length only)."""
    for k in range(X.shape[0]):
        for c in range(C.shape[0]):
            acc = 0.0
            for j in range(C.shape[1]):
                acc += X[k, j] * C[c, j]
            out[k, c] = (offset[c] + acc) * scale[c]
