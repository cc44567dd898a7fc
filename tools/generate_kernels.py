#!/usr/bin/env python
"""Generate ``src/gbmpc/_kernels_generated.py``: closed-form M_L(q) and h_L(q, q̇).

Usage (from the repository root)::

    .venv/bin/python tools/generate_kernels.py            # (re)write the module
    .venv/bin/python tools/generate_kernels.py --check    # exit 1 if the file is stale

Derivation (sympy, symbolic parameters).  Mode L: the left ankle is a fixed pivot at the
origin and ``q = (theta_body, theta_hip_l, theta_hip_r, theta_knee_l, theta_knee_r)`` is a full
set of coordinates.  With the kinematics of ``shared/design/model.md``

* ``phi_thigh_i = theta_hip_i - theta_body``, ``phi_shank_i = phi_thigh_i - theta_knee_i``,
  ``e(phi) = (sin phi, -cos phi)``;
* hip = -(l_thigh e(phi_thigh_l) + l_shank e(phi_shank_l)) (the chain seen from the ankle);
* torso COM = hip + c_body l_body (sin theta_body, cos theta_body);
* thigh COM = hip + c_thigh l_thigh e(phi_thigh_i);
* shank COM = knee_i + c_shank l_shank e(phi_shank_i), knee_i = hip + l_thigh e(phi_thigh_i);

the Lagrangian is ``L = T - V`` with ``T = sum ½ m |v_c|² + ½ I ω²`` (ω = θ̇_body, φ̇_thigh,
φ̇_shank) and ``V = sum m g y_c``.  Then ``M = ∂²T/∂q̇²`` and, from the Euler-Lagrange
equations, ``h = (∂²T/∂q̇∂q) q̇ - ∂T/∂q + ∂V/∂q``, so that ``M q̈ + h = B u``.

Emission.  Products of trigonometric functions are turned into sums (sympy's ``TR8``), so each
entry is a linear combination, with parameter-only coefficients, of ``cos``/``sin`` of integer
combinations of q.  In h the velocities are rewritten in the absolute link rates
``r = (θ̇_body, φ̇_thigh_l, φ̇_shank_l, φ̇_thigh_r, φ̇_shank_r)`` (a constant invertible map of
q̇), where the centrifugal/Coriolis terms are sums of ``sin(.) r_j²`` (the cross terms cancel).
Every trigonometric atom is evaluated from the sines and cosines of the five absolute angles by
the angle-addition formulas (10 transcendental calls per state).  Each output is then
``K(p) @ basis(q, q̇)``: the basis functions (1, ±sin/cos of the atoms, atom × r_j²) are a
gather from small per-state tables, and K is a constant matrix of parameter coefficients built
once per call; the coefficients go through ``sympy.cse``.  M is assembled from its 15
upper-triangle entries.  The generated code works in blocks of ``CHUNK`` states (cache, and
no BLAS threading on the tiny products).  Everything is sorted, so the output text is
deterministic (checked under different ``PYTHONHASHSEED``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter
from sympy.simplify.fu import TR8

ROOT = Path(__file__).resolve().parents[1]
TARGET = ROOT / "src" / "gbmpc" / "_kernels_generated.py"
COMMAND = ".venv/bin/python tools/generate_kernels.py"

#: Order of the parameter vector ``p`` of the generated functions.
PARAM_NAMES = (
    "m_body",
    "m_thigh",
    "m_shank",
    "l_body",
    "l_thigh",
    "l_shank",
    "c_body",
    "c_thigh",
    "c_shank",
    "I_body",
    "I_thigh",
    "I_shank",
    "g",
)

_ABS_NAMES = ("theta_body", "phi_thigh_l", "phi_shank_l", "phi_thigh_r", "phi_shank_r")


class _Printer(PythonCodePrinter):
    """Plain-Python printer (no module prefixes are needed: only + - * ** appear)."""


def _pr(expr) -> str:
    return _Printer({"standard": "python3"}).doprint(expr)


# --------------------------------------------------------------------------- derivation
def derive():
    """Symbolic M_L (dict over the upper triangle) and h_L (list of 5) plus the symbols."""
    q = sp.symbols("q0:5", real=True)
    qd = sp.symbols("qd0:5", real=True)
    P = dict(zip(PARAM_NAMES, sp.symbols(" ".join(PARAM_NAMES), positive=True), strict=True))
    mb, mt, ms = P["m_body"], P["m_thigh"], P["m_shank"]
    lb, lt, ls = P["l_body"], P["l_thigh"], P["l_shank"]
    cb, ct, cs = P["c_body"], P["c_thigh"], P["c_shank"]
    Ib, It, Is, g = P["I_body"], P["I_thigh"], P["I_shank"], P["g"]

    tb = q[0]
    pt_l, pt_r = q[1] - tb, q[2] - tb
    ps_l, ps_r = pt_l - q[3], pt_r - q[4]

    def e(phi):
        return sp.Matrix([sp.sin(phi), -sp.cos(phi)])

    hip = -(lt * e(pt_l) + ls * e(ps_l))
    knee_l, knee_r = hip + lt * e(pt_l), hip + lt * e(pt_r)
    bodies = [  # (mass, inertia about the COM, COM position, absolute angle)
        (mb, Ib, hip + cb * lb * sp.Matrix([sp.sin(tb), sp.cos(tb)]), tb),
        (mt, It, hip + ct * lt * e(pt_l), pt_l),
        (ms, Is, knee_l + cs * ls * e(ps_l), ps_l),
        (mt, It, hip + ct * lt * e(pt_r), pt_r),
        (ms, Is, knee_r + cs * ls * e(ps_r), ps_r),
    ]
    qv, qdv = sp.Matrix(q), sp.Matrix(qd)
    T = sp.Integer(0)
    V = sp.Integer(0)
    for m, inertia, c, ang in bodies:
        v = c.jacobian(qv) * qdv
        w = sum(sp.diff(ang, q[i]) * qd[i] for i in range(5))
        T += m * v.dot(v) / 2 + inertia * w**2 / 2
        V += m * g * c[1]

    def tidy(x):
        return sp.expand(TR8(sp.expand(x)))

    M = {(i, j): tidy(sp.diff(T, qd[i], qd[j])) for i in range(5) for j in range(i, 5)}
    p_mom = [sp.diff(T, x) for x in qd]
    h = [
        sum(sp.diff(p_mom[i], q[k]) * qd[k] for k in range(5)) - sp.diff(T, q[i]) + sp.diff(V, q[i])
        for i in range(5)
    ]
    # absolute link rates r = A q̇, and back-substitution q̇ = A⁻¹ r
    absang = [tb, pt_l, ps_l, pt_r, ps_r]
    A = sp.Matrix(absang).jacobian(qv)
    r = sp.symbols("r0:5", real=True)
    back = dict(zip(qd, list(A.inv() * sp.Matrix(r)), strict=True))
    h = [sp.expand(tidy(x).subs(back)) for x in h]
    # the velocity terms are sums of sin(.) r_j^2: the cross terms r_i r_j (i != j) cancel
    for x in h:
        for term in sp.Add.make_args(x):
            powers = [term.as_powers_dict().get(s, 0) for s in r]
            assert sum(powers) in (0, 2) and max(powers) in (0, 2), term
    return {"q": q, "qd": qd, "P": P, "M": M, "h": h, "A": A, "r": r, "absang": absang}


# --------------------------------------------------------------------------- emission
def _canonical(arg):
    """(key, sign) with ``arg = sign * key``; of ±arg, key is sympy's sign-canonical one."""
    arg = sp.expand(arg)
    if arg.could_extract_minus_sign():
        return sp.expand(-arg), -1
    return arg, 1


