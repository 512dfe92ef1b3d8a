"""Stage 3, the shots: pieces of a band integrated from a free end, and root finding beside them.

A band is a chain of pieces: bulk pieces inside one layer, stretches along an interface or the
inner cylinder, and the junctions between them.  Here each piece is shot:

- :mod:`~eulag.shots.free_ends`: the series at a free end and the shot from it to the floor;
- :mod:`~eulag.shots.refraction`: crossing an interface (Snell's law, the critical angle);
- :mod:`~eulag.shots.scale_free`: the plain cell's one scale-free trajectory per kind;
- :mod:`~eulag.shots.loaded_branches`: a loaded cell's branch walked to its fold;
- :mod:`~eulag.shots.graph_shots`: graph shots for Newton's method near a guess;
- :mod:`~eulag.shots.batch` and :mod:`~eulag.shots.quickshot`: many shots at once (numpy) and the
  one-shot fast path; :mod:`~eulag.shots.compiled`: the same algorithms compiled by numba, imported
  only when a compiled kernel is first needed;
- :mod:`~eulag.shots.root_finding`: brentq and the bracketing scan of a free-end family;
- :mod:`~eulag.shots.common`: the kinds of band, a band's curve, the result helpers.

Imports: :mod:`eulag.model` and :mod:`eulag.equations` only.
"""
