"""Code generation for the assumed-modes model: sympy expressions -> a numba-compatible Python module.

:func:`generate_source` prints the kinematics of :func:`flexlib.amm.derivation.derive` (generalised points, their
Jacobians and velocity products, Gram matrix of mass moments) with common subexpressions shared, the assembly
``mcg_w`` of M (C.59), c (C.62), g (C.63) as straight-line code (or a call of the loop form for large models),
then appends the hand-written kernels of :mod:`flexlib.amm.kernels` (RHS (C.61), Runge-Kutta loops, prescribed
motion, sampled-data steps). :func:`load_generated` caches the result under ``build/cache/amm`` with a key that
hashes the derivation, this generator and the kernels, so any change to them regenerates the file.
"""
from __future__ import annotations

import functools
import hashlib
import os
import importlib.util
import re
import sys
import time
from pathlib import Path

from .derivation import StructuredArm, _check_sizes, derive, sp

__all__ = ["generate_source", "load_generated", "compile_module", "derivation_hash", "cache_path", "UNROLL_MAX_N"]

#: Files whose source determines the generated code (their bytes enter the cache key).
_SOURCES = ("derivation.py", "codegen.py", "kernels.py")


_LOOP_MCG = [
    "def mcg_w(q, qd, p, M, c, g, ws):",
    '    """M (C.59), c (C.62), g (C.63) in place (loop form over the sparsity pattern, see kernels.mcg_loop)."""',
    "    mcg_loop(q, qd, p, M, c, g, ws)",
]


def _kernels_source() -> str:
    """Source of :mod:`flexlib.amm.kernels`, appended to the generated module (see that module's docstring)."""
    return Path(__file__).with_name("kernels.py").read_text()


def _print(expr) -> str:
    from sympy.printing.pycode import PythonCodePrinter

    class _P(PythonCodePrinter):
        def _print_Pow(self, e, rational=False):
            b, x = e.as_base_exp()
            if x.is_Integer and 1 < int(x) <= 4:
                s = self._print(b)
                if not (b.is_Symbol or b.is_Number):
                    s = f"({s})"
                return "*".join([s] * int(x))
            return super()._print_Pow(e, rational=rational)

    pr = _P({"fully_qualified_modules": False, "standard": "python3"})
    return pr.doprint(expr).replace("math.", "")


def _cse_lines(exprs, assigns, prefix="x"):
    repl, red = sp.cse(exprs, symbols=sp.numbered_symbols(prefix), optimizations=None, order="none")
    lines = [f"    {s} = {_print(e)}" for s, e in repl]
    lines += [f"    {a} = {_print(e)}" for a, e in zip(assigns, red)]
    return lines



#: Largest N for which the M/c/g assembly is emitted as straight-line code (fast, but LLVM compile time grows
#: steeply with size); larger models use the loop form over the sparsity pattern.
UNROLL_MAX_N = 12


_GRAM_ITEM = re.compile(r"\b(G|mu|Jr|Ar)\[(\d+)(?:, (\d+))?\]")


def _scalar_loads(lines: list[str], head: list[str]) -> list[str]:
    """Each Gram-array element (``G[a, b]``, ``mu[a]``, ``Jr[r]``, ``Ar[r, k]``) read once into a local scalar,
    placed just before its first use; the arithmetic is unchanged (the same products and sums in the same order,
    so the same bits).

    Why: numba lowers every ``G[a, b]`` to its own index computation and load, ~1200 of them in the N = 12
    assembly, and LLVM's function passes took ~50 s to merge them (the whole first compile of the 3-links x
    3-modes model ~60 s); with one load per distinct element it compiles in ~11 s and runs as fast.
    """
    taken = set(re.findall(r"\b[A-Za-z_]\w*\b", "\n".join(head + lines)))
    seen: set = set()
    out = []
    for line in lines:
        loads = []

        def local(m):
            name = "_".join(x for x in (m.group(1), m.group(2), m.group(3)) if x)
            if name not in seen:
                if name in taken:             # a parameter or local of that name would be shadowed
                    raise RuntimeError(f"generated name {name!r} is already used in mcg_w")
                seen.add(name)
                loads.append(f"    {name} = {m.group(0)}")
            return name

        body = _GRAM_ITEM.sub(local, line)
        out += loads + [body]
    return out


