"""solve.branches: all refuses what the enumeration of Sec. 7 does not cover (issue 6): a located
user error (key path, expected, found), exit 2 from the CLI, never a wrong table."""
from pathlib import Path

import pytest

from birod_ocp.cli import main
from birod_ocp.models.homogeneous import BranchesUnsupported, check_enumerable
from birod_ocp.problem import Problem
from birod_ocp.scene import load_scene_text

FIG15 = (Path(__file__).parent.parent / "configs" / "fig15-16-large-u2.yaml").read_text()

REFUSED = [  # (override(s), key path, a word of what was found)
    (["rods.plus.intrinsic={u1: 0.05, u2: 0.9}"], "rods.plus.intrinsic", "Uhat0"),           # Uhat0 != 0
    (["rods.minus.intrinsic={u2: 0.9, u3: 0.05}"], "rods.minus.intrinsic", "V(theta) - V(-theta)"),  # Uhat3 != 0
    (["attachment.polar_angle={minus: '0.01*s0', plus: 0.0}"], "attachment.polar_angle.minus", "0.01*s0"),
    (["attachment.polar_angle={minus: 0.0, plus: '1.0 + 0.02*s0'}"], "attachment.polar_angle.plus", "s0"),
    (["attachment.glue={elastic: {potential: '0.01*sin(theta)'}}"], "attachment.glue", "V(theta) - V(-theta)"),
    (["boundary.start=clamped"], "boundary", "clamped"),
]


@pytest.mark.parametrize("overrides,keypath,found", REFUSED, ids=[r[1] + ":" + r[2][:8] for r in REFUSED])
def test_unsupported_birods_are_refused_with_a_key_path(overrides, keypath, found, tmp_path, capsys):
    sc = load_scene_text(FIG15, overrides=overrides)[0]
    with pytest.raises(BranchesUnsupported) as exc:
        check_enumerable(Problem(sc).model)
    assert exc.value.keypath == keypath and found in exc.value.found and exc.value.expected
    scene = tmp_path / "s.yaml"
    scene.write_text(sc.to_yaml())
    out = tmp_path / "o"
    assert main(["solve", str(scene), "--out", str(out), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert keypath in err and "expected" in err and "Traceback" not in err
    assert "s.yaml:" in err  # file (and line) of the offending key
    assert not out.exists()  # nothing written


@pytest.mark.parametrize("overrides", [[], ["attachment.glue={elastic: {stiffness: 0.1}}"],
                                       ["attachment.polar_angle={minus: 0.7, plus: 0.7}",
                                        "rods.minus.intrinsic={u2: 0.0}", "rods.plus.intrinsic={u2: 0.0}"]])
def test_what_section_7_covers_is_accepted(overrides):
    """Fig. 15's birod, with an even elastic glue, or constant non-zero polar angles without
    intrinsic curvature: Uhat0 = Uhat3 = 0, V even -- accepted (the reduced Lagrangian returned)."""
    sc = load_scene_text(FIG15, overrides=overrides)[0]
    Lf = check_enumerable(Problem(sc).model)
    assert float(Lf(0.3, 0.0)[0]) == pytest.approx(float(Lf(-0.3, 0.0)[0]), rel=1e-12)
