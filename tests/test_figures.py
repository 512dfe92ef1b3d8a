"""Figures: eulag figures writes every figure and its index; the comparison with experiment."""
import subprocess
import sys

import numpy as np
import pytest

from eulag.scenes import experiment


def test_each_new_figure_draws(tmp_path):
    # quick version of the slow end-to-end command below
    import eulag
    from eulag.tools import figures
    rows = [(t.surcharge, t.H1, t.H1_kind, t.H_star, t.H2) for t in
            (eulag.transition(surcharge=p) for p in (0.0, 0.1, 1.0))]
    path = figures.plot_phase_diagram(rows, tmp_path / "pd.pdf")
    data = path.read_bytes()
    assert data[:4] == b"%PDF" and b"CreationDate" not in data
    figures.plot_phase_diagram(rows, tmp_path / "pd2.pdf")
    assert (tmp_path / "pd2.pdf").read_bytes() == data      # reproducible bytes
    assert figures.plot_phase(eulag.transition(), tmp_path / "f5.png").read_bytes()[:4] == b"\x89PNG"


def test_layer_figures_draw(tmp_path):
    # quick versions of the refraction figure and the layer map (the command draws the full grids)
    from eulag.scenes import branches
    from eulag.tools import figures
    path = figures.plot_refraction(tmp_path / "refraction.pdf", contrasts=(0.5, 2.0), heights=2)
    assert path.read_bytes()[:4] == b"%PDF"
    rows = branches.layer_map(0.8, [0.5, 2.0], [0.1, 0.5])
    assert [r[2] for r in rows] == ["closed in the top layer", "refracted", "deflected",
                                    "closed in the bottom layer"]
    assert figures.plot_layer_map(rows, tmp_path / "map.png", 0.8).read_bytes()[:4] == b"\x89PNG"
    # with boundary points, and the phase diagram of a layered cell (points given, not root-found here)
    from eulag.scenes.boundaries import BoundaryPoint
    points = [BoundaryPoint(1.2, 0.3, ("refracted", "deflected"), "equal dissipation", 0.0),
              BoundaryPoint(1.3, 0.4, ("refracted", "deflected"), "equal dissipation", 0.0)]
    assert figures.plot_layer_map(rows, tmp_path / "map2.png", 0.8, points).read_bytes()[:4] == b"\x89PNG"
    phase_rows = [(x, m, what, band) for (m, x), (_, _, what, band) in
                  zip([(0.5, 0.6), (0.5, 1.0), (2.0, 0.6), (2.0, 1.0)], rows)]
    assert figures.plot_layer_phase(phase_rows, tmp_path / "phase.png", 0.3, points).read_bytes()[:4] == b"\x89PNG"
    # the drawn image: rows are interface heights (y), columns contrasts (x)
    contrasts, fractions, grid = figures.layer_map_grid(rows)
    assert list(contrasts) == [0.5, 2.0] and list(fractions) == [0.1, 0.5]
    assert grid.tolist() == [[3, 1], [0, 2]]