def _kernel(d, *, name, args, doc, outputs, with_rates, matrix):
    """Source lines of one kernel function.

    ``outputs`` is a list of (index, expr); index is (i, j) for the upper triangle of a
    symmetric matrix (``matrix=True``) or i for a vector.
    """
    q, r = d["q"], d["r"]
    A = d["A"]
    Ainv = A.inv()
    phi = sp.symbols("a0:5", real=True)
    q_of_phi = dict(zip(q, list(Ainv * sp.Matrix(phi)), strict=True))
    sb = sp.symbols("s0:5", real=True)
    cb = sp.symbols("c0:5", real=True)
    base = {sp.sin(a): s for a, s in zip(phi, sb, strict=True)}
    base.update({sp.cos(a): c for a, c in zip(phi, cb, strict=True)})

    exprs = [x for _, x in outputs]
    # 1. trigonometric atoms, keyed by their canonical argument
    keys = sorted(
        {_canonical(f.args[0])[0] for x in exprs for f in x.atoms(sp.sin, sp.cos)},
        key=sp.default_sort_key,
    )
    Csym = sp.symbols(f"C0:{len(keys)}", real=True)
    Ssym = sp.symbols(f"S0:{len(keys)}", real=True)
    subs = {}
    for x in exprs:
        for f in x.atoms(sp.sin, sp.cos):
            key, sign = _canonical(f.args[0])
            j = keys.index(key)
            subs[f] = Csym[j] if isinstance(f, sp.cos) else sign * Ssym[j]
    atom_syms = list(Csym) + list(Ssym)
    variables = atom_syms + (list(r) if with_rates else [])

    # 2. each output as {variable monomial: parameter coefficient}
    parts = []
    for idx, x in outputs:
        groups: dict = {}
        for term in sp.Add.make_args(sp.expand(x.xreplace(subs))):
            coef, var = term.as_independent(*variables, as_Add=False)
            groups[var] = groups.get(var, sp.Integer(0)) + coef
        g = {v: sp.factor(c) for v, c in groups.items() if sp.expand(c) != 0}
        parts.append((idx, g))

    # 3. the table Z of per-state values: 1, sin a_i, cos a_i, then the atoms that are not
    #    ±(one base function), each by the addition formula as sig1 (P1 + sig12 P2)
    ztab = [sp.Integer(1)] + list(sb) + list(cb)
    zrow: dict = {}  # atom symbol -> (sign, row of Z)
    products = []  # (row, (i1, j1), (i2, j2), sig12, comment)
    used = sorted(
        {s for _, g in parts for v in g for s in v.free_symbols if s in atom_syms},
        key=atom_syms.index,
    )
    for s in used:
        key = keys[atom_syms.index(s) % len(keys)]
        f = sp.cos if s in Csym else sp.sin
        y = sp.expand(sp.expand_trig(f(sp.expand(key.xreplace(q_of_phi))))).xreplace(base)
        if y.is_Symbol or (-y).is_Symbol:
            zrow[s] = (1, ztab.index(y)) if y.is_Symbol else (-1, ztab.index(-y))
            continue
        terms = sorted(sp.Add.make_args(y), key=sp.default_sort_key)
        assert len(terms) == 2, y
        fac = []
        for t in terms:
            c, rest = t.as_coeff_Mul()
            a, b = sorted(rest.as_ordered_factors(), key=ztab.index)
            assert abs(c) == 1 and a * b == rest, t
            fac.append((int(c), ztab.index(a), ztab.index(b)))
        row = len(ztab) + len(products)
        products.append((row, fac[0][1:], fac[1][1:], fac[0][0] * fac[1][0], f"{f}({_pr(key)})"))
        zrow[s] = (fac[0][0], row)

    # 4. basis functions: Z row x R row, R = (1, r_0^2, ..., r_4^2)
    def split(v):
        return v.as_independent(*r, as_Add=False) if with_rates else (v, sp.Integer(1))

    rtab = [sp.Integer(1)] + [x**2 for x in r]

    def basis_of(v) -> tuple[int, int, int]:
        """(sign, Z row, R row) of a variable monomial."""
        atom, mono = split(v)
        sign, zr = (1, 0) if atom == 1 else zrow[atom]
        return sign, zr, rtab.index(mono)

    basis = sorted({basis_of(v)[1:] for _, g in parts for v in g})
    K = [["0.0"] * len(basis) for _ in parts]

    # 5. parameter coefficients, sign-normalised, through one cse
    coefs: list = []
    for _, g in parts:
        for c in g.values():
            c = -c if c.could_extract_minus_sign() else c
            if c != 1 and c not in coefs:
                coefs.append(c)
    repl, reduced = sp.cse(coefs, symbols=sp.numbered_symbols("x"), order="canonical")
    kname = {c: f"k{i}" for i, c in enumerate(coefs)}
    for row_i, (_, g) in enumerate(parts):
        for v, c in g.items():
            sign, zr, rr = basis_of(v)
            if c.could_extract_minus_sign():
                sign, c = -sign, -c
            col = basis.index((zr, rr))
            assert K[row_i][col] == "0.0"
            K[row_i][col] = ("-" if sign < 0 else "") + ("1.0" if c == 1 else kname[c])

    # 6. text
    pre = name.upper().replace("MASS_MATRIX", "M").replace("BIAS", "H")
    nz = len(ztab) + len(products)
    G: list[str] = []  # module-level tables
    g_ = G.append
    zdesc = ["1"] + [f"sin(a{i})" for i in range(5)] + [f"cos(a{i})" for i in range(5)]
    zdesc += [c for *_, c in products]
    g_(f"# {name}: rows of the table Z (a = _A @ q, the absolute angles):")
    for i in range(0, nz, 6):
        g_("#   " + ", ".join(f"{k}: {zdesc[k]}" for k in range(i, min(nz, i + 6))))
    if products:
        g_(f"_{pre}_P1 = ({_ints(p[1][0] for p in products)}, {_ints(p[1][1] for p in products)})")
        g_(f"_{pre}_P2 = ({_ints(p[2][0] for p in products)}, {_ints(p[2][1] for p in products)})")
        g_(f"_{pre}_SIG = np.array({[[float(p[3])] for p in products]})")
    g_(f"_{pre}_Z = {_ints(b[0] for b in basis)}  # Z row of each basis function")
    if with_rates:
        g_(f"_{pre}_R = {_ints(b[1] for b in basis)}  # R row of each basis function")
    if matrix:
        upper = [idx for idx, _ in parts]
        sym = [upper.index((min(i, j), max(i, j))) for i in range(5) for j in range(5)]
        g_(f"_{pre}_SYM = {_ints(sym)}  # (i, j) -> index of the upper-triangle entry")

    L: list[str] = []
    w = L.append
    w(f"def {name}({', '.join(args)}):")
    w(f'    """{doc}"""')
    w(f"    ({', '.join(PARAM_NAMES)},) = p")
    for s_, e in repl:
        w(f"    {s_} = {_pr(e)}")
    for c, e in zip(coefs, reduced, strict=True):
        w(f"    {kname[c]} = {_pr(e)}")
    what = "upper-triangle entries (row-major)" if matrix else "entries of h"
    w(f"    # coefficients: {what} x basis functions")
    w("    K = np.array([")
    for row in K:
        w(f"        [{', '.join(row)}],")
    w("    ])")
    w("    q = np.asarray(q, dtype=float)")
    w("    lead = q.shape[:-1]")
    w("    q = q.reshape(-1, 5)")
    if with_rates:
        w("    qd = np.asarray(qd, dtype=float).reshape(-1, 5)")
    w(f"    out = np.empty((q.shape[0], {25 if matrix else 5}))")
    w("    for i in range(0, q.shape[0], CHUNK):")
    w("        qc = q[i:i + CHUNK]")
    w(f"        Z = np.empty(({nz}, qc.shape[0]))")
    w("        Z[0] = 1.0")
    w("        a = _A @ qc.T")
    w("        np.sin(a, out=Z[1:6])")
    w("        np.cos(a, out=Z[6:11])")
    if products:
        w(f"        P1, P2 = _{pre}_P1, _{pre}_P2")
        w(f"        Z[11:] = Z[P1[0]] * Z[P1[1]] + _{pre}_SIG * (Z[P2[0]] * Z[P2[1]])")
    if with_rates:
        w("        R = np.empty((6, qc.shape[0]))")
        w("        R[0] = 1.0")
        w("        np.square(_A @ qd[i:i + CHUNK].T, out=R[1:])  # squared absolute rates")
        w(f"        B = Z[_{pre}_Z] * R[_{pre}_R]")
    else:
        w(f"        B = Z[_{pre}_Z]")
    if matrix:
        w(f"        np.take(B.T @ K.T, _{pre}_SYM, axis=1, out=out[i:i + CHUNK])")
        w("    return out.reshape(lead + (5, 5))")
    else:
        w("        out[i:i + CHUNK] = B.T @ K.T")
        w("    return out.reshape(lead + (5,))")
    return G, L