def _unrolled_mcg(sym, uq, uqd, up) -> list[str]:
    """Straight-line ``mcg_w``: Jacobian entries as local scalars, then H = G J and M = Jᵀ H per Gram group."""
    N = sym.N
    NV = len(sym.V)
    exprs, names = [], []
    nz = {}
    for a in range(NV):
        for d in range(2):
            for k in range(N):
                if sym.J[a][d][k] != 0:
                    exprs.append(sym.J[a][d][k])
                    names.append(f"J{a}_{d}_{k}")
                    nz[(a, d, k)] = f"J{a}_{d}_{k}"
            exprs.append(sym.Jd[a][d])
            names.append(f"Jd{a}_{d}")
    lines = [
        "def mcg_w(q, qd, p, M, c, g, ws):",
        '    """M (C.59), c (C.62), g (C.63) in place; straight-line code using the Gram part of ws."""',
        "    G = ws[3]",
        "    mu = ws[4]",
        "    Jr = ws[5]",
        "    Ar = ws[6]",
        *uq, *uqd, *up, *_cse_lines(exprs, names, prefix="y"),
        "    gx = p[N_PARAMS - 2]",
        "    gy = p[N_PARAMS - 1]",
    ]
    n_head = len(lines)
    Macc: dict = {}
    cacc: dict = {k: [] for k in range(N)}
    gacc: dict = {k: [] for k in range(N)}
    for gi, (s0, s1) in enumerate(sym.groups):
        cols = sorted({k for a in range(s0, s1) for d in range(2) for k in range(N) if (a, d, k) in nz})
        for a in range(s0, s1):
            for d in range(2):
                terms = [f"G[{a}, {b}] * Jd{b}_{d}" for b in range(s0, s1) if sym.G[a, b] != 0]
                lines.append(f"    hd{a}_{d} = " + (" + ".join(terms) if terms else "0.0"))
                for l in cols:
                    terms = [f"G[{a}, {b}] * {nz[(b, d, l)]}" for b in range(s0, s1)
                             if sym.G[a, b] != 0 and (b, d, l) in nz]
                    if terms:
                        lines.append(f"    h{a}_{d}_{l} = " + " + ".join(terms))
                        for k in cols:
                            if k <= l and (a, d, k) in nz:
                                Macc.setdefault((k, l), []).append(f"{nz[(a, d, k)]} * h{a}_{d}_{l}")
            for k in cols:
                for d in range(2):
                    if (a, d, k) in nz:
                        cacc[k].append(f"{nz[(a, d, k)]} * hd{a}_{d}")
                        gacc[k].append(f"mu[{a}] * {nz[(a, d, k)]} * {'gx' if d == 0 else 'gy'}")
    for r, (_, arow) in enumerate(sym.rot):
        idx = [k for k in range(N) if arow[k] != 0]
        for k in idx:
            for l in idx:
                if k <= l:
                    Macc.setdefault((k, l), []).append(f"Jr[{r}] * Ar[{r}, {k}] * Ar[{r}, {l}]")
    for k in range(N):
        for l in range(k, N):
            e = " + ".join(Macc.get((k, l), [])) or "0.0"
            lines.append(f"    M[{k}, {l}] = {e}")
            if l > k:
                lines.append(f"    M[{l}, {k}] = M[{k}, {l}]")
        lines.append(f"    c[{k}] = " + (" + ".join(cacc[k]) or "0.0"))
        lines.append(f"    g[{k}] = -(" + (" + ".join(gacc[k]) or "0.0") + ")")
    return lines[:n_head] + _scalar_loads(lines[n_head:], lines[:n_head])


