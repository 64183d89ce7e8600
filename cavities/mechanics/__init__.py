"""The 2D solid, without FiPy: the staggered layout of a rectangular grid and its operators
(:mod:`.grid`), the local energy of a deforming cell with its exact derivatives (:mod:`.cell`).
The models in :mod:`cavities.models` assemble these blocks beside FiPy's equations into one
Newton system per sweep (docs/model-2d.md, "The solid in 2D")."""