def _ints(xs) -> str:
    return f"np.array([{', '.join(str(int(x)) for x in xs)}])"


HEADER = f'''"""Closed-form mode-L mass matrix and bias of the planar 5-link biped.

GENERATED FILE -- DO NOT EDIT.  Regenerate with ``{COMMAND}``
(the test suite checks that this file equals a fresh regeneration).

Derived with sympy by Lagrange's equations in the paper's coordinates
``q = (theta_body, theta_hip_l, theta_hip_r, theta_knee_l, theta_knee_r)``, the left ankle a
fixed pivot at the origin (see ``tools/generate_kernels.py`` for the derivation), so that
``M_L(q) q̈ + h_L(q, q̇) = B_L u_L``.  Plain numpy, vectorised over a batch of states.

Parameter vector ``p`` (a tuple or array of floats), in this order::

    {", ".join(PARAM_NAMES)}

masses [kg], lengths [m], centre-of-mass fractions from the proximal joint (torso: from the
hip, thigh: from the hip, shank: from the knee), rotational inertias about each centre of mass
[kg m^2], gravity [m/s^2] along -y.
"""

# fmt: off
import numpy as np

__all__ = ["CHUNK", "PARAM_NAMES", "mass_matrix_L", "bias_L"]

#: Order of the parameter vector ``p``.
PARAM_NAMES = ({", ".join(repr(n).replace(chr(39), chr(34)) for n in PARAM_NAMES)})
'''