def generate_source(sym: "StructuredArm") -> str:
    """Python source (numba-compatible) of the numeric model, Eqs. (C.59)-(C.63), for ``sym``.

    Generated: the sizes, ``kin``, ``pos``, ``gram`` and ``mcg_w``; appended verbatim: :mod:`flexlib.amm.kernels`
    (``mcg``, ``ug``, ``tips``, ``rhs`` (C.61), Runge-Kutta loops, prescribed motion (E.8), sampled-data steps).

    The position/Jacobian expressions share common subexpressions (``sympy.cse``); parameters are unpacked from
    the flat vector ``p`` in the order of :func:`param_layout`, so no number of the arm is baked in.

    Parameters
    ----------
    sym : StructuredArm
        Output of :func:`derive`.

    Returns
    -------
    str
        Module source.
    """
    N = sym.N
    NV = len(sym.V)
    uq = [f"    {s.name} = q[{k}]" for k, s in enumerate(sym.q)]
    uqd = [f"    {s.name} = qd[{k}]" for k, s in enumerate(sym.qd)]
    up = [f"    {s.name} = p[{k}]" for k, s in enumerate(sym.params)]
    exprs, assigns = [], []
    cols = []
    for a in range(NV):
        for d in range(2):
            exprs.append(sym.V[a][d])
            assigns.append(f"V[{a}, {d}]")
        ca = sorted({k for k in range(N) for d in range(2) if sym.J[a][d][k] != 0})
        cols.append(ca)
        for d in range(2):
            for k in ca:
                if sym.J[a][d][k] != 0:
                    exprs.append(sym.J[a][d][k])
                    assigns.append(f"J[{a}, {d}, {k}]")
        for d in range(2):
            exprs.append(sym.Jd[a][d])
            assigns.append(f"Jd[{a}, {d}]")
    kin_lines = _cse_lines(exprs, assigns)
    pos_lines = _cse_lines([sym.V[a][d] for a in range(NV) for d in range(2)],
                           [f"V[{a}, {d}]" for a in range(NV) for d in range(2)])
    gram_e, gram_a = [], []
    for a in range(NV):
        for b in range(NV):
            if sym.G[a, b] != 0:
                gram_e.append(sym.G[a, b])
                gram_a.append(f"G[{a}, {b}]")
        gram_e.append(sym.mu[a])
        gram_a.append(f"mu[{a}]")
    for r, (Jr, arow) in enumerate(sym.rot):
        gram_e.append(Jr)
        gram_a.append(f"Jr[{r}]")
        for k, ak in enumerate(arow):
            if ak != 0:
                gram_e.append(ak)
                gram_a.append(f"Ar[{r}, {k}]")
    gram_lines = _cse_lines(gram_e, gram_a)
    maxc = max(len(c) for c in cols)
    cols_arr = [c + [0] * (maxc - len(c)) for c in cols]
    gcols = [sorted(set().union(*[cols[a] for a in range(s0, s1)])) for s0, s1 in sym.groups]
    maxg = max(len(c) for c in gcols)
    gcols_arr = [c + [0] * (maxg - len(c)) for c in gcols]
    src = [
        "# Generated by flexlib.amm.codegen -- do not edit; regenerated when the derivation changes.",
        f"# n_links={sym.n_links} n_modes={sym.n_modes} N={N}",
        "import numpy as np",
        "from math import sin, cos, sqrt",
        "",
        f"N = {N}",
        f"NV = {NV}",
        f"NR = {len(sym.rot)}",
        f"NG = {len(sym.groups)}",
        f"N_PARAMS = {len(sym.params)}",
        f"N_LINKS = {sym.n_links}",
        f"N_MODES = {sym.n_modes}",
        f"COLS = np.array({cols_arr!r}, dtype=np.int64)",
        f"NC = np.array({[len(c) for c in cols]!r}, dtype=np.int64)",
        f"GROUPS = np.array({[list(g) for g in sym.groups]!r}, dtype=np.int64)",
        f"GCOLS = np.array({gcols_arr!r}, dtype=np.int64)",
        f"GNC = np.array({[len(c) for c in gcols]!r}, dtype=np.int64)",
        f"TIPS = np.array({sym.tip_index!r}, dtype=np.int64)",
        "",
        "",
        "def kin(q, qd, p, V, J, Jd):",
        '    """Generalised points V_a(q), Jacobians J_a = ∂V_a/∂q and J̇_a q̇ (kinematics C.1-C.19); J pre-zeroed."""',
        *uq, *uqd, *up, *kin_lines,
        "",
        "",
        "def pos(q, p, V):",
        '    """Generalised points V_a(q) only."""',
        *uq, *up, *pos_lines,
        "",
        "",
        "def gram(p, G, mu, Jr, Ar):",
        '    """Gram matrix of mass moments G, first moments mu, rotational inertias Jr and angle rows Ar."""',
        *up, *gram_lines,
        "",
        *(_unrolled_mcg(sym, uq, uqd, up) if N <= UNROLL_MAX_N else _LOOP_MCG),
        "",
        "",
        "# " + "-" * 100 + " kernels (flexlib/amm/kernels.py, verbatim)",
        _kernels_source(),
    ]
    return "\n".join(src) + "\n"


