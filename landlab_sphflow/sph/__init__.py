"""The SPH engine: kernels, neighbour search, rates and the time integrator.

Nothing in this sub-package knows about Landlab: it works on plain numpy arrays.
"""
