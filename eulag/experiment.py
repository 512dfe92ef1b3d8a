"""Public face of :mod:`eulag.scenes.experiment` (the experimental fit function and the surface-bulk relation).

``import eulag.experiment`` gives that module itself, so ``eulag.experiment.X is eulag.scenes.experiment.X``.
"""
import sys

from eulag.scenes import experiment as _module

sys.modules[__name__] = _module
