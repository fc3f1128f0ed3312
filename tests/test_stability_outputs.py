"""Issue 13, item 2: stable / unstable line styles in bifurcation diagrams (sweep/styles.py) and
the eigenmode figure of unstable or marginal results (post/eigenmodes.py)."""
import numpy as np
import pytest

from birod_ocp import Problem, load_scenes
from birod_ocp.post.eigenmodes import plot_eigenmodes
from birod_ocp.sweep.styles import stability_pieces

from test_stability_descend import COLUMN, P


def test_pieces_split_at_the_located_event():
    lam, val = [0, 1, 2, 3, 4], [0, 0, 0, 0, 0]
    pieces = stability_pieces(lam, val, [0, 0, 1, 1, 0], cuts={1: (1.5, 0.0)})
    # stable up to the event at 1.5, unstable from it to 3, then the 3 -> 4 step (no event): unstable
    assert [(list(x), s) for x, _, s in pieces] == [([0, 1, 1.5], True), ([1.5, 2, 3, 4], False), ([4], True)]


def test_pieces_without_index_are_one_plain_line():
    pieces = stability_pieces([0, 1, 2], [1, 2, 3], [None, None, None])
    assert len(pieces) == 1 and pieces[0][2] is None and list(pieces[0][0]) == [0, 1, 2]


def test_every_point_drawn_once_per_piece_boundary():
    """Pieces are contiguous: each starts where the previous ended (no gap in the curve)."""
    rng = np.random.default_rng(1)
    idx = list(rng.integers(0, 3, 40))
    lam = np.arange(40.0)
    pieces = stability_pieces(lam, lam ** 2, idx)
    assert pieces[0][0][0] == 0 and pieces[-1][0][-1] == 39
    for (x0, _, _), (x1, _, _) in zip(pieces, pieces[1:]):
        assert x1[0] == x0[-1]
    # no unstable point inside a solid piece, and every step with an unstable end is dashed
    for x, _, s in pieces:
        if s is True and len(x) > 1:
            assert all(idx[int(v)] == 0 for v in x)
    dashed = {(int(a), int(b)) for x, _, s in pieces if s is False for a, b in zip(x, x[1:])}
    assert all((i, i + 1) in dashed for i in range(39) if idx[i] or idx[i + 1])


@pytest.mark.parametrize("load, figure", [(P, True), (0.1 * P, False)])
def test_eigenmodes_png_only_for_unstable_results(tmp_path, load, figure):
    f = tmp_path / "col.yaml"
    f.write_text(COLUMN)
    sc = load_scenes(str(f), overrides=[f"boundary.end={{force: [{-load}, 0.0], moment: 0.0}}"])[0]
    prob = Problem(sc)
    res = prob.solve()
    assert (res.stability["index"] > 0) == figure
    names = plot_eigenmodes(prob, res, tmp_path)
    assert names == (["eigenmodes.png"] if figure else [])
    assert (tmp_path / "eigenmodes.png").is_file() == figure


def test_birod_solve_writes_eigenmodes_png_for_an_unstable_result(tmp_path):
    import subprocess
    import sys

    f = tmp_path / "col.yaml"
    f.write_text(COLUMN)
    p = subprocess.run([sys.executable, "-m", "birod_ocp.cli", "solve", str(f), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "UNSTABLE" in p.stdout and (tmp_path / "o" / "eigenmodes.png").stat().st_size > 0
