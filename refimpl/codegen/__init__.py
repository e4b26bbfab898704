"""Build-time code generation for refimpl (needs sympy).

Nothing in the runtime package imports this subpackage: chapters import
:mod:`refimpl.codegen.emit` to turn their sympy derivations into the numpy
modules under ``refimpl/_generated/``, and ``tools/regen.py`` re-runs the
chapters to keep those modules in sync.
"""
