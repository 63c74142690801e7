#!/usr/bin/env python3
"""Generate the closed-form 3-joint dynamics of eq (4) of LIU et al. (2022).

Writes ``crates/zfd-core/src/closed_form/generated.rs`` (Rust, do not edit by
hand). Usage::

    python3 tools/gen_closed_form.py          # regenerate the file
    python3 tools/gen_closed_form.py --check  # exit 1 if the committed file differs

Needs ``sympy==1.13.3`` (and its ``mpmath==1.3.0``). Deterministic: the script
re-executes itself with ``PYTHONHASHSEED=0`` so that sympy's internal set and
dict orders, and therefore the output, are the same byte for byte on every run.

What is derived
===============

Two models, both in the form of eq (4)::

    tau = H(q) qdd + C(q) [qd1^2, qd2^2, qd3^2] + F(q) [qd1 qd2, qd1 qd3, qd2 qd3] + G(q)

with ``C_ij = Gamma_ijj`` and ``F_i,(jk) = 2 Gamma_ijk`` (j < k), where
``Gamma_ijk = 1/2 (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i)`` are the Christoffel
symbols of the first kind and ``G = dP/dq``.

1. joints 1-3 of any modified-DH (Craig) arm,
   ``T(i-1 -> i) = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(q_i) TransZ(d_i)``,
   with the MDH parameters, gravity and the 3 x 10 standard inertial
   parameters of the bodies (mass m, first moment h = m c and inertia about
   the frame origin I_o, all in the body's own MDH frame) as *symbols*: they
   are runtime constants. The kinetic energy is written in the first-moment
   form ``K_i = 1/2 m |v_o|^2 + v_o . (w x h) + 1/2 w . I_o w`` (v_o, w the
   velocity of the frame origin and the angular velocity, body coordinates),
   which is linear in the 10 parameters of each body; ``H = d^2 K / dqd^2``.
   Everything is expressed in frame 1, so H and C, F depend on q2, q3 only.
   The potential is ``P = -g1 . M(q2, q3)`` with M the first moment of the
   three bodies about the origin of frame 1 in frame-1 coordinates and
   ``g1 = RotZ(q1)^T g0``, ``g0 = RotX(alpha_0)^T g`` the gravity vector in
   frame 1 (``dg1/dq1 = (g1_y, -g1_x, 0)`` gives G1 by the chain rule), so G
   is ``cos q1 G_c(q2, q3) + sin q1 G_s(q2, q3) + G_0(q2, q3)``. a_0 and d_1
   are a constant base offset and drop out; alpha_0 enters through g0 only.

   Simplification: every entry of H and M is brought into its Fourier form
   in q2, q3 (a sum of ``cos(n2 q2 + n3 q3)`` and ``sin(...)`` with
   coefficients polynomial in the parameters, reduced with
   ``sin^2 + cos^2 = 1`` for the twists): a canonical form with the fewest
   terms (``c2 c3 - s2 s3`` is one term, ``cos(q2 + q3)``), closed under
   d/dq. The Christoffel symbols ``Gamma_ijk = 1/2 (dH_ij/dq_k + dH_ik/dq_j -
   dH_jk/dq_i)`` and G are formed in it, which gives tau as
   ``tau_i = sum_w P_iw(q2, q3) w`` over the monomials w = qdd_j, qd_j qd_k,
   cos q1, sin q1, 1; the P_iw are the entries of H, C, F and G.

   Code generation (the base-parameter idea): each distinct coefficient (up
   to sign) becomes one derived constant ``k[n]``, computed once by
   ``<variant>_constants`` when the model is built; each distinct P_iw (up to
   a rational factor: H is symmetric, C_21 = -F_11 / 2, ...) is evaluated
   once, from the sines and cosines of the few frequencies n it needs
   (angle-addition formulas from s2, c2, s3, c3); ``<variant>_hcfg`` returns
   the matrices after common-subexpression elimination (``sympy.cse``), its
   sums printed in the order a simple latency model (``LAT_MUL``,
   ``LAT_ADD``) finds fastest. ``<variant>_tau`` returns the torque without
   forming the matrices, motion first, in two-lane form (``pair_tau``):
   ``tau_i = t_i + sum_n [cos n.q, sin n.q] . M_in`` with the motion pairs
   ``M_in`` (linear in the monomials, independent of q) formed while the
   sines and cosines are computed, so that after them come only the angle
   additions and one sum of products per output.

   Variants (``VARIANTS``): ``arm3`` keeps every twist and the gravity
   direction symbolic; ``elbow`` is the same derivation with the structural
   zeros of the paper arm's joints 1-3 substituted first (alpha_1 = +90 deg,
   alpha_2 = 0: sin and cos in {0, 1}; gravity along joint 1's axis) and has
   a fraction of the terms. a, d, gravity's magnitude and the inertial
   parameters stay runtime constants in both.

2. ``planar``: the paper's printed model, a planar 3-R chain with parallel
   axes and gravity in the plane (see ``planar_model`` below), derived from
   the positions of its six mass elements and emitted in full (H, C, F, G).
"""

import argparse
import functools
import heapq
import os
import sys
from fractions import Fraction

if os.environ.get("PYTHONHASHSEED") != "0":
    os.environ["PYTHONHASHSEED"] = "0"
    os.execv(sys.executable, [sys.executable] + sys.argv)

import sympy as sp  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(REPO, "crates", "zfd-core", "src", "closed_form", "generated.rs")

# --------------------------------------------------------------------------
# symbols
# --------------------------------------------------------------------------
S2, C2, S3, C3 = sp.symbols("s2 c2 s3 c3")
TRIG = (S2, C2, S3, C3)

# MDH geometry of joints 2 and 3 (joint 1's alpha_0, a_0, d_1 drop out).
SA1, CA1, A1, D2, SA2, CA2, A2, D3 = sp.symbols("sa1 ca1 a1 d2 sa2 ca2 a2 d3")
GEOM = (SA1, CA1, A1, D2, SA2, CA2, A2, D3)
GEOM_TRIG = (SA1, CA1, SA2, CA2)
# gravity in frame 1 at theta_1 = 0, RotX(alpha_0)^T g: runtime constants
G0X, G0Y, G0Z = sp.symbols("g0x g0y g0z")

