"""Stage 7, measurements: a user's band positions against the model.

- :mod:`~eulag.data.measurements`: the table (H, h, r, sigma), read from CSV, columns or rows and
  checked, each error naming its row and column;
- :mod:`~eulag.data.predict`: the model's radius where each row was measured, on the band of a
  chosen branch (global, a kind, or the band followed as the cell is filled or emptied);
- :mod:`~eulag.data.compare`: residuals, chi2 and its p-value (:func:`eulag.compare`);
- :mod:`~eulag.data.surface_bulk`: the bulk inferred from measured surface points by the
  surface-bulk relation, model-free (:func:`eulag.bulk_from_surface`);
- :mod:`~eulag.data.fit`: unknown parameters fitted with errors, correlations, profiles and
  identifiability (:func:`eulag.fit`).

Imports: the scenes and below.
"""