def test_couette_figure_data(tmp_path):
    """The Couette figure's data: the surface radius is the disk geometry's below H* and R_i above it;
    the diagram's rows are the transitions' (quick version of the full figure)."""
    from eulag.scenes import couette
    from eulag.tools import figures
    rho = 65 / 85
    rows = experiment.couette_comparison([0.3, 0.5, 0.7], rho, (0.3, 1.0))
    (k1, fit1, disk1, a1, b1), (k2, _, disk2, a2, b2), (k3, _, _, a3, b3) = rows
    assert fit1 == pytest.approx(1 - 0.3**2.5)
    assert a1 == b1 == disk1                      # below both H*: the open band, untouched
    assert a2 == rho and b2 == disk2 > rho        # mu_w = 0.3 has H* = 0.408 < 0.5 < 0.603
    assert a3 == b3 == rho
    diagram = couette.wall_diagram("wall-friction", [0.3, 1.0], inner_radius=rho)
    table = [(v,) + couette.diagram_row(t) for v, t in zip([0.3, 1.0], diagram)]
    assert table[0][-2:] == ("first", "fold") and table[1][-2:] == ("continuous", None) and table[1][1] is None
    assert table[0][1] < table[0][2] < table[0][3] == table[0][4]
    path = figures.plot_wall_diagram("wall-friction", table, tmp_path / "wall.png")
    assert path.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_figures_command_writes_png_pdf_and_index(tmp_path):
    out = subprocess.run([sys.executable, "-m", "eulag", "figures", "--out", str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    from eulag.tools import figures
    assert len(figures.CAPTIONS) == 15
    for name in figures.CAPTIONS:
        assert (tmp_path / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
        assert (tmp_path / f"{name}.pdf").read_bytes()[:4] == b"%PDF"
    head = (tmp_path / "couette_wall_friction.csv").read_text().splitlines()[0]
    assert head == "wall_friction,H_fold,H_star,H_open,H_touch,open_ends,order,fold_kind"
    index = (tmp_path / "index.md").read_text()
    assert index.startswith("<!-- GENERATED") and index.count("![") == len(figures.CAPTIONS)
    head = (tmp_path / "layer_phase_boundaries.csv").read_text().splitlines()
    assert head[0] == "H_over_Rs,mu_ratio,below,above,what,D_gap" and len(head) > 5
    for line in head[1:]:                  # the two candidates agree in D at each boundary point (an
        what, gap = line.split(",")[-2:]    # existence limit next to a junction: to the search's gap there)
        assert float(gap) < (1e-12 if what == "equal dissipation" else 1e-5), line
    # the PDFs carry no creation date, so a re-run writes the same bytes
    assert b"CreationDate" not in (tmp_path / "fig5.pdf").read_bytes()


def test_eq4_profile_satisfies_the_surface_bulk_relation_of_the_fit():
    # Every point (r, h) of the eq. (4) profile is the bottom of a cell with the same fit R_c.
    H, Rs = 37.0, 95.0
    r, h = experiment.fit_bulk_profile(H, Rs)
    top = experiment.fit_top_radius(H, Rs)
    assert np.allclose(experiment.fit_top_radius(H - h[:-1], r[:-1]), top, rtol=1e-12)
    assert abs(h[0]) < 1e-12 * H and abs(h[-1] - H) < 1e-12 * H


def test_model_surface_bulk_relation_holds_to_solver_accuracy():
    for k in (0.1, 0.4, 0.65):
        assert experiment.surface_bulk_residual(k) < 1e-11


def test_comparison_with_the_experimental_fit():
    rows = experiment.comparison_table([0.1, 0.3, 0.5, 0.7])
    for k, model, fit, diff, global_min in rows:
        assert abs(fit - (1 - k**2.5)) < 1e-15 and global_min
        assert model < 1 and fit < 1
    # the model lies inside the fit at small H (alpha = 2 < 2.5 means a larger deficit)
    assert rows[0][1] < rows[0][2]


def test_loaded_branches_of_fig5_fold_where_the_transition_says(tmp_path):
    # The loaded Fig. 5 draws sampled branches; their turning points must be the root-found H2 and
    # junction H1 (above p_J the stable cupolas end where the apex reaches the surface), and the Morse
    # index must change there.  p = 0.3 and the plot's own sampling: `phase --surcharge 0.3 --plot`
    # (test_cli) reads the same cached branches.
    import eulag
    from eulag.scenes import branches
    from eulag.tools import figures
    p = 0.3
    tr = eulag.transition(surcharge=p)
    assert tr.H1_kind == "junction"
    H_open, _, _, i_open = branches.loaded_branch(p, "open")
    H_closed, _, h_top, i_closed = branches.loaded_branch(p, "closed")
    assert abs(H_open[i_open == 0].max() - tr.H2) < 2e-4 and abs(H_closed.min() - tr.H1) < 2e-4
    assert i_open[0] == 0 and 1 in i_open and np.all(np.diff(i_open) >= 0)    # minima, then saddles
    assert set(i_closed) == {0}                                               # no fold: a junction
    assert np.all(H_open[i_open == 0] <= tr.H2 + 1e-9) and np.all(H_closed >= tr.H1 - 1e-9)
    assert np.all(h_top <= H_closed + 1e-12)                 # every cupola's apex under its surface
    assert abs(h_top[np.argmin(H_closed)] - H_closed.min()) < 1e-3        # at the junction the apex is at it
    assert figures.plot_phase(tr, tmp_path / "f5.png").read_bytes()[:4] == b"\x89PNG"


def test_junction_load_is_where_the_plain_closed_fold_apex_meets_the_surface():
    # A cupola sees only H + h0, so below p_J the closed fold is the plain cell's shifted by h0:
    # p_J = H1(0) - h_top(H1(0)), from the scale-free family, a method independent of the loaded shots.
    import eulag
    from eulag.scenes import branches
    plain = eulag.transition()
    p_J, H_J = branches.junction_load()
    assert abs(p_J - (plain.H1 - plain.band_H1.h_top)) < 1e-10
    assert abs(H_J - plain.band_H1.h_top) < 1e-10
    below, above = eulag.transition(surcharge=p_J - 0.02), eulag.transition(surcharge=p_J + 0.02)
    assert below.H1_kind == "fold" and above.H1_kind == "junction"
    assert abs(below.H1 - (plain.H1 - (p_J - 0.02))) < 1e-9


def test_loaded_heights_data_jump_at_the_root_found_H_star():
    from eulag.tools import figures
    grid = (0.3, 0.48, 0.51, 0.9)
    is_open, R_c, h_top, H_star = figures._least_dissipation_under_load(0.5, grid)
    assert 0.48 < H_star < 0.51 and list(is_open) == [True, True, False, False]
    assert np.all(R_c[:2] > 0.7) and np.all(R_c[2:] == 0) and np.all(h_top[2:] < 0.2)
    assert np.all(np.diff(R_c[:2]) < 0) and h_top[3] < h_top[2]


def test_deflection_figure_marks_the_critical_departure(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import eulag
    from eulag.tools import figures
    bands = eulag.extremals(0.5, layers=((0.2, 2.0), (0.4, 0.7)))
    fig, ax = plt.subplots()
    for b in bands:
        figures._mark_critical_departures(ax, b, 1.0)
    notes = [t.get_text() for t in ax.texts]
    plt.close(fig)
    departures = [c for b in bands for c in b.crossings if b.deflected and abs(c.angle_below) > 1.5707963]
    assert len(notes) == len(departures) >= 1
    assert all("30" in n and "0.5" in n for n in notes)


def test_fig5_branch_data_are_the_cells_bands():
    # Fig. 5's samples of the scale-free shots, in the cell's units: the stable parts fold at the
    # root-found H1 and H2, and at H/R_s = 0.71 they carry the solver's R_c and h_top.
    import eulag
    from eulag.tools import figures
    tr = eulag.transition()
    bands = {b.kind: b for b in eulag.extremals(0.71) if b.stable}
    for kind, fold in (("open", tr.H2), ("closed", tr.H1)):
        k, R_c, h_top, index = figures.branch_curves(kind)
        stable = index == 0
        assert abs((k[stable].max() if kind == "open" else k[stable].min()) - fold) < 1e-4
        near = stable & (np.abs(k - 0.71) < 2e-3)
        order = np.argsort(k[near])
        for values, exact in ((R_c, bands[kind].R_c), (h_top, bands[kind].h_top)):
            assert abs(np.interp(0.71, k[near][order], values[near][order]) - exact) < 1e-4


def _sides_of_boundary_rows(path, grid_x, grid_y, cell_of, step=1e-3):
    """For each row of a boundary CSV: the behaviours of independent solves just below and just
    above its point along its grid line (a line of fixed x moves y, and the other way round)."""
    import csv

    import eulag
    from eulag.scenes.boundaries import band_behaviour
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    names = list(rows[0])[:2]
    out = []
    for row in rows:
        x, y = float(row[names[0]]), float(row[names[1]])
        if x in grid_x:
            sides = [(x, y * (1 - step)), (x, y * (1 + step))]
        else:
            assert y in grid_y, row
            sides = [(x * (1 - step), y), (x * (1 + step), y)]
        seen = tuple(band_behaviour(eulag.solve(cell_of(*q))) for q in sides)
        out.append(((row["below"], row["above"]), seen, row))
    return out


def test_boundary_csvs_name_the_behaviour_on_each_side(tmp_path):
    """The CSV writer of `eulag figures` (a 2 x 2 layer map's boundaries): below/above name what
    independent solves find on either side of each point."""
    from eulag.model import Cell
    from eulag.scenes import branches
    from eulag.tools import figures
    rows = branches.layer_map(0.8, [0.25, 4.0], [0.1, 0.9])
    points = branches.layer_map_boundaries(0.8, rows)
    path = figures.write_boundaries_csv(tmp_path / "b.csv", ["mu_ratio", "height_fraction"], points)
    checked = _sides_of_boundary_rows(path, [0.25, 4.0], [0.1, 0.9], lambda m, f: Cell(0.8, layers=((f * 0.8, m),)))
    assert len(checked) >= 2
    for named, seen, row in checked:
        assert named == seen, row


@pytest.mark.parametrize("name", ["layer_map_boundaries_H0p5", "layer_map_boundaries_H0p8", "layer_phase_boundaries"])
def test_the_committed_boundary_csvs_name_the_behaviour_on_each_side(name):
    """The boundary CSVs committed under figures/: each point on its grid (grid values exact, as the
    figures make them), the behaviours named below and above it those of independent solves 1e-3
    to either side."""
    import pathlib

    from eulag.model import Cell
    from eulag.scenes.branches import exact_contrasts, exact_linspace
    from eulag.tools import figures
    path = pathlib.Path(__file__).resolve().parents[1] / "figures" / f"{name}.csv"
    if name == "layer_phase_boundaries":
        nx, nm = figures.LAYER_PHASE_GRID
        grid_x, grid_y = exact_linspace(0.35, 1.5, nx), exact_contrasts(nm)
        cell_of = lambda H, m: Cell(H, layers=((figures.LAYER_PHASE_H1, m),))
    else:
        H = 0.5 if name.endswith("0p5") else 0.8
        nm, nf = figures.LAYER_MAP_GRID
        grid_x, grid_y = exact_contrasts(nm), exact_linspace(0.1, 0.9, nf)
        cell_of = lambda m, f, H=H: Cell(H, layers=((f * H, m),))
    checked = _sides_of_boundary_rows(path, grid_x, grid_y, cell_of)
    assert len(checked) >= 10
    for named, seen, row in checked:
        assert named == seen, row


# ------------------------------------------------------------------ what the figures show (issue 29)

def _pixel(fig, ax, x, y):
    """The RGB colour drawn at data point (x, y) of ``ax``."""
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())
    px, py = ax.transData.transform((x, y))
    return tuple(image[image.shape[0] - 1 - int(round(py)), int(round(px)), :3])


def test_a_behaviour_maps_colours_meet_at_its_root_found_boundary_and_stay_in_the_range_scanned():
    """The layered phase diagram's map: the colours on either side of a boundary point are those of
    the behaviours it names (the boundary at H = 0.7813 once lay inside one uniform block), and the
    axes end at the grid's ends (a 3 x 3 map once ran from h1/H = -0.1 to 1.1)."""
    import matplotlib
    import matplotlib.pyplot as plt

    from eulag.scenes import boundaries
    from eulag.tools.figures import scenes
    rows = boundaries.phase_map(0.3, [0.7, 0.85, 1.0], [1.5, 3.0])
    points = boundaries.phase_map_boundaries(0.3, rows)
    fig, ax = plt.subplots(figsize=(5, 4), dpi=100)
    scenes._draw_behaviour_map(ax, rows, points, log_x=False, log_y=True)
    ax.set_xlim(0.7, 1.0)
    assert ax.dataLim.x0 == 0.7 and ax.dataLim.x1 == 1.0 and ax.dataLim.y0 == 1.5 and ax.dataLim.y1 == 3.0
    colour = dict(zip(boundaries.BEHAVIOURS, ["#4c9be8", "#f2a541", "#7cc47c", "#c97cc4"]))
    rgb = lambda name: tuple(int(round(255 * c)) for c in matplotlib.colors.to_rgb(colour[name]))
    on_rows = [q for q in points if q.y in (1.5, 3.0)]
    assert on_rows and all(0.75 < q.x < 0.8 for q in on_rows)          # far from the blocks' midpoint 0.775
    for q in on_rows:
        y = q.y * (1.02 if q.y == 1.5 else 0.98)
        step = 0.006                                                    # 2 pixels at this size
        assert _pixel(fig, ax, q.x - step, y) == rgb(q.between[0]), q
        assert _pixel(fig, ax, q.x + step, y) == rgb(q.between[1]), q
    plt.close(fig)


def test_a_first_order_jump_is_drawn_as_a_jump():
    """plot_with_jump (the Couette figure's (b)): no drawn segment crosses the jump with a slope; the
    two sides end at their own values there, joined vertically."""
    import matplotlib.pyplot as plt

    from eulag.tools.figures import scenes
    fig, ax = plt.subplots()
    x = np.linspace(0.0, 1.0, 11)
    y = np.where(x < 0.63, 1.0 - x, 0.2)
    lines = scenes.plot_with_jump(ax, x, y, 0.63, (0.37, 0.2), color="k")
    for line in lines:
        lx, ly = line.get_data()
        for a, b, ya, yb in zip(lx[:-1], lx[1:], ly[:-1], ly[1:]):
            assert not (a < 0.63 < b), (a, b)                           # nothing spans the jump
            assert not (a == b == 0.63) or {ya, yb} == {0.37, 0.2}      # the vertical joint, its two ends
    assert any(list(line.get_xdata()) == [0.63, 0.63] for line in lines)
    plt.close(fig)


def test_the_wall_diagrams_fold_and_cylinder_lines_meet_where_the_fold_reaches_the_cylinder(tmp_path):
    """(d) of the Couette figure once had a gap near R_i = 0.4: the H_2 line and the H_touch line are
    joined at R_i = R_c(H_2) of the plain cell's open fold, H = H_2 (eulag.transition, independent)."""
    import matplotlib.pyplot as plt

    import eulag
    from eulag.scenes import couette
    from eulag.tools.figures import scenes
    values = [0.3, 0.5]
    rows = [(v,) + couette.diagram_row(t) for v, t in zip(values, couette.wall_diagram("inner-radius", values,
                                                                                           wall_friction=0.6))]
    assert [r[5] for r in rows] == ["fold", "touch"]
    fig, ax = plt.subplots()
    scenes.plot_wall_diagram("inner-radius", rows, None, ax=ax)
    t = eulag.transition()
    fold_line, touch_line = ([ln for ln in ax.get_lines() if ln.get_label().startswith(s)][0]
                             for s in ("$H_2$", "$H_{touch}$"))
    for line in (fold_line, touch_line):
        pts = [(x, y) for x, y in zip(*line.get_data()) if np.isfinite(y)]
        assert any(abs(x - t.band_H2.R_c) < 1e-12 and abs(y - t.H2) < 1e-12 for x, y in pts), pts
    plt.close(fig)


@pytest.fixture
def kept_figures(monkeypatch):
    """The figures the plotting functions close, kept open for the test to read."""
    import matplotlib.pyplot as plt
    kept = []
    monkeypatch.setattr(plt, "close", lambda fig=None: kept.append(fig))
    yield kept
    monkeypatch.undo()
    plt.close("all")


@pytest.fixture(scope="module")
def scene_figures(tmp_path_factory):
    """fig2, the refraction figure (five contrasts, two heights) and the Couette figure, drawn once
    and kept open: {name: Figure}."""
    import matplotlib.pyplot as plt

    from eulag.tools import figures
    out = tmp_path_factory.mktemp("figures")
    kept, close = [], plt.close
    plt.close = lambda fig=None: kept.append(fig)
    try:
        figures.plot_fig2(out / "fig2.png")
        figures.plot_refraction(out / "refraction.png", contrasts=(0.25, 0.5, 1.0, 1.5, 2.0), heights=2)
        figures.plot_couette(out / "couette.png")
    finally:
        plt.close = close
    yield dict(zip(("fig2", "refraction", "couette"), kept))
    plt.close("all")


def _line_points_inside(ax, box, pad=1.0):
    """Points of ``ax``'s drawn lines (each segment sampled 20 times, in display units) inside ``box``."""
    inside = []
    for line in ax.get_lines():
        if not line.get_visible() or line.get_linestyle() in ("None", " ", ""):
            continue
        xy = ax.transData.transform(np.column_stack(line.get_data()).astype(float))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        t = np.linspace(0.0, 1.0, 20)[:, None, None]
        samples = (xy[:-1] * (1 - t) + xy[1:] * t).reshape(-1, 2) if len(xy) > 1 else xy
        hit = ((samples[:, 0] > box.x0 + pad) & (samples[:, 0] < box.x1 - pad)
               & (samples[:, 1] > box.y0 + pad) & (samples[:, 1] < box.y1 - pad))
        if hit.any():
            inside.append((line.get_label(), samples[hit][0]))
    return inside


def test_no_legend_covers_a_drawn_line(scene_figures):
    """fig2 (the legend once covered the fit curve), the refraction figure's (a) (a legend entry on
    the interface line) and the Couette figure's (a) (the legend over the dotted surface lines)."""
    import matplotlib.legend
    checked = 0
    for name, fig in scene_figures.items():
        fig.canvas.draw()
        ax = fig.axes[0]                                   # fig2's one panel, (a) of the others
        for legend in [c for c in ax.get_children() if isinstance(c, matplotlib.legend.Legend)]:
            box = legend.get_window_extent()
            assert not _line_points_inside(ax, box), (name, _line_points_inside(ax, box)[:3])
            checked += 1
    assert checked >= 4                           # one legend in fig2 and the Couette (a), two in refraction (a)


def test_the_couette_figures_colours_tell_its_heights_apart(scene_figures):
    """(a)'s five heights in five distinct colours (a sequential map once gave two greens), as the
    refraction figure's contrasts (0.25 and 0.5 were nearly one colour): every pair of band colours
    differs by more than 0.25 in RGB distance."""
    import itertools

    import matplotlib.colors
    for name in ("couette", "refraction"):
        ax = scene_figures[name].axes[0]
        colours = {ln.get_label(): matplotlib.colors.to_rgb(ln.get_color()) for ln in ax.get_lines()
                   if "H/R_s" in ln.get_label() or "mu_2" in ln.get_label()}
        assert len(colours) >= 4
        for (a, ca), (b, cb) in itertools.combinations(colours.items(), 2):
            assert np.linalg.norm(np.subtract(ca, cb)) > 0.25, (name, a, b, ca, cb)


def test_fig4s_insets_keep_clear_of_the_main_curves_ends_at_H_star(tmp_path, kept_figures):
    """(a) and (c): no inset (its tick labels included) lies over, or within 10 pixels of, the ends of
    the open and closed curves at H* (an inset's '0.0' once sat at the end of the open branch)."""
    import matplotlib.pyplot as plt

    from eulag.tools import figures
    figures.plot_profiles_and_limits(tmp_path / "fig4.png")
    (fig,) = kept_figures
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    checked = 0
    for ax in fig.axes:
        insets = [c for c in ax.child_axes]
        if not insets:
            continue
        ends = []
        for line in ax.get_lines()[:2]:                                    # open, closed
            x, y = (np.asarray(v, dtype=float) for v in line.get_data())
            ends += [(x[0], y[0]), (x[-1], y[-1])]
        for inset in insets:
            box = inset.get_tightbbox(renderer)
            for point in ends:
                px, py = ax.transData.transform(point)
                assert not (box.x0 - 10 < px < box.x1 + 10 and box.y0 - 10 < py < box.y1 + 10), (ax.get_title(), point)
                checked += 1
    assert checked >= 8
    plt.close(fig)
