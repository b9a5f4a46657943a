"""Compiled kernels of the physics core, one source for the compiled and the plain-Python path (docs/physics.md).

Nothing is imported here: ``model.py`` reads the table layout from :mod:`.layout` without loading numba.

- :mod:`.layout`    column indices of the model tables and of the workspace (plain integers)
- :mod:`.linalg`    6x6 Gaussian elimination, symmetric eigenvalues (conditioning)
- :mod:`.geometry`  rotation, IK, Jacobian rows, slider rates, Rodrigues (thesis Ch. 2, App. B)
- :mod:`.bodies`    leg and rigid-body Newton-Euler terms (thesis Ch. 3)
- :mod:`.pose`      every algorithm for one pose: dynamics, FK, limits, energy, balance wrench
- :mod:`.entry`     the functions Python calls: loops over (n, 6) batches of :mod:`.pose`
"""
