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
the angle-addition formulas (10 transcendental calls per state).  Parameter coefficients,
atoms and rates each go through ``sympy.cse``.  Everything is sorted, so the output text is
deterministic.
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


def _rows(A, names) -> list[str]:
    """Code for ``A @ names`` row by row (A an integer matrix)."""
    out = []
    for i in range(A.rows):
        terms = []
        for j in range(A.cols):
            a = int(A[i, j])
            if a == 0:
                continue
            mag = "" if abs(a) == 1 else f"{abs(a)} * "
            terms.append((a < 0, mag + names[j]))
        text = ""
        for neg, t in terms:
            if not text:
                text = ("-" if neg else "") + t
            else:
                text += (" - " if neg else " + ") + t
        out.append(text)
    return out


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

    # 3. atoms in terms of the base angles (angle-addition formulas); aliases for ±s_i, ±c_i
    used = sorted(
        {s for _, g in parts for v in g for s in v.free_symbols if s in atom_syms},
        key=atom_syms.index,
    )
    alias = {}
    atom_defs = []
    for s in used:
        j = atom_syms.index(s) % len(keys)
        f = sp.cos if s in Csym else sp.sin
        y = sp.expand(sp.expand_trig(f(sp.expand(keys[j].xreplace(q_of_phi))))).xreplace(base)
        if y.is_Symbol or (-y).is_Symbol:
            alias[s] = y
        else:
            atom_defs.append((s, y))
    need_base = sorted(
        {b for _, y in atom_defs for b in y.free_symbols}
        | {b for y in alias.values() for b in y.free_symbols},
        key=lambda b: (str(b)[0] == "c", int(str(b)[1:])),
    )
    need_base = [b for b in list(sb) + list(cb) if b in need_base]

    # 4. monomials of the rates and shared products (atom x rate monomial)
    def split(v):
        return v.as_independent(*r, as_Add=False) if with_rates else (v, sp.Integer(1))

    monos = sorted(
        {split(v)[1] for _, g in parts for v in g} - {sp.Integer(1)}, key=sp.default_sort_key
    )
    mono_name = {}
    for m in monos:
        factors = []
        for b, e in sorted(m.as_powers_dict().items(), key=lambda t: str(t[0])):
            factors += [str(b)] * int(e)
        mono_name[m] = "rr_" + "_".join(f[1:] for f in factors)
    count: dict = {}
    for _, g in parts:
        for v in g:
            count[v] = count.get(v, 0) + 1
    shared = sorted(
        (v for v, n in count.items() if n > 1 and split(v)[1] != 1 and split(v)[0] != 1),
        key=sp.default_sort_key,
    )
    shared_name = {v: f"b{i}" for i, v in enumerate(shared)}

    def atom_code(a) -> tuple[bool, str]:
        """(negated, code) of an atom symbol."""
        y = alias.get(a, a)
        if (-y).is_Symbol:
            return True, str(-y)
        return False, str(y)

    def var_code(v) -> tuple[bool, str | None]:
        if v == 1:
            return False, None
        if v in shared_name:
            return False, shared_name[v]
        atom, mono = split(v)
        neg, code = atom_code(atom) if atom != 1 else (False, None)
        if mono != 1:
            code = mono_name[mono] if code is None else f"{code} * {mono_name[mono]}"
        return neg, code

    # 5. parameter coefficients, sign-normalised, through one cse
    coefs: list = []
    for _, g in parts:
        for c in g.values():
            c = -c if c.could_extract_minus_sign() else c
            if c != 1 and c not in coefs:
                coefs.append(c)
    repl, reduced = sp.cse(coefs, symbols=sp.numbered_symbols("x"), order="canonical")
    kname = {c: f"k{i}" for i, c in enumerate(coefs)}

    # 6. text
    L: list[str] = []
    w = L.append
    w(f"def {name}({', '.join(args)}):")
    w(f'    """{doc}"""')
    w(f"    ({', '.join(PARAM_NAMES)},) = p")
    for s, e in repl:
        w(f"    {s} = {_pr(e)}")
    for c, e in zip(coefs, reduced, strict=True):
        w(f"    {kname[c]} = {_pr(e)}")
    w("    q = np.asarray(q, dtype=float)")
    w("    lead = q.shape[:-1]")
    w("    q0, q1, q2, q3, q4 = np.ascontiguousarray(q.reshape(-1, 5).T)")
    w("    n = q0.shape[0]")
    w("    # absolute angles " + ", ".join(f"a{i} = {nm}" for i, nm in enumerate(_ABS_NAMES)))
    for i, text in enumerate(_rows(A, [f"q{j}" for j in range(5)])):
        if any(b in need_base for b in (sb[i], cb[i])):
            w(f"    a{i} = {text}")
    for b in need_base:
        fn = "sin" if str(b)[0] == "s" else "cos"
        w(f"    {b} = np.{fn}(a{str(b)[1:]})")
    for s, y in atom_defs:
        fn = "cos" if s in Csym else "sin"
        w(f"    {s} = {_pr(y)}  # {fn}({_pr(keys[atom_syms.index(s) % len(keys)])})")
    if with_rates:
        w("    qd = np.asarray(qd, dtype=float)")
        w("    v0, v1, v2, v3, v4 = np.ascontiguousarray(qd.reshape(-1, 5).T)")
        w("    # absolute rates r = d/dt (a0, ..., a4)")
        need_r = sorted({b for m in monos for b in m.free_symbols}, key=str)
        for i, text in enumerate(_rows(A, [f"v{j}" for j in range(5)])):
            if r[i] in need_r:
                w(f"    r{i} = {text}")
        for m in monos:
            w(f"    {mono_name[m]} = {_pr(m).replace('**2', ' ** 2')}")
    for v in shared:
        atom, mono = split(v)
        neg, code = atom_code(atom)
        w(f"    {shared_name[v]} = {'-' if neg else ''}{code} * {mono_name[mono]}")

    def row(g) -> str:
        terms = []
        for v in sorted(g, key=lambda v: (v != 1, sp.default_sort_key(v))):
            c = g[v]
            neg = c.could_extract_minus_sign()
            cc = -c if neg else c
            vneg, vcode = var_code(v)
            neg ^= vneg
            kc = None if cc == 1 else kname[cc]
            if kc is None and vcode is None:
                t = "1.0"
            elif kc is None:
                t = vcode
            elif vcode is None:
                t = kc
            else:
                t = f"{kc} * {vcode}"
            terms.append((neg, t))
        text = ""
        for neg, t in terms:
            if not text:
                text = ("-" if neg else "") + t
            else:
                text += (" - " if neg else " + ") + t
        return text or "0.0"

    if matrix:
        w("    out = np.empty((n, 5, 5))")
        for (i, j), g in parts:
            w(f"    out[:, {i}, {j}] = {row(g)}")
            if i != j:
                w(f"    out[:, {j}, {i}] = out[:, {i}, {j}]")
        w("    return out.reshape(lead + (5, 5))")
    else:
        w("    out = np.empty((n, 5))")
        for i, g in parts:
            w(f"    out[:, {i}] = {row(g)}")
        w("    return out.reshape(lead + (5,))")
    return L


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

__all__ = ["PARAM_NAMES", "mass_matrix_L", "bias_L"]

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
    return HEADER + "\n\n" + "\n".join(mass) + "\n\n\n" + "\n".join(bias) + "\n"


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