@functools.lru_cache(maxsize=None)
def derivation_hash(n_links: int, n_modes: int) -> str:
    """Cache key of the generated code: hash of the derivation, generator and kernel sources, sympy's version and
    (n, n_f). Beyond the thesis (software infrastructure). Computed once per process and size (the sources a
    running process has imported do not change under it; reading them took 2 ms per model built).

    Parameters
    ----------
    n_links, n_modes : int
        Model size (n, n_f).

    Returns
    -------
    str
        16 hexadecimal digits.
    """
    h = hashlib.sha256()
    for name in _SOURCES:
        h.update(Path(__file__).with_name(name).read_bytes())
    from importlib.metadata import version

    h.update(version("sympy").encode())
    h.update(f"{n_links},{n_modes}".encode())
    return h.hexdigest()[:16]


def cache_path(n_links: int, n_modes: int) -> Path:
    """Cache file of the generated module for (n, n_f) under ``build/cache/amm/``. Beyond the thesis.

    Parameters
    ----------
    n_links, n_modes : int
        Model size (n, n_f).

    Returns
    -------
    pathlib.Path
    """
    from flexlib import config

    return config.cache_dir("amm") / f"amm_n{n_links}_f{n_modes}_{derivation_hash(n_links, n_modes)}.py"


def load_generated(n_links: int, n_modes: int, regenerate: bool = False):
    """Load the generated numeric module for (n, n_f), deriving and writing it first when absent or stale.

    The model of Eqs. (C.59)-(C.63) as code; the file is regenerated whenever :func:`derivation_hash` changes.

    Parameters
    ----------
    n_links, n_modes : int
        Model size.
    regenerate : bool
        Force a new derivation even if the cache is valid.

    Returns
    -------
    module
        Plain-Python module with the generated ``kin``, ``pos``, ``gram``, ``mcg_w`` and every function of
        :mod:`flexlib.amm.kernels` (``mcg``, ``ug``, ``tips``, ``rhs``, ``rk_run``, ...), the sizes ``N``,
        ``N_PARAMS``, ``N_LINKS``, ``N_MODES``, and attributes ``path`` and ``derive_seconds`` (0 when loaded from
        cache). :func:`compile_module` gives the numba-compiled twin.
    """
    _check_sizes(n_links, n_modes)
    path = cache_path(n_links, n_modes)
    derive_seconds = 0.0
    if regenerate or not path.exists():
        t0 = time.perf_counter()
        sym = derive(n_links, n_modes)
        src = generate_source(sym)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")     # several processes may generate at once
        tmp.write_text(src)
        tmp.replace(path)
        derive_seconds = time.perf_counter() - t0
    name = f"_flexlib_amm_{path.stem}"
    if name in sys.modules and not regenerate:
        mod = sys.modules[name]
    else:
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    mod.derive_seconds = derive_seconds
    mod.path = path
    return mod


_COMPILED: dict = {}

#: numba flags of the compiled kernels: IEEE arithmetic but for the sign of zero. No no-NaN/no-inf assumptions
#: (LLVM would delete the kernels' divergence checks), and no reassociation, FMA contraction, reciprocal or
#: approximate-function rewrites: with those the rounding depends on how LLVM inlined and combined the callees,
#: which differs between a fresh compile and a disk-cache load, so the same benchmark case gave different last
#: bits in a Dask worker and in the process that had compiled (issue 16). With these flags the arithmetic is the
#: source's whatever the compile context, so equal inputs give equal bits on one machine.
FASTMATH = {"nsz"}


def compile_module(mod):
    """The numba-compiled twin of a generated module (``cache=True``: later processes load it from disk).

    Every function defined in the generated file (generated ones and the appended kernels) is compiled; calls
    between them resolve to the compiled versions. Beyond the thesis (software infrastructure).

    Parameters
    ----------
    mod : module
        Output of :func:`load_generated`.

    Returns
    -------
    module
        A separate module object (the plain-Python functions of ``mod`` stay usable) with the same names.
    """
    key = str(mod.path)
    if key in _COMPILED:
        return _COMPILED[key]
    import types

    import numba

    name = f"{mod.__name__}_jit"
    spec = importlib.util.spec_from_file_location(name, mod.path)
    jm = importlib.util.module_from_spec(spec)
    sys.modules[name] = jm
    spec.loader.exec_module(jm)
    for fn_name, fn in list(vars(jm).items()):
        if isinstance(fn, types.FunctionType) and fn.__module__ == name:
            setattr(jm, fn_name, numba.njit(cache=True, fastmath=set(FASTMATH))(fn))
    jm.path = mod.path
    _COMPILED[key] = jm
    return jm
