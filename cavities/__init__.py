"""cavities: phase-field models of non-wetting cavities in soft porous media, on FiPy.

The computational companion to O. W. Paulin's D.Phil. thesis (University of Oxford, 2023), whose
equation numbers the code cites; see README.md and CITATION.cff.
"""
__version__ = "0.1.0"
