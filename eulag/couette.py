"""Public face of :mod:`eulag.scenes.couette` (the split-bottom Couette cell's transitions and diagrams).

``import eulag.couette`` gives that module itself, so ``eulag.couette.X is eulag.scenes.couette.X``.
"""
import sys

from eulag.scenes import couette as _module

sys.modules[__name__] = _module
