"""Strict, bounded, vectorized readers behind :func:`refimpl.io.read_mesh` (private)."""
