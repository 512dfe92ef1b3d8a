"""Public face of :mod:`eulag.scenes.branches` (every extremal of many cells, the transition, the phase diagram).

``import eulag.branches`` gives that module itself, so ``eulag.branches.X is eulag.scenes.branches.X``.
"""
import sys

from eulag.scenes import branches as _module

sys.modules[__name__] = _module
