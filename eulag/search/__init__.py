"""Stage 4, the search: candidate bands assembled from pieces.

- :mod:`~eulag.search.candidates`: every candidate of a layered or Couette cell (refracted bands
  from scans of each free-end family, lids and stretches along interfaces, wall bands);
- :mod:`~eulag.search.polish`: brackets polished into roots, and the close pairs near a fold
  that no sign change shows;
- :mod:`~eulag.search.deflection`: bands that run along an interface (stretches), their junctions
  and their second variation on the critical cone;
- :mod:`~eulag.search.slope_bound` and :mod:`~eulag.search.scan_round`: the scan's certificate on
  every interval of a family, and a family's bookkeeping after each round, compiled.

Imports: the shots and below.
"""
