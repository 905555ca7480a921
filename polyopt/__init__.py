"""polyopt: sampled-data control and polynomial optimisation.

Layers (``../shared/DESIGN.md``), each importing only from the ones above it::

    models  ->  polyopt.symbolic -> polyopt.codegen -> polyopt.sos -> polyopt.mpc
            ->  polyopt.control -> polyopt.sim -> experiments -> paper_repro

The command-line shell :mod:`polyopt.cli` sits outside the layers, at the bottom.
"""

__version__ = "0.1.0"