def render() -> str:
    """The full text of the generated module (deterministic)."""
    d = derive()
    mass = _kernel(
        d,
        name="mass_matrix_L",
        args=["q", "p"],
        doc="M_L(q) [kg m^2]: q (k, 5) -> (k, 5, 5), symmetric (upper triangle computed once).",
        outputs=sorted(d["M"].items()),
        with_rates=False,
        matrix=True,
    )
    bias = _kernel(
        d,
        name="bias_L",
        args=["q", "qd", "p"],
        doc="h_L(q, q̇) = Coriolis/centrifugal + gravity [N m]: (k, 5), (k, 5) -> (k, 5).",
        outputs=list(enumerate(d["h"])),
        with_rates=True,
        matrix=False,
    )
    A = d["A"]
    a_rows = ", ".join(
        "[" + ", ".join(f"{float(A[i, j])}" for j in range(5)) + "]" for i in range(5)
    )
    tables = [
        "#: States per block: small enough for the cache and for a single-threaded BLAS call.",
        "CHUNK = 2048",
        "",
        "# absolute angles a = _A @ q: "
        + ", ".join(f"a{i} = {n}" for i, n in enumerate(_ABS_NAMES)),
        f"_A = np.array([{a_rows}])",
        "",
        *mass[0],
        "",
        *bias[0],
    ]
    return (
        HEADER
        + "\n"
        + "\n".join(tables)
        + "\n\n\n"
        + "\n".join(mass[1])
        + "\n\n\n"
        + "\n".join(bias[1])
        + "\n"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if the file is out of date")
    ap.add_argument("-o", "--output", type=Path, default=TARGET, help="output path")
    ns = ap.parse_args(argv)
    text = render()
    if ns.check:
        current = ns.output.read_text() if ns.output.exists() else ""
        if current != text:
            print(f"{ns.output} is out of date; run {COMMAND}", file=sys.stderr)
            return 1
        print(f"{ns.output} is up to date")
        return 0
    ns.output.write_text(text)
    print(f"wrote {ns.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
