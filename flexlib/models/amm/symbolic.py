"""Symbolic assumed-modes model of a planar n-link flexible arm, Eqs. (C.41)-(C.64): one import for both halves.

The work is split in three modules; this one re-exports their public names (``from flexlib.amm import symbolic``
keeps working):

- :mod:`flexlib.amm.derivation` — the sympy derivation (:func:`derive`, :func:`derive_literal`,
  :func:`christoffel_c`, :func:`param_layout`);
- :mod:`flexlib.amm.codegen` — printing it as a Python module, the on-disk cache and numba compilation
  (:func:`generate_source`, :func:`load_generated`, :func:`compile_module`, :func:`derivation_hash`);
- :mod:`flexlib.amm.kernels` — hand-written numeric kernels appended to the generated code (RHS, integrators).
"""
from __future__ import annotations

from .codegen import (UNROLL_MAX_N, cache_path, compile_module, derivation_hash, generate_source,  # noqa: F401
                      load_generated)
from .derivation import (StructuredArm, SymbolicArm, _check_sizes, christoffel_c, derive,  # noqa: F401
                         derive_literal, param_layout)

__all__ = ["SymbolicArm", "StructuredArm", "derive", "derive_literal", "param_layout", "christoffel_c",
           "generate_source", "load_generated", "compile_module", "derivation_hash", "cache_path", "UNROLL_MAX_N"]