INERTIAL_NAMES = ("m", "hx", "hy", "hz", "ixx", "iyy", "izz", "ixy", "ixz", "iyz")
INERTIAL = [sp.symbols(" ".join(f"{n}{i}" for n in INERTIAL_NAMES)) for i in (1, 2, 3)]

# Order of the parameter array passed to arm3_constants.
PARAMS = list(GEOM) + [G0X, G0Y, G0Z] + [s for body in INERTIAL for s in body]

S1, C1 = sp.symbols("s1 c1")  # sin, cos of theta_1 (gravity in frame 1 turns with it)
QD = sp.symbols("qd1 qd2 qd3")
QDD = sp.symbols("qdd1 qdd2 qdd3")


def rot_x(s, c):
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_z(s, c):
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def cross(a, b):
    return a.cross(b)


# --------------------------------------------------------------------------
# polynomial reduction with s^2 + c^2 = 1
# --------------------------------------------------------------------------
def reduce_pairs(expr, pairs):
    """Polynomial reduction of expr modulo s^2 + c^2 - 1 for each (s, c) in pairs.

    Returns {exponent tuple over the flattened pairs: coefficient}; the
    result has every s of degree 0 or 1 (a canonical form: these monomials
    are linearly independent functions of the angles).
    """
    gens = [x for pair in pairs for x in pair]
    expr = sp.expand(expr)
    if expr == 0:
        return {}
    out = {}
    for mono, coeff in sp.Poly(expr, *gens).as_dict().items():
        # s^e = s^(e mod 2) (1 - c^2)^(e // 2), per pair
        terms = {tuple(mono): sp.Integer(1)}
        for k in range(len(pairs)):
            new = {}
            for t, v in terms.items():
                es, ec = t[2 * k], t[2 * k + 1]
                n = es // 2
                for j in range(n + 1):
                    t2 = list(t)
                    t2[2 * k] = es % 2
                    t2[2 * k + 1] = ec + 2 * j
                    t2 = tuple(t2)
                    new[t2] = new.get(t2, 0) + v * sp.binomial(n, j) * (-1) ** j
            terms = new
        for t, v in terms.items():
            out[t] = out.get(t, 0) + v * coeff
    return {m: sp.expand(c) for m, c in out.items() if sp.expand(c) != 0}


# (sin, cos) of the MDH twists alpha_1, alpha_2: runtime constants, s^2 + c^2 = 1 too
GEOM_PAIRS = ((SA1, CA1), (SA2, CA2))


# --------------------------------------------------------------------------
# Fourier form of the trigonometric polynomials in q2, q3
# --------------------------------------------------------------------------
# A trigonometric polynomial in q2, q3 is a dict {(n2, n3, kind): coefficient}
# standing for sum coefficient * cos(n2 q2 + n3 q3) (kind "c") or sin(...)
# (kind "s"), with (n2, n3) canonical: n2 > 0, or n2 = 0 and n3 > 0; the
# constant term is (0, 0, "c"). These functions are linearly independent, so
# the form is unique (no s^2 + c^2 = 1 left to find), and d/dq maps it onto
# itself: d/dq2 (a cos + b sin) = n2 (b cos - a sin).


def _cmul(x, y):
    return (x[0] * y[0] - x[1] * y[1], x[0] * y[1] + x[1] * y[0])


@functools.lru_cache(maxsize=None)
def _exp1(es, ec):
    """sin(x)^es cos(x)^ec as {k: complex coefficient of exp(i k x)}, exact."""
    half = Fraction(1, 2)
    sin = {1: (Fraction(0), -half), -1: (Fraction(0), half)}  # (z - 1/z) / 2i
    cos = {1: (half, Fraction(0)), -1: (half, Fraction(0))}  # (z + 1/z) / 2
    out = {0: (Fraction(1), Fraction(0))}
    for f in [sin] * es + [cos] * ec:
        new = {}
        for k1, v1 in out.items():
            for k2, v2 in f.items():
                p = _cmul(v1, v2)
                o = new.get(k1 + k2, (Fraction(0), Fraction(0)))
                new[k1 + k2] = (o[0] + p[0], o[1] + p[1])
        out = new
    return out


def canonical(n2, n3):
    return n2 > 0 or (n2 == 0 and n3 > 0)


@functools.lru_cache(maxsize=None)
def _fourier_monomial(mono):
    """s2^a c2^b s3^c c3^d in the Fourier form (rational coefficients)."""
    a, b, c, d = mono
    cplx = {}
    for k2, v2 in _exp1(a, b).items():
        for k3, v3 in _exp1(c, d).items():
            p = _cmul(v2, v3)
            o = cplx.get((k2, k3), (Fraction(0), Fraction(0)))
            cplx[(k2, k3)] = (o[0] + p[0], o[1] + p[1])
    real = {}
    for (n2, n3), (re, im) in cplx.items():
        if (n2, n3) == (0, 0):
            assert im == 0
            real[(0, 0, "c")] = re
        elif canonical(n2, n3):
            # c e^{i n q} + conj(c) e^{-i n q} = 2 Re(c) cos(n q) - 2 Im(c) sin(n q)
            real[(n2, n3, "c")] = 2 * re
            real[(n2, n3, "s")] = -2 * im
    return tuple(sorted((key, v) for key, v in real.items() if v != 0))


def canon(coeff):
    """A coefficient (polynomial in the parameters) in canonical form: expanded,
    and reduced with sa^2 + ca^2 = 1 for the twists alpha_1, alpha_2."""
    coeff = sp.expand(coeff)
    if coeff == 0 or not (coeff.free_symbols & set(GEOM_TRIG)):
        return coeff
    red = reduce_pairs(coeff, GEOM_PAIRS)
    return sp.expand(sp.Add(*[c * SA1 ** m[0] * CA1 ** m[1] * SA2 ** m[2] * CA2 ** m[3] for m, c in red.items()]))


def f_clean(f):
    out = {}
    for key, c in f.items():
        c = canon(c)
        if c != 0:
            out[key] = c
    return out


def fourier(expr):
    """expr, a polynomial in s2, c2, s3, c3 (and the parameters), in the Fourier form."""
    expr = sp.expand(expr)
    out = {}
    if expr == 0:
        return out
    for mono, coeff in sp.Poly(expr, *TRIG).as_dict().items():
        for key, r in _fourier_monomial(tuple(mono)):
            out[key] = out.get(key, 0) + sp.Rational(r.numerator, r.denominator) * coeff
    return f_clean(out)


