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

1. ``arm3``: joints 1-3 of any modified-DH (Craig) arm,
   ``T(i-1 -> i) = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(q_i) TransZ(d_i)``,
   with the MDH parameters and the 3 x 10 standard inertial parameters of the
   bodies (mass m, first moment h = m c and inertia about the frame origin
   I_o, all in the body's own MDH frame) as *symbols*: they are runtime
   constants. The kinetic energy is written in the first-moment form
   ``K_i = 1/2 m |v_o|^2 + v_o . (w x h) + 1/2 w . I_o w`` (v_o, w the
   velocity of the frame origin and the angular velocity, body coordinates),
   which is linear in the 10 parameters of each body; ``H = d^2 K / dqd^2``.
   Everything is expressed in frame 1, so H and C, F depend on q2, q3 only.
   The potential is ``P = -g1 . M(q2, q3)`` with M the first moment of the
   three bodies about the origin of frame 1 in frame-1 coordinates and
   ``g1 = RotZ(q1)^T RotX(alpha_0)^T g`` the gravity vector in frame 1
   (``dg1/dq1 = (g1_y, -g1_x, 0)`` gives G1 by the chain rule). a_0 and d_1
   are a constant base offset and drop out; alpha_0 enters through g1 only.

   Code generation (the base-parameter idea): every entry of H, C, F, M,
   dM/dq2, dM/dq3 is expanded as a polynomial in s2, c2, s3, c3 (sin and cos
   of q2, q3; reduced with s^2 = 1 - c^2) whose coefficients are polynomials
   in the parameters. Each distinct coefficient (up to sign) becomes one
   derived constant ``k[n]``, computed once by ``arm3_constants`` when the
   model is built; the hot functions ``arm3_hcfg`` and ``arm3_tau`` evaluate
   only the trigonometric monomials and their linear combinations, after
   common-subexpression elimination (``sympy.cse``).

2. ``planar``: the paper's printed model, a planar 3-R chain with parallel
   axes and gravity in the plane (see ``planar_model`` below), derived from
   the positions of its six mass elements and emitted in full (H, C, F, G).
"""

import argparse
import os
import sys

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
PAIRS = ((S2, C2), (S3, C3))  # (sin, cos) of q2 and of q3

# MDH geometry of joints 2 and 3 (joint 1's alpha_0, a_0, d_1 drop out).
SA1, CA1, A1, D2, SA2, CA2, A2, D3 = sp.symbols("sa1 ca1 a1 d2 sa2 ca2 a2 d3")
GEOM = (SA1, CA1, A1, D2, SA2, CA2, A2, D3)

INERTIAL_NAMES = ("m", "hx", "hy", "hz", "ixx", "iyy", "izz", "ixy", "ixz", "iyz")
INERTIAL = [sp.symbols(" ".join(f"{n}{i}" for n in INERTIAL_NAMES)) for i in (1, 2, 3)]

# Order of the parameter array passed to arm3_constants.
PARAMS = list(GEOM) + [s for body in INERTIAL for s in body]

G1X, G1Y, G1Z = sp.symbols("g1x g1y g1z")  # gravity in frame 1, per call
QD = sp.symbols("qd1 qd2 qd3")
QDD = sp.symbols("qdd1 qdd2 qdd3")


def rot_x(s, c):
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_z(s, c):
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def cross(a, b):
    return a.cross(b)


# --------------------------------------------------------------------------
# trigonometric polynomials: dict {(e_s2, e_c2, e_s3, e_c3): coeff}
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


def trig_poly(expr):
    """expr -> {(e_s2, e_c2, e_s3, e_c3): coefficient}, reduced with s^2 = 1 - c^2
    for q2, q3 and for the twists alpha_1, alpha_2."""
    red = reduce_pairs(expr, PAIRS + GEOM_PAIRS)
    out = {}
    for mono, coeff in red.items():
        m = mono[:4]
        g = mono[4:]
        out[m] = out.get(m, 0) + coeff * SA1 ** g[0] * CA1 ** g[1] * SA2 ** g[2] * CA2 ** g[3]
    return {m: sp.expand(c) for m, c in out.items() if sp.expand(c) != 0}


def mono_expr(mono):
    s2, c2, s3, c3 = mono
    return S2**s2 * C2**c2 * S3**s3 * C3**c3


def poly_expr(poly):
    return sp.Add(*[c * mono_expr(m) for m, c in sorted(poly.items())])


def d_dq(expr, joint):
    """d/dq_joint of an expression in (s, c) of q2, q3: ds/dq = c, dc/dq = -s."""
    s, c = PAIRS[joint - 2]
    return sp.expand(c * sp.diff(expr, s) - s * sp.diff(expr, c))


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


def in_constants(expr, consts):
    """expr (trig x params) -> sum of k[n] * monomial."""
    poly = trig_poly(expr)
    return sp.Add(*[consts.ref(c) * mono_expr(m) for m, c in sorted(poly.items())])


PAIRS3 = ((0, 1), (0, 2), (1, 2))  # the velocity products of F's columns


def arm3_outputs():
    """The generated pieces of the arm model.

    Returns (polys, c, f, g, consts): ``polys`` is a list of (name, expr) of
    the trigonometric polynomials evaluated at run time (H's upper triangle,
    dH/dq2, dH/dq3, M, dM/dq2, dM/dq3, in terms of the constants k[n]);
    c, f (3 x 3) and g (3) are expressions in those names. Christoffel
    symbols are formed from the derivatives of H, not expanded on their own:
    ``Gamma_ijk = 1/2 (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i)``, dH/dq1 = 0.
    """
    h, mom = arm3_model()
    consts = Constants()
    polys = []
    hs = [[None] * 3 for _ in range(3)]
    dh = [[[sp.Integer(0)] * 3 for _ in range(3)] for _ in range(3)]  # dh[k][i][j] = dH_ij/dq_k
    for i in range(3):
        for j in range(i, 3):
            e = sp.expand(h[i, j])
            name = sp.Symbol(f"h{i + 1}{j + 1}")
            polys.append((name, in_constants(e, consts)))
            hs[i][j] = hs[j][i] = name
            for k in (2, 3):
                d = d_dq(e, k)
                if d != 0:
                    dname = sp.Symbol(f"dh{k}_{i + 1}{j + 1}")
                    polys.append((dname, in_constants(d, consts)))
                    dh[k - 1][i][j] = dh[k - 1][j][i] = dname

    def gam(i, j, k):
        return sp.Rational(1, 2) * (dh[k][i][j] + dh[j][i][k] - dh[i][j][k])

    c = [[sp.expand(gam(i, j, j)) for j in range(3)] for i in range(3)]
    f = [[sp.expand(2 * gam(i, j, k)) for (j, k) in PAIRS3] for i in range(3)]
    mk, dm2, dm3 = [], [], []
    for i, axis in enumerate("xyz"):
        for lst, name, e in (
            (mk, f"m{axis}", mom[i]),
            (dm2, f"dm2{axis}", d_dq(mom[i], 2)),
            (dm3, f"dm3{axis}", d_dq(mom[i], 3)),
        ):
            sym = sp.Symbol(name)
            polys.append((sym, in_constants(e, consts)))
            lst.append(sym)
    g = [
        -(G1Y * mk[0] - G1X * mk[1]),
        -(G1X * dm2[0] + G1Y * dm2[1] + G1Z * dm2[2]),
        -(G1X * dm3[0] + G1Y * dm3[1] + G1Z * dm3[2]),
    ]
    return polys, hs, c, f, g, consts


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


def rs(e):
    """Rust expression for e (Add, Mul, Pow with positive integer exponents, numbers, symbols)."""
    if e.is_Symbol:
        return e.name
    if e.is_Integer or e.is_Rational:
        return fnum(e) if e >= 0 else f"(-{fnum(-e)})"
    if e.is_Add:
        terms = sorted(e.args, key=sp.default_sort_key)
        out = ""
        for i, t in enumerate(terms):
            coeff, rest = t.as_coeff_Mul()
            neg = coeff < 0
            body = rs_mul(-coeff if neg else coeff, rest)
            if i == 0:
                out = f"-{body}" if neg else body
            else:
                out += f" - {body}" if neg else f" + {body}"
        return f"({out})"
    if e.is_Mul:
        coeff, rest = e.as_coeff_Mul()
        if coeff < 0:
            return f"(-{rs_mul(-coeff, rest)})"
        return rs_mul(coeff, rest)
    if e.is_Pow and e.exp.is_Integer and e.exp > 0:
        b = rs(e.base)
        return "(" + " * ".join([b] * int(e.exp)) + ")"
    raise SystemExit(f"gen_closed_form: cannot print {e!r} as Rust")


def rs_mul(coeff, rest):
    """Rust for coeff * rest with coeff >= 0."""
    factors = []
    if rest.is_Mul:
        args = sorted(rest.args, key=sp.default_sort_key)
    elif rest == 1:
        args = []
    else:
        args = [rest]
    for a in args:
        if a.is_Pow and a.exp.is_Integer and a.exp > 0:
            factors += [rs(a.base)] * int(a.exp)
        else:
            factors.append(rs(a))
    if coeff != 1 or not factors:
        factors.insert(0, fnum(coeff))
    return " * ".join(factors)


def cse_block(exprs, prefix, indent="    "):
    """CSE of a list of expressions: (lines of `let`, list of reduced expressions)."""
    syms = sp.numbered_symbols(prefix)
    repl, red = sp.cse(exprs, symbols=syms, optimizations="basic", order="canonical")
    lines = [f"{indent}let {s.name} = {rs(v)};" for s, v in repl]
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
"""


def gen_arm3():
    polys, hs, c, f, g, consts = arm3_outputs()
    nk = len(consts.exprs)
    out = []
    plist = ", ".join(s.name for s in PARAMS)
    out.append("/// Number of derived constants of the 3-joint arm model.")
    out.append(f"pub(crate) const ARM3_NK: usize = {nk};")
    out.append(f"/// Number of raw parameters: `[{plist}]`.")
    out.append(f"pub(crate) const ARM3_NP: usize = {len(PARAMS)};")
    out.append("")
    out.append("/// Derived constants (parameter combinations) of the 3-joint arm model,")
    out.append(f"/// from the raw parameters `p = [{plist}]`")
    out.append("/// (MDH `sin`/`cos` of alpha_1, alpha_2, a_1, d_2, a_2, d_3; per body: mass,")
    out.append("/// first moment, inertia about the frame origin `[ixx, iyy, izz, ixy, ixz, iyz]`).")
    out.append("#[rustfmt::skip]")
    out.append("pub(crate) fn arm3_constants(p: &[f64; ARM3_NP]) -> [f64; ARM3_NK] {")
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
    # the trigonometric polynomials, shared by both functions
    names = [n for n, _ in polys]
    lines, red = cse_block([e for _, e in polys], "x")
    poly_lines = lines + [f"    let {n.name} = {rs(e)};" for n, e in zip(names, red)]

    out.append("/// H, C, F (row-major) and G of the 3-joint arm model at (s2, c2, s3, c3),")
    out.append("/// the gravity vector `g1` in frame 1 [m/s^2].")
    out.append("#[rustfmt::skip]")
    out.append("#[inline]")
    out.append(
        "pub(crate) fn arm3_hcfg(k: &[f64; ARM3_NK], s2: f64, c2: f64, s3: f64, c3: f64, g1: [f64; 3]) "
        "-> ([f64; 9], [f64; 9], [f64; 9], [f64; 3]) {"
    )
    out += unpack
    out.append("    let [g1x, g1y, g1z] = g1;")
    out += poly_lines
    hflat = [hs[i][j] for i in range(3) for j in range(3)]
    cflat = [c[i][j] for i in range(3) for j in range(3)]
    fflat = [f[i][j] for i in range(3) for j in range(3)]
    lines, red = cse_block(hflat + cflat + fflat + g, "y")
    out += lines
    for name, lo, hi in (("h", 0, 9), ("c", 9, 18), ("f", 18, 27), ("g", 27, 30)):
        out.append(f"    let {name} = [{', '.join(rs(e) for e in red[lo:hi])}];")
    out.append("    (h, c, f, g)")
    out.append("}")
    out.append("")

    qq = [QD[j] * QD[k] for (j, k) in PAIRS3]
    qsq = [QD[i] ** 2 for i in range(3)]
    taus = []
    for i in range(3):
        t = g[i]
        for j in range(3):
            t += hs[i][j] * QDD[j] + c[i][j] * qsq[j] + f[i][j] * qq[j]
        taus.append(sp.expand(t))
    out.append("/// `tau = H qdd + C qd^2 + F qdqd + G` of the 3-joint arm model, without forming C and F.")
    out.append("#[rustfmt::skip]")
    out.append("#[inline]")
    out.append(
        "pub(crate) fn arm3_tau(k: &[f64; ARM3_NK], s2: f64, c2: f64, s3: f64, c3: f64, g1: [f64; 3], "
        "qd: [f64; 3], qdd: [f64; 3]) -> [f64; 3] {"
    )
    out += unpack
    out.append("    let [g1x, g1y, g1z] = g1;")
    out.append("    let [qd1, qd2, qd3] = qd;")
    out.append("    let [qdd1, qdd2, qdd3] = qdd;")
    out += poly_lines
    lines, red = cse_block(taus, "y")
    out += lines
    out.append(f"    [{', '.join(rs(e) for e in red)}]")
    out.append("}")
    return out


def gen_planar():
    h, c, f, g = planar_model()
    conv = planar_trig_symbols
    hflat = [conv(h[i, j]) for i in range(3) for j in range(3)]
    cflat = [conv(c[i][j]) for i in range(3) for j in range(3)]
    fflat = [conv(f[i][j]) for i in range(3) for j in range(3)]
    gflat = [conv(x) for x in g]
    out = []
    out.append("/// H, C, F (row-major) and G of the paper's planar model, from the sines and")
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
        "sc: [[f64; 2]; 6]) -> ([f64; 9], [f64; 9], [f64; 9], [f64; 3]) {"
    )
    out.append("    let [m1, m2, m3, m4, m5, m6] = *m;")
    out.append("    let [l2, l3, l4, l5, l6] = *l;")
    out.append("    let [jm1, jm2, jm3, jm4, jm5, jm6] = *jm;")
    out.append("    let [[s1, c1], [s2, c2], [s3, c3], [s12, c12], [s23, c23], [s123, c123]] = sc;")
    lines, red = cse_block(hflat + cflat + fflat + gflat, "x")
    out += lines
    for name, lo, hi in (("h", 0, 9), ("c", 9, 18), ("f", 18, 27), ("g", 27, 30)):
        out.append(f"    let {name} = [{', '.join(rs(e) for e in red[lo:hi])}];")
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
