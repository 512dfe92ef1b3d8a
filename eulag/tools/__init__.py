"""Stage 8, the tools: what users and developers run.

- :mod:`~eulag.tools.cli`: the ``eulag`` command;
- :mod:`~eulag.tools.figures`: every figure of the paper and of the scenes;
- :mod:`~eulag.tools.bench` and :mod:`~eulag.tools.scene_bench`: work-precision charts, stability
  maps and the scenes against their baselines;
- :mod:`~eulag.tools.baselines`: careful solve_bvp users, the peers the bench times;
- :mod:`~eulag.tools.reference`: an independent mpmath reference (its own series, shots and roots).

Imports: any stage below.
"""
