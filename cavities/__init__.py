"""cavities: phase-field models of non-wetting cavities in soft porous media, on FiPy.

The computational companion to the thesis in ``shared/thesis``; see README.md.
"""
__version__ = "0.1.0"
