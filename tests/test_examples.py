"""Every example runs headless and reproduces its paper figure's independent reference."""
from pathlib import Path

import numpy as np
import pytest
from examples_loader import load_example as load

ROOT = Path(__file__).resolve().parents[1]



def test_fig7_matches_closed_form(tmp_path):
    path, err = load("fig7_stiffening").main(tmp_path)
    assert path.stat().st_size > 0
    assert err < 1e-8  # NLP reference state vs (4.14): exact up to the solver tolerance


def test_fig8b_stiffening_with_nu(tmp_path):
    path, gs, curves = load("fig8b_rhubarb").main(tmp_path)
    assert path.stat().st_size > 0
    i1 = int(np.argmin(np.abs(gs - 1.0)))
    # g = 1: no residual stress, E = (3 mu+ + 3 mu-)/(A+ + A-) = 3.03 whatever nu (independent of Fung)
    for nu, E in curves.items():
        assert E[i1] == pytest.approx(3 * (1.0 + 0.01) / 1.0, rel=1e-8)
    # away from g = 1 the skin is stretched or compressed and stiffens more with larger nu (Fig. 8b)
    nus = sorted(curves)
    for a, b in zip(nus, nus[1:]):
        assert np.all(curves[b][:i1 - 2] > curves[a][:i1 - 2])


def test_examples_all_have_tests():
    """Every example script is loaded by some test (by its file stem)."""
    scripts = {p.stem for p in (ROOT / "examples").glob("*.py")}
    tests = "".join(p.read_text() for p in (ROOT / "tests").glob("test_*.py"))
    untested = {s for s in scripts if f'"{s}"' not in tests}
    assert not untested, f"examples without a test: {untested}"