def f_diff(f, joint):
    """d/dq_joint (joint 2 or 3) of a Fourier form."""
    out = {}
    for (n2, n3, kind), c in f.items():
        n = (n2, n3)[joint - 2]
        if n == 0:
            continue
        key, v = ((n2, n3, "s"), -n * c) if kind == "c" else ((n2, n3, "c"), n * c)
        out[key] = out.get(key, 0) + v
    return f_clean(out)


def f_lin(*terms):
    """sum of scale * form over (scale, form) pairs; a scale may be a parameter expression."""
    out = {}
    for scale, f in terms:
        for key, c in f.items():
            out[key] = out.get(key, 0) + scale * c
    return f_clean(out)


# --------------------------------------------------------------------------
# model 1: joints 1-3 of an MDH arm
# --------------------------------------------------------------------------
def arm3_model():
    """Returns (H 3x3, M 3-vector) as expressions in trig symbols and parameters."""
    ez = sp.Matrix([0, 0, 1])
    r12 = rot_x(SA1, CA1) * rot_z(S2, C2)
    p12 = sp.Matrix([A1, -D2 * SA1, D2 * CA1])
    r23 = rot_x(SA2, CA2) * rot_z(S3, C3)
    p23 = sp.Matrix([A2, -D3 * SA2, D3 * CA2])
    r13 = r12 * r23
    p13 = p12 + r12 * p23
    z1, z2, z3 = ez, r12 * ez, r13 * ez
    zero = sp.zeros(3, 1)
    # body-frame Jacobians (columns per joint): angular and origin-linear velocity
    jac = [
        ([ez, zero, zero], [zero, zero, zero]),
        (
            [r12.T * z1, r12.T * z2, zero],
            [r12.T * cross(z1, p12), zero, zero],
        ),
        (
            [r13.T * z1, r13.T * z2, r13.T * z3],
            [r13.T * cross(z1, p13), r13.T * cross(z2, p13 - p12), zero],
        ),
    ]
    h = sp.zeros(3, 3)
    for (jw, jv), par in zip(jac, INERTIAL):
        m, hx, hy, hz, ixx, iyy, izz, ixy, ixz, iyz = par
        hv = sp.Matrix([hx, hy, hz])
        io = sp.Matrix([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        for j in range(3):
            for k in range(j, 3):
                e = (
                    m * jv[j].dot(jv[k])
                    + jv[j].dot(cross(jw[k], hv))
                    + jv[k].dot(cross(jw[j], hv))
                    + jw[j].dot(io * jw[k])
                )
                h[j, k] += e
    for j in range(3):
        for k in range(j):
            h[j, k] = h[k, j]
    (m1, *rest1), (m2, *rest2), (m3, *rest3) = INERTIAL
    hv1 = sp.Matrix(rest1[:3])
    hv2 = sp.Matrix(rest2[:3])
    hv3 = sp.Matrix(rest3[:3])
    mom = hv1 + r12 * hv2 + m2 * p12 + r13 * hv3 + m3 * p13
    return h, mom


class Constants:
    """Derived parameter combinations, deduplicated up to sign."""

    def __init__(self):
        self.exprs = []
        self.index = {}

    def ref(self, coeff):
        coeff = sp.expand(coeff)
        key = sp.srepr(coeff)
        if key in self.index:
            return sp.Symbol(f"k{self.index[key]}")
        nkey = sp.srepr(sp.expand(-coeff))
        if nkey in self.index:
            return -sp.Symbol(f"k{self.index[nkey]}")
        n = len(self.exprs)
        self.exprs.append(coeff)
        self.index[key] = n
        return sp.Symbol(f"k{n}")



# --------------------------------------------------------------------------
# model 1: the coefficients of eq (4) as trigonometric polynomials
# --------------------------------------------------------------------------
# Kinematic monomials of tau: tau_i = sum_w P_{i,w}(q2, q3) * w. The
# coefficient of qdd_j is H_ij, of qd_j^2 C_ij, of qd_j qd_k F_i,(jk), and
# gravity contributes c1 * P_{i,c1} + s1 * P_{i,s1} + P_{i,1} (sine and cosine
# of q1: gravity in frame 1 turns with joint 1).
KIN = (
    [(f"qdd{j + 1}", QDD[j]) for j in range(3)]
    + [(f"qd{j + 1}qd{j + 1}", QD[j] ** 2) for j in range(3)]
    + [(f"qd{j + 1}qd{k + 1}", QD[j] * QD[k]) for (j, k) in ((0, 1), (0, 2), (1, 2))]
    + [("c1", C1), ("s1", S1), ("1", sp.Integer(1))]
)


def coefficient_forms(alpha=None, vertical=False):
    """{(row i, kinematic monomial name): Fourier form} of tau, all entries.

    ``alpha``: None for symbolic twists, or the exact (sin, cos) of alpha_1
    and alpha_2 for a variant specialised to them; ``vertical``: gravity
    along joint 1's axis (g0x = g0y = 0).

    Christoffel symbols are formed from the derivatives of H's Fourier forms:
    ``Gamma_ijk = 1/2 (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i)``, dH/dq1 = 0.
    """
    h, mom = arm3_model()
    if alpha is not None:
        (sa1, ca1), (sa2, ca2) = alpha
        sub = {SA1: sa1, CA1: ca1, SA2: sa2, CA2: ca2}
        h = h.subs(sub)
        mom = mom.subs(sub)
    hf = [[None] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(i, 3):
            hf[i][j] = hf[j][i] = fourier(h[i, j])
    dh = [[[{} for _ in range(3)] for _ in range(3)]]  # dh[k][i][j] = dH_ij/dq_k, dH/dq1 = 0
    for k in (2, 3):
        dh.append([[f_diff(hf[i][j], k) for j in range(3)] for i in range(3)])

    def gam(i, j, k):
        half = sp.Rational(1, 2)
        return f_lin((half, dh[k][i][j]), (half, dh[j][i][k]), (-half, dh[i][j][k]))

    mf = [fourier(mom[a]) for a in range(3)]
    dm = [None, None] + [[f_diff(mf[a], k) for a in range(3)] for k in (2, 3)]
    gx, gy, gz = (0, 0, G0Z) if vertical else (G0X, G0Y, G0Z)
    grav = [
        {
            "c1": f_lin((gx, mf[1]), (-gy, mf[0])),
            "s1": f_lin((gx, mf[0]), (gy, mf[1])),
            "1": {},
        }
    ]
    for k in (2, 3):
        d = dm[k]
        grav.append(
            {
                "c1": f_lin((-gx, d[0]), (-gy, d[1])),
                "s1": f_lin((-gy, d[0]), (gx, d[1])),
                "1": f_lin((-gz, d[2]),),
            }
        )
    out = {}
    for i in range(3):
        for j in range(3):
            out[(i, f"qdd{j + 1}")] = hf[i][j]
            out[(i, f"qd{j + 1}qd{j + 1}")] = gam(i, j, j)
        for j, k in ((0, 1), (0, 2), (1, 2)):
            out[(i, f"qd{j + 1}qd{k + 1}")] = f_lin((2, gam(i, j, k)),)
        for w in ("c1", "s1", "1"):
            out[(i, w)] = grav[i][w]
    return out


def ratio(f, g):
    """The rational r with f = r g (Fourier forms), or None."""
    if not f or set(f) != set(g):
        return None
    k0 = min(f)
    r = sp.cancel(f[k0] / g[k0])
    if not r.is_Rational:
        return None
    if all(sp.expand(f[k] - r * g[k]) == 0 for k in f):
        return r
    return None


def base_name(i, w):
    if w.startswith("qdd"):
        return f"h{i + 1}{w[3]}"
    if w in ("c1", "s1"):
        return f"g{i + 1}{w[0]}"
    if w == "1":
        return f"g{i + 1}"
    j, k = w[2], w[5]
    return f"c{i + 1}{j}" if j == k else f"f{i + 1}_{j}{k}"


def trig_name(n2, n3, kind):
    if (n2, n3) == (1, 0):
        return f"{kind}2"
    if (n2, n3) == (0, 1):
        return f"{kind}3"
    m = lambda n: f"m{-n}" if n < 0 else f"{n}"  # noqa: E731
    return f"{kind}_{m(n2)}_{m(n3)}"


def trig_symbol(key):
    n2, n3, kind = key
    return sp.Integer(1) if (n2, n3) == (0, 0) else sp.Symbol(trig_name(n2, n3, kind))


def harmonic_lines(freqs, base, indent="    "):
    """`let` lines computing sin and cos of n2 q2 + n3 q3 for the frequencies
    `freqs` from those of the two frequencies `base` (the inputs), by the
    angle-addition formulas (each from two already available frequencies;
    double angles from one)."""
    avail = set(base)
    lines = []

    def sc(n):
        if canonical(*n):
            return sp.Symbol(trig_name(*n, "s")), sp.Symbol(trig_name(*n, "c"))
        s, c = sc((-n[0], -n[1]))
        return -s, c

    def have(n):
        return n in avail or (-n[0], -n[1]) in avail

    def emit(n, a, b):
        sa, ca = sc(a)
        sb, cb = sc(b)
        if a == b:
            s, c = 2 * sa * ca, ca * ca - sa * sa
        else:
            s, c = sa * cb + ca * sb, ca * cb - sa * sb
        lines.append(let_line(trig_name(*n, "s"), sp.expand(s), indent))
        lines.append(let_line(trig_name(*n, "c"), sp.expand(c), indent))
        avail.add(n)

    def ready(n):
        m = n if canonical(*n) else (-n[0], -n[1])
        return READY.get(trig_name(*m, "c"), LAT_INPUT)

    def ensure(n):
        if have(n):
            return
        # of the double angle and the sums of two available frequencies,
        # the one ready first (the latency model), the double angle on a tie
        cands = []
        if n[0] % 2 == 0 and n[1] % 2 == 0 and have((n[0] // 2, n[1] // 2)):
            h = (n[0] // 2, n[1] // 2)
            cands.append((ready(h), 0, h, h))
        for a in sorted(avail):
            for sgn in (1, -1):
                a2 = (sgn * a[0], sgn * a[1])
                b = (n[0] - a2[0], n[1] - a2[1])
                if b != (0, 0) and have(b):
                    cands.append((max(ready(a2), ready(b)), len(cands) + 1, a2, b))
        if cands:
            _, _, a, b = min(cands)
            return emit(n, a, b)
        # build up from a neighbour one unit closer to the origin
        step = (1, 0) if abs(n[0]) >= abs(n[1]) else (0, 1 if n[1] > 0 else -1)
        ensure((n[0] - step[0], n[1] - step[1]))
        ensure(n)

    for n in sorted(freqs, key=lambda n: (abs(n[0]) + abs(n[1]), n)):
        ensure(n)
    return lines


# Variants: (name, description, (sin, cos) of alpha_1 and alpha_2 or None,
# gravity along joint 1's axis, the frequency of the third input angle).
# ClosedForm3 uses a specialised variant when the robot's twists are exactly
# these and gravity is exactly along joint 1's axis, the general "arm3"
# otherwise. Everything else (a, d, the inertial parameters, the magnitude of
# gravity) stays a runtime constant. The inputs are the sines and cosines of
# theta_1, theta_2 and of theta_3 (frequency (0, 1)) or, with joints 2 and 3
# parallel, of theta_2 + theta_3 (frequency (1, 1)): the link's absolute
# angle, on which most terms depend, so that they are not a product away.
VARIANTS = (
    ("arm3", "any MDH twists alpha_1, alpha_2 and any gravity direction", None, False, (0, 1)),
    (
        "elbow",
        "alpha_1 = +90 deg, alpha_2 = 0 (joints 2 and 3 parallel, perpendicular to joint 1), "
        "gravity along joint 1's axis",
        ((1, 0), (0, 1)),
        True,
        (1, 1),
    ),
)


# --------------------------------------------------------------------------
# model 2: the paper's planar 3-R chain with six mass elements
# --------------------------------------------------------------------------
PM = sp.symbols("m1 m2 m3 m4 m5 m6")
PL = sp.symbols("l2 l3 l4 l5 l6")
PJ = sp.symbols("jm1 jm2 jm3 jm4 jm5 jm6")
PG = sp.Symbol("g")
Q = sp.symbols("q1 q2 q3")


def planar_model():
    """H, C, F, G of the paper's planar chain, derived from the element positions.

    Axes parallel (z), angles from the horizontal x axis, y up, gravity -g y.
    Joint 1 at the origin, joint 2 at distance l3 along link 1, joint 3 at
    distance l5 along link 2. Mass elements (point masses with a moment of
    inertia Jm about their own centre, axis parallel to the joints):

    * body 1 (angle q1): motor 1 m1 at joint 1; link 1 m2 at l2;
    * body 2 (angle q1 + q2): motor 2 m3 at joint 2; link 2 m4 at l4 from
      joint 2; motor 3 m5 at joint 3 (l5 from joint 2);
    * body 3 (angle q1 + q2 + q3): link 3 m6 at l6 from joint 3, pointing
      backwards (towards joint 2: -l6 along the link direction).
    """
    m1, m2, m3, m4, m5, m6 = PM
    l2, l3, l4, l5, l6 = PL
    q1, q2, q3 = Q
    th = [q1, q1 + q2, q1 + q2 + q3]  # absolute angles of links 1, 2, 3
    # A position is a list of (length, link): sum of length * (cos th, sin th).
    j2 = [(l3, 0)]
    j3 = j2 + [(l5, 1)]
    elements = [  # (mass, position, inertia, body)
        (m1, [], PJ[0], 0),
        (m2, [(l2, 0)], PJ[1], 0),
        (m3, j2, PJ[2], 1),
        (m4, j2 + [(l4, 1)], PJ[3], 1),
        (m5, j3, PJ[4], 1),
        (m6, j3 + [(-l6, 2)], PJ[5], 2),
    ]
    # d th[n] / d q[k] = 1 if k <= n; d p / d q_k = sum_{n >= k} r_n (-sin th_n, cos th_n),
    # and (-sin a, cos a) . (-sin b, cos b) = cos(a - b): H needs no trigonometric simplification.
    h = sp.zeros(3, 3)
    pot = 0
    for m, pos, jm, body in elements:
        for i in range(3):
            for j in range(3):
                e = 0
                for r1, n1 in pos:
                    for r2, n2 in pos:
                        if i <= n1 and j <= n2:
                            e += r1 * r2 * sp.cos(th[n1] - th[n2])
                h[i, j] += m * e + (jm if i <= body and j <= body else 0)
        pot += m * PG * sum(r * sp.sin(th[n]) for r, n in pos)
    h = h.applyfunc(sp.expand)

    def dq(expr, k):
        return sp.expand(sp.diff(expr, Q[k]))

    rows = [[h[i, j] for j in range(3)] for i in range(3)]
    gam = [
        [[sp.Rational(1, 2) * (dq(rows[i][j], k) + dq(rows[i][k], j) - dq(rows[j][k], i)) for k in range(3)] for j in range(3)]
        for i in range(3)
    ]
    c = [[sp.factor_terms(sp.expand(gam[i][j][j])) for j in range(3)] for i in range(3)]
    pairs = ((0, 1), (0, 2), (1, 2))
    f = [[sp.factor_terms(sp.expand(2 * gam[i][j][k])) for (j, k) in pairs] for i in range(3)]
    g = [sp.factor_terms(sp.expand(sp.diff(pot, Q[i]))) for i in range(3)]
    return h, c, f, g


def planar_trig_symbols(expr):
    """Replaces sin/cos of q1, q12, q123, q2, q3, q23 by symbols (the paper's c1, c12, s23 ...)."""
    q1, q2, q3 = Q
    names = {
        q1: "1",
        q2: "2",
        q3: "3",
        q1 + q2: "12",
        q2 + q3: "23",
        q1 + q2 + q3: "123",
    }
    rep = {}
    for arg, n in names.items():
        rep[sp.sin(arg)] = sp.Symbol("s" + n)
        rep[sp.cos(arg)] = sp.Symbol("c" + n)
    out = expr.xreplace(rep)
    leftover = out.atoms(sp.sin, sp.cos)
    if leftover:
        raise SystemExit(f"gen_closed_form: unexpected trigonometric term {leftover} in the planar model")
    return out


# --------------------------------------------------------------------------
# Rust printer
# --------------------------------------------------------------------------
def fnum(r):
    """A rational as a Rust f64 literal."""
    if r.q == 1:
        return f"{int(r.p)}.0"
    v = float(r.p) / float(r.q)
    if sp.Rational(repr(v)) != r:
        return f"({int(r.p)}.0 / {int(r.q)}.0)"
    return repr(v)


# Latency model of the emitted code, to order sums and products: a value is
# ready LAT_MUL / LAT_ADD cycles after its last operand. READY holds the ready
# time of each `let` of the function being emitted; the sines and cosines of
# the joint angles are ready at 0, any other name (inputs, derived constants)
# at LAT_INPUT, long before (the sines and cosines cost tens of cycles).
LAT_MUL, LAT_ADD, LAT_INPUT = 4, 3, -40
READY = {}


def start_function(trig_names=()):
    READY.clear()
    READY.update({n: 0 for n in trig_names})


def rs(e):
    """Rust expression for e (Add, Mul, Pow with positive integer exponents, numbers, symbols)."""
    text, _, neg = rs_timed(e)
    return f"(-{text})" if neg else text


def let_line(name, e, indent="    "):
    """`let name = e;`, recording when name is ready."""
    text, t, neg = rs_timed(e)
    READY[name] = t + (1 if neg else 0)
    return f"{indent}let {name} = {'-' if neg else ''}{text};"


def rs_timed(e):
    """(Rust for |e| or e, ready time, whether the text is of -e).

    Sums are built like a Huffman code on ready times: the two operands
    ready first are added first, so that terms that come late (from a long
    chain) enter the sum last and the result is ready as early as the model
    allows; products multiply their earliest factors first.
    """
    if e.is_Symbol:
        return e.name, READY.get(e.name, LAT_INPUT), False
    if e.is_Integer or e.is_Rational:
        return fnum(abs(e)), LAT_INPUT, e < 0
    if e.is_Add:
        heap = []
        for i, t in enumerate(sorted(e.args, key=sp.default_sort_key)):
            text, tt, neg = rs_timed(t)
            heapq.heappush(heap, (tt, i, text, neg))
        n = len(heap)
        while len(heap) > 1:
            ta, _, a, na = heapq.heappop(heap)
            tb, _, b, nb = heapq.heappop(heap)
            if na == nb:
                text, neg = f"({a} + {b})", na
            elif na:
                text, neg = f"({b} - {a})", False
            else:
                text, neg = f"({a} - {b})", False
            heapq.heappush(heap, (max(ta, tb) + LAT_ADD, n, text, neg))
            n += 1
        t, _, text, neg = heap[0]
        return text, t, neg
    if e.is_Mul or (e.is_Pow and e.exp.is_Integer and e.exp > 0):
        coeff, rest = e.as_coeff_Mul()
        neg = coeff < 0
        factors = []
        args = rest.args if rest.is_Mul else ([] if rest == 1 else [rest])
        for a in sorted(args, key=sp.default_sort_key):
            base, times = (a.base, int(a.exp)) if a.is_Pow and a.exp.is_Integer and a.exp > 0 else (a, 1)
            text, t, n = rs_timed(base)
            factors += [(t, text)] * times
            neg ^= n and times % 2 == 1
        if abs(coeff) != 1 or not factors:
            factors.insert(0, (LAT_INPUT, fnum(abs(coeff))))
        factors.sort(key=lambda f: f[0])
        t, text = factors[0]
        for tf, tx in factors[1:]:
            text, t = f"{text} * {tx}", max(t, tf) + LAT_MUL
        return text, t, neg
    raise SystemExit(f"gen_closed_form: cannot print {e!r} as Rust")


def array_rs(flat):
    """Rust for a 3 x 3 matrix given row by row (9 entries) as an array of its
    columns, or for a 3-vector."""
    if len(flat) == 3:
        return "[" + ", ".join(rs(e) for e in flat) + "]"
    cols = [[flat[3 * i + j] for i in range(3)] for j in range(3)]
    return "[" + ", ".join("[" + ", ".join(rs(e) for e in col) + "]" for col in cols) + "]"


def cse_block(exprs, prefix, indent="    "):
    """CSE of a list of expressions: (lines of `let`, list of reduced expressions)."""
    syms = sp.numbered_symbols(prefix)
    repl, red = sp.cse(exprs, symbols=syms, optimizations="basic", order="canonical")
    lines = [let_line(s.name, v, indent) for s, v in repl]
    return lines, red


# --------------------------------------------------------------------------
# file assembly
# --------------------------------------------------------------------------
HEADER = """\
// @generated by tools/gen_closed_form.py -- DO NOT EDIT.
// Regenerate with `python3 tools/gen_closed_form.py` (sympy 1.13.3);
// `python3 tools/gen_closed_form.py --check` verifies this file is current.
//! Closed-form expressions generated symbolically by `tools/gen_closed_form.py`
//! (see its docstring for the derivation). Internal: the public types in
//! `closed_form.rs` own the conventions and the checks.
#![allow(clippy::all, unused_parens, unused_variables, non_snake_case)]

use wide::f64x2;

/// A 3 x 3 matrix as an array of its columns (nalgebra's storage order).
pub(crate) type M3 = [[f64; 3]; 3];
"""


def gen_variant(name, desc, alpha, vertical, third):
    forms = coefficient_forms(alpha, vertical)
    # one evaluated polynomial per distinct form up to a rational factor
    bases = []  # (symbol, form)
    uses = {}  # (i, w) -> (base symbol, factor)
    for i in range(3):
        for w, _ in KIN:
            f = forms[(i, w)]
            if not f:
                continue
            for sym, g in bases:
                r = ratio(f, g)
                if r is not None:
                    uses[(i, w)] = (sym, r)
                    break
            else:
                sym = sp.Symbol(base_name(i, w))
                bases.append((sym, f))
                uses[(i, w)] = (sym, sp.Integer(1))
    consts = Constants()
    poly_exprs = []
    freqs = set()
    for sym, f in bases:
        poly_exprs.append(sp.Add(*[consts.ref(c) * trig_symbol(key) for key, c in sorted(f.items())]))
        freqs |= {key[:2] for key in f if key[:2] != (0, 0)}
    nk = len(consts.exprs)
    up = name.upper()
    plist = ", ".join(s.name for s in PARAMS)
    out = []
    out.append(f"/// Number of derived constants of the `{name}` variant ({desc}).")
    out.append(f"pub(crate) const {up}_NK: usize = {nk};")
    out.append("")
    out.append(f"/// Derived constants (parameter combinations) of the `{name}` variant")
    out.append(f"/// ({desc}), from the raw parameters `p` (see [`ARM3_NP`]).")
    out.append("#[rustfmt::skip]")
    out.append(f"pub(crate) fn {name}_constants(p: &[f64; ARM3_NP]) -> [f64; {up}_NK] {{")
    for i, s in enumerate(PARAMS):
        out.append(f"    let {s.name} = p[{i}];")
    lines, red = cse_block(consts.exprs, "x")
    out += lines
    out.append("    [")
    for e in red:
        out.append(f"        {rs(e)},")
    out.append("    ]")
    out.append("}")
    out.append("")

    unpack = [f"    let k{n} = k[{n}];" for n in range(nk)]
    s3n, c3n = trig_name(*third, "s"), trig_name(*third, "c")
    start_function(("s1", "c1", "s2", "c2", s3n, c3n))
    pre = unpack + [f"    let [[s1, c1], [s2, c2], [{s3n}, {c3n}]] = sc;"]
    pre += harmonic_lines(freqs, ((1, 0), third))
    pre_trig = pre[len(unpack):]
    angle3 = "theta_3" if third == (0, 1) else "theta_2 + theta_3"
    lines, red = cse_block(poly_exprs, "x")
    pre += lines + [let_line(sym.name, e) for (sym, _), e in zip(bases, red)]

    def entry(i, w):
        if (i, w) not in uses:
            return sp.Integer(0)
        sym, r = uses[(i, w)]
        return r * sym

    sig_sc = "sc: [[f64; 2]; 3]"
    out.append(f"/// H, C, F (column by column, nalgebra's order) and G of the `{name}` variant at")
    out.append(f"/// `sc = [[s1, c1], [s2, c2], [{s3n}, {c3n}]]`, the sines and cosines of theta_1, theta_2,")
    out.append(f"/// {angle3} (s1, c1 only used with gravity off joint 1's axis).")
    out.append("#[rustfmt::skip]")
    out.append("#[inline]")
    out.append(
        f"pub(crate) fn {name}_hcfg(k: &[f64; {up}_NK], {sig_sc}) -> (M3, M3, M3, [f64; 3]) {{"
    )
    out += pre
    hflat = [entry(i, f"qdd{j + 1}") for i in range(3) for j in range(3)]
    cflat = [entry(i, f"qd{j + 1}qd{j + 1}") for i in range(3) for j in range(3)]
    fflat = [entry(i, f"qd{j + 1}qd{k + 1}") for i in range(3) for (j, k) in ((0, 1), (0, 2), (1, 2))]
    g = [C1 * entry(i, "c1") + S1 * entry(i, "s1") + entry(i, "1") for i in range(3)]
    lines, red = cse_block(hflat + cflat + fflat + g, "y")
    out += lines
    for nm, lo, hi in (("h", 0, 9), ("c", 9, 18), ("f", 18, 27), ("g", 27, 30)):
        out.append(f"    let {nm} = {array_rs(red[lo:hi])};")
    out.append("    (h, c, f, g)")
    out.append("}")
    out.append("")

    out += pair_tau(name, up, uses, dict(bases), consts, sig_sc, pre_trig)
    return out


def pair_tau(name, up, uses, form_of, consts, sig_sc, pre_trig):
    """`{name}_pair_constants` and `{name}_tau`, the latter in two-lane form.

    tau_i = t_i + sum_n [cos n.q, sin n.q] . M_in (lane-wise product, the
    two lanes added at the end), over the harmonics n = (n2, n3) of the
    forms, with the motion pairs M_in = sum_g m_g K_ing linear in the
    kinematic monomials (K_ing a pair of derived constants, m_g a monomial
    or a sum of monomials whose pairs are proportional) and t_i the
    harmonic-free part. The M_in do not depend on the angles and are formed
    while the sines and cosines are computed; after those come only the
    harmonics (angle addition) and one sum of products per output. The
    pairs are `wide::f64x2` (SSE2 on x86_64): the packing is explicit, so
    the compiler's own vectoriser does not pair the scalar code its way.
    """
    kin = dict(KIN)
    pairs = []  # pair constants (cos, sin) as expressions of the k
    pair_index = {}

    def pair_ref(pc, ps):
        key = (sp.srepr(pc), sp.srepr(ps))
        if key not in pair_index:
            pair_index[key] = len(pairs)
            pairs.append((pc, ps))
        return pair_index[key]

    def nonzero(pair):
        """A pair as a form (its non-zero entries by index), for `ratio`."""
        return {j: x for j, x in enumerate(pair) if x != 0}

    motions = []  # distinct motion sums, splatted once each
    motion_index = {}

    def motion_ref(e):
        key = sp.srepr(e)
        if key not in motion_index:
            motion_index[key] = len(motions)
            motions.append(e)
        return motion_index[key]

    harmonics = sorted({k[:2] for f in form_of.values() for k in f if k[:2] != (0, 0)})
    assert all(canonical(*n) for n in harmonics), harmonics
    per_output = []  # [(scalar part, [(harmonic, [(motion idx, pair idx)])])]
    for i in range(3):
        scalar = sp.Integer(0)
        terms = {}
        for w, _ in KIN:
            if (i, w) not in uses:
                continue
            sym, r = uses[(i, w)]
            f = form_of[sym]
            for key, c in f.items():
                if key[:2] == (0, 0):
                    scalar += r * consts.ref(c) * kin[w]
            for n in harmonics:
                pc = r * consts.ref(f[n + ("c",)]) if n + ("c",) in f else sp.Integer(0)
                ps = r * consts.ref(f[n + ("s",)]) if n + ("s",) in f else sp.Integer(0)
                if pc == 0 and ps == 0:
                    continue
                groups = terms.setdefault(n, [])
                for g in groups:
                    rho = ratio(nonzero((pc, ps)), nonzero(g[0]))
                    if rho is not None:
                        g[1].append(rho * kin[w])
                        break
                else:
                    groups.append(((pc, ps), [kin[w]]))
        hs = []
        for n in harmonics:
            if n not in terms:
                continue
            hs.append((n, [(motion_ref(sp.Add(*ms)), pair_ref(*pk)) for pk, ms in terms[n]]))
        per_output.append((scalar, hs))

    out = []
    nkp = len(pairs)
    out.append(f"/// Number of constant pairs of the `{name}` variant's `tau`.")
    out.append(f"pub(crate) const {up}_NKP: usize = {nkp};")
    out.append("")
    out.append(f"/// The `(cos, sin)` coefficient pairs of the `{name}` variant's `tau`, from its constants.")
    out.append("#[rustfmt::skip]")
    out.append(f"pub(crate) fn {name}_pair_constants(k: &[f64; {up}_NK]) -> [f64x2; {up}_NKP] {{")
    ks = {str(x) for pc, ps in pairs for x in (pc + ps).free_symbols}
    for kname in sorted(ks, key=lambda t: int(t[1:])):
        out.append(f"    let {kname} = k[{kname[1:]}];")
    out.append("    [")
    for pc, ps in pairs:
        out.append(f"        f64x2::new([{rs(pc) if pc != 0 else '0.0'}, {rs(ps) if ps != 0 else '0.0'}]),")
    out.append("    ]")
    out.append("}")
    out.append("")
    out.append(f"/// `tau = H qdd + C qd^2 + F qdqd + G` of the `{name}` variant, in two-lane form (see")
    out.append("/// `tools/gen_closed_form.py`, `pair_tau`), without forming H, C or F.")
    out.append("#[rustfmt::skip]")
    out.append("#[inline]")
    out.append(
        f"pub(crate) fn {name}_tau(k: &[f64; {up}_NK], kp: &[f64x2; {up}_NKP], {sig_sc}, "
        "qd: [f64; 3], qdd: [f64; 3]) -> [f64; 3] {"
    )
    out.append("    let [qd1, qd2, qd3] = qd;")
    out.append("    let [qdd1, qdd2, qdd3] = qdd;")
    assert pre_trig[0].lstrip().startswith("let [[s1, c1]")
    out.append(pre_trig[0])
    # the motion sums, scalar (CSE), then splatted
    used_k = set()
    scal = [sc for sc, _ in per_output]
    for e in scal:
        used_k |= {str(x) for x in e.free_symbols if str(x).startswith("k")}
    for kname in sorted(used_k, key=lambda t: int(t[1:])):
        out.append(f"    let {kname} = k[{kname[1:]}];")
    lines, red = cse_block(motions + scal, "y")
    out += lines
    for j, e in enumerate(red[: len(motions)]):
        if e != 1:
            out.append(f"    let m{j} = f64x2::splat({rs(e)});")
    tsc = red[len(motions):]
    # harmonics: scalars from the angle-addition lines, then packed
    out += pre_trig[1:]
    for n in harmonics:
        out.append(f"    let {trig_name(*n, 'e')} = f64x2::new([{trig_name(*n, 'c')}, {trig_name(*n, 's')}]);")

    def tree(items):
        while len(items) > 1:
            nxt = [f"({items[j]} + {items[j + 1]})" for j in range(0, len(items) - 1, 2)]
            if len(items) % 2:
                nxt.append(items[-1])
            items = nxt
        return items[0]

    one = motion_index.get(sp.srepr(sp.Integer(1)))
    done = {}  # motion-pair text -> the name it was given
    for i, (_, hs) in enumerate(per_output):
        prods = []
        for n, mps in hs:
            mp = tree([f"kp[{pk}]" if m == one else f"m{m} * kp[{pk}]" for m, pk in mps])
            if mp not in done:
                done[mp] = f"p{i + 1}_{trig_name(*n, '')}"
                out.append(f"    let {done[mp]} = {mp};")
            prods.append(f"{trig_name(*n, 'e')} * {done[mp]}")
        out.append(f"    let [a{i + 1}, b{i + 1}] = ({tree(prods)}).to_array();")
    outs = []
    for i, e in enumerate(tsc):
        t = f"(a{i + 1} + b{i + 1})"
        outs.append(t if e == 0 else f"({rs(e)} + {t})")
    out.append(f"    [{', '.join(outs)}]")
    out.append("}")
    return out


def gen_arm3():
    plist = ", ".join(s.name for s in PARAMS)
    out = []
    out.append(f"/// Number of raw parameters: `p = [{plist}]`:")
    out.append("/// MDH `sin`/`cos` of alpha_1, `a_1`, `d_2`, `sin`/`cos` of alpha_2, `a_2`, `d_3`; gravity in")
    out.append("/// frame 1 at theta_1 = 0 `RotX(alpha_0)^T g`; per body: mass, first moment, inertia about the")
    out.append("/// frame origin `[ixx, iyy, izz, ixy, ixz, iyz]`.")
    out.append(f"pub(crate) const ARM3_NP: usize = {len(PARAMS)};")
    out.append("")
    for v in VARIANTS:
        out += gen_variant(*v)
        out.append("")
    return out[:-1]


def gen_planar():
    h, c, f, g = planar_model()
    conv = planar_trig_symbols
    hflat = [conv(h[i, j]) for i in range(3) for j in range(3)]
    cflat = [conv(c[i][j]) for i in range(3) for j in range(3)]
    fflat = [conv(f[i][j]) for i in range(3) for j in range(3)]
    gflat = [conv(x) for x in g]
    out = []
    out.append("/// H, C, F (column by column, nalgebra's order) and G of the paper's planar model, from the sines and")
    out.append("/// cosines of q1, q2, q3, q1+q2, q2+q3, q1+q2+q3.")
    out.append("/// Parameters: `m = [m1..m6]`, `l = [l2..l6]`, `jm = [Jm1..Jm6]`, `g`.")
    out.append("/// Verified formulas (the errata are in docs/paper-errata.md):")
    out.append("///")
    out.append("/// ```text")
    for name, lst in (("h", hflat), ("c", cflat), ("f", fflat)):
        for i in range(3):
            for j in range(3):
                if name == "h" and j < i:
                    continue
                e = lst[3 * i + j]
                out.append(f"/// {name}{i + 1}{j + 1} = {sp.sstr(e)}")
    for i in range(3):
        out.append(f"/// g{i + 1} = {sp.sstr(gflat[i])}")
    out.append("/// ```")
    out.append("#[rustfmt::skip]")
    out.append("#[inline]")
    out.append(
        "pub(crate) fn planar_hcfg(m: &[f64; 6], l: &[f64; 5], jm: &[f64; 6], g: f64, "
        "sc: [[f64; 2]; 6]) -> (M3, M3, M3, [f64; 3]) {"
    )
    out.append("    let [m1, m2, m3, m4, m5, m6] = *m;")
    out.append("    let [l2, l3, l4, l5, l6] = *l;")
    out.append("    let [jm1, jm2, jm3, jm4, jm5, jm6] = *jm;")
    out.append("    let [[s1, c1], [s2, c2], [s3, c3], [s12, c12], [s23, c23], [s123, c123]] = sc;")
    lines, red = cse_block(hflat + cflat + fflat + gflat, "x")
    out += lines
    for name, lo, hi in (("h", 0, 9), ("c", 9, 18), ("f", 18, 27), ("g", 27, 30)):
        out.append(f"    let {name} = {array_rs(red[lo:hi])};")
    out.append("    (h, c, f, g)")
    out.append("}")
    return out


def generate():
    parts = [HEADER.rstrip("\n"), ""]
    parts += gen_arm3()
    parts.append("")
    parts += gen_planar()
    return "\n".join(parts) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if the committed output differs")
    ap.add_argument("--out", default=OUT, help="output path (default: %(default)s)")
    args = ap.parse_args()
    if sp.__version__ != "1.13.3":
        print(
            f"gen_closed_form: warning: sympy {sp.__version__} (the committed output was made with 1.13.3; "
            "another version may print terms in another order)",
            file=sys.stderr,
        )
    text = generate()
    rel = os.path.relpath(args.out, REPO)
    if args.check:
        try:
            with open(args.out, encoding="utf-8") as fh:
                current = fh.read()
        except FileNotFoundError:
            print(f"gen_closed_form --check: {rel} does not exist; run python3 tools/gen_closed_form.py", file=sys.stderr)
            return 1
        if current != text:
            a = current.splitlines()
            b = text.splitlines()
            line = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
            print(
                f"gen_closed_form --check: {rel} is out of date (first difference at line {line + 1}); "
                "run python3 tools/gen_closed_form.py and commit the result",
                file=sys.stderr,
            )
            return 1
        print(f"gen_closed_form --check: {rel} is up to date")
        return 0
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as fh:
        fh.write(text)
    print(f"gen_closed_form: wrote {rel}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
