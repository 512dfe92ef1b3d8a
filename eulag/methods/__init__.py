"""Stage 5, the methods and the driver.

Every method implements one small protocol (:class:`eulag.methods.solvers.Method`: ``minimum`` and
``extremals`` on a unit cell, answering with a :class:`~eulag.model.MethodResult`):

- :mod:`~eulag.methods.family`: the plain cell's cached scale-free family (its fast path);
- :mod:`~eulag.methods.reverse`: shooting from the free end, every scene (the default elsewhere),
  with :mod:`~eulag.methods.open_fold`, the loaded open branch's fold tabulated;
- :mod:`~eulag.methods.forward`: shooting from (R_s, 0) with scipy's integrators;
- :mod:`~eulag.methods.collocation`: scipy's solve_bvp;
- :mod:`~eulag.methods.direct`: direct minimisation of the discretised D;
- :mod:`~eulag.methods.solvers`: the driver, :func:`eulag.solve` and :func:`eulag.extremals`.

Imports: the search and below.
"""
