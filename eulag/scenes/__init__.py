"""Stage 6, scenes and studies: many cells, one parameter moved.

- :mod:`~eulag.scenes.branches`: every extremal over H, the open-closed transition (H1, H*, H2),
  the phase diagram over the load, the layered maps;
- :mod:`~eulag.scenes.filling`: a layered cell filled or emptied slowly, its jumps and windows;
- :mod:`~eulag.scenes.couette`: the split-bottom Couette cell's transitions and diagrams;
- :mod:`~eulag.scenes.boundaries`: the boundaries between behaviours on a map, root-found;
- :mod:`~eulag.scenes.experiment`: the experimental fit R_c = R_s (1 - (H/R_s)**2.5) and the
  surface-bulk relation;
- :mod:`~eulag.scenes.parallel`: maps on a process pool or a Dask cluster.

Imports: the methods and below.
"""
