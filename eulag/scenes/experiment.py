"""The experiment the paper compares with: Fenistein, van de Meent & van Hecke's fit.

Surface position R_c = R_s (1 - (H/R_s)**alpha), alpha ~ 2.5 (paper, eq. 1),
and the bulk profile it implies through the surface-bulk relation
R_c(R_s, H) = R_c(r, H - h) (eq. 2): the part of the cell above height h is a
cell of its own with slip radius r(h), so

    h = H - r (1 - R_c/r)**(1/alpha)            (paper, eq. 4)

for R_c <= r <= R_s.  For the model the same relation holds exactly: by the
principle of optimality the part of a minimising band above h minimises D in
the upper cell (the weight H - h is that cell's own pressure), and its free
end condition is the same.
"""
from __future__ import annotations

import numpy as np

from eulag.methods import solvers
from eulag.model import check_positive

ALPHA = 2.5
#: The cell of the paper's Fig. 2 (millimetres).
FIG2_RS, FIG2_HEIGHTS = 95.0, (25.0, 37.0, 49.0)


def fit_top_radius(H, Rs=1.0, alpha=ALPHA):
    """R_c of the experimental fit, eq. (1)."""
    return Rs * (1.0 - (np.asarray(H, dtype=float) / Rs) ** alpha)


def fit_bulk_profile(H, Rs=1.0, alpha=ALPHA, num=200):
    """(r, h) of the bulk profile implied by the fit, eq. (4), from (R_s, 0) up to (R_c, H)."""
    H, Rs = check_positive("H", H), check_positive("Rs", Rs)
    R_c = float(fit_top_radius(H, Rs, alpha))
    r = np.linspace(Rs, R_c, num)
    h = H - r * np.clip(1.0 - R_c / r, 0.0, None) ** (1.0 / alpha)
    return r, h


def comparison_table(ratios=np.round(np.arange(0.1, 0.71, 0.05), 2)):
    """Rows (H/R_s, model R_c/R_s, fit R_c/R_s, difference / (R_s - R_c of the fit)).

    The model's value is its stable open band (the minimum of least
    dissipation below H*; above H* it is the open minimum still, flagged).
    """
    rows = []
    for k in ratios:
        band = [b for b in solvers.extremals(k, method="family") if b.kind == "open" and b.stable][0]
        fit = float(fit_top_radius(k))
        global_min = solvers.solve(k, method="family").kind == "open"
        rows.append((float(k), band.R_c, fit, (band.R_c - fit) / (1.0 - fit), global_min))
    return rows


def surface_bulk_residual(H, fractions=(0.2, 0.4, 0.6, 0.8), Rs=1.0, method="bvp"):
    """max ``|R_c(R_s, H) - R_c(r(h), H - h)|`` over heights h = fraction * H (model bands).

    The upper cells are solved by a second method (collocation by default),
    so the check does not reuse the scale-free shot that made the band.
    """
    import warnings

    from eulag.model import IncompleteSearchWarning
    band = solvers.solve(H, Rs)
    worst = 0.0
    for f in fractions:
        h = f * H
        with warnings.catch_warnings():
            # the second method's band is a local answer: here that is the point, and another
            # band than the model's would show in the residual itself
            warnings.simplefilter("ignore", IncompleteSearchWarning)
            upper = solvers.solve(H - h, band.radius(h), method=method)
        worst = max(worst, abs(upper.R_c - band.R_c))
    return worst


#: Fenistein & van Hecke's split-bottom Couette cell (Nature 2003): inner cylinder, split, outer wall (mm).
FENISTEIN_COUETTE = (65.0, 85.0, 105.0)


def couette_comparison(ratios, inner_radius=FENISTEIN_COUETTE[0] / FENISTEIN_COUETTE[1],
                       wall_frictions=(0.3, 0.6, 1.0)):
    """Rows (H/R_s, fit R_c/R_s, disk-geometry R_c/R_s, then for each mu_w the least-dissipation band's
    surface radius in the Couette cell: its R_c while it is open, R_i once it ends on the cylinder)."""
    rows = []
    for k in ratios:
        disk = solvers.solve(float(k), method="family")
        couette = [solvers.solve(float(k), inner_radius=inner_radius, wall_friction=m).R_c for m in wall_frictions]
        rows.append((float(k), float(fit_top_radius(k)), disk.R_c if disk.kind == "open" else 0.0, *couette))
    return rows
