"""Release files (issue 28): LICENSE, CITATION.cff, CHANGELOG.md and the one version.

CITATION.cff is validated against the Citation File Format 1.2.0 JSON schema,
tests/data/cff-1.2.0-schema.json: the `schema.json` of citation-file-format/citation-file-format
at tag 1.2.0, unchanged (CC-BY-4.0, the Citation File Format authors). `cffconvert --validate`
would do the same, but it pins jsonschema < 4, which the test extras cannot share.

The version is pyproject.toml's `project.version`; the package metadata, `birod_ocp.__version__`,
`birod --version`, result.json, CITATION.cff and the newest release of CHANGELOG.md must all say
the same.
"""
import json
import re
import tomllib
from datetime import date
from importlib import metadata
from pathlib import Path

import jsonschema
import yaml

import birod_ocp
from birod_ocp import version as versioning
from birod_ocp.cli import main
from birod_ocp.templates import template_text

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
SCHEMA = json.loads((ROOT / "tests" / "data" / "cff-1.2.0-schema.json").read_text())
RELEASE = re.compile(r"^## \[(\d+\.\d+\.\d+)\] - (\d{4}-\d{2}-\d{2})$", re.M)  # Keep a Changelog heading


def _cff() -> dict:
    return yaml.safe_load((ROOT / "CITATION.cff").read_text())


def _cff_errors(doc: dict) -> list[str]:
    validator = jsonschema.Draft7Validator(SCHEMA, format_checker=jsonschema.Draft7Validator.FORMAT_CHECKER)
    return [f"{'.'.join(map(str, e.absolute_path)) or '<root>'}: {e.message}" for e in validator.iter_errors(doc)]


def test_the_vendored_schema_is_cff_1_2_0():
    assert SCHEMA["$id"] == "https://citation-file-format.github.io/1.2.0/schema.json"
    jsonschema.Draft7Validator.check_schema(SCHEMA)


def test_citation_cff_is_valid_cff_1_2_0():
    assert _cff_errors(_cff()) == []


def test_the_validator_rejects_a_broken_citation():
    """The validation can fail: no authors, a date that is not one, an unknown key."""
    doc = _cff()
    del doc["authors"]
    doc["date-released"] = "15.12.2026"
    doc["doi-url"] = "x"
    errors = " | ".join(_cff_errors(doc))
    assert "'authors' is a required property" in errors
    assert "date-released" in errors and "doi-url" in errors


def test_citation_describes_this_software_and_the_paper():
    doc = _cff()
    assert doc["cff-version"] == "1.2.0" and doc["type"] == "software"
    assert doc["version"] == PYPROJECT["version"]  # bumped together with pyproject
    assert doc["license"] == PYPROJECT["license"] == "MIT"
    assert doc["authors"] == [{"name": "birod_ocp developers"}]
    assert "repository-code" not in doc  # no public URL known yet (README and docs/citing.md say so)
    paper, = [r for r in doc["references"] if r["type"] == "article"]
    assert paper["title"] == "Morphoelastic rods Part II: Growing birods"
    assert [a["family-names"] for a in paper["authors"]] == ["Lessinnes", "Moulton", "Goriely"]
    assert paper["journal"] == "Journal of the Mechanics and Physics of Solids"
    assert (paper["volume"], paper["year"]) == (100, 2017)


def test_changelog_has_unreleased_and_the_current_release():
    text = (ROOT / "CHANGELOG.md").read_text()
    assert "keepachangelog.com/en/1.1.0" in text
    assert text.index("## [Unreleased]") == text.index("## [")  # Unreleased is the first section
    releases = RELEASE.findall(text)
    assert releases, "no '## [X.Y.Z] - YYYY-MM-DD' release heading"
    newest, day = releases[0]
    assert newest == PYPROJECT["version"], "pyproject's version has no CHANGELOG.md release section"
    assert _cff()["date-released"] == day  # CITATION.cff's date is that release's
    dates = [date.fromisoformat(d) for _, d in releases]
    assert dates == sorted(dates, reverse=True)  # newest first
    assert "#31" in text.split("## [0.1.0]")[0]  # the 0.2.0 bump waits for the parameter issue


def test_license_is_mit_with_its_holder():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License\n") and "Copyright (c) 2026 the birod_ocp developers" in text
    assert "THE SOFTWARE IS PROVIDED \"AS IS\", WITHOUT WARRANTY OF ANY KIND" in text
    assert PYPROJECT["license-files"] == ["LICENSE"]  # in the sdist and the wheel (.ci/wheel_check)


def test_one_version_everywhere(capsys, tmp_path):
    v = PYPROJECT["version"]
    assert metadata.version("birod_ocp") == v, "stale metadata: reinstall (pip install -e .)"
    assert birod_ocp.__version__ == v
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith(f"birod {v} (casadi ")
    (tmp_path / "s.yaml").write_text(template_text("line", "strip"))
    assert main(["solve", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "o"), "--no-plots", "--format", "npz"]) == 0
    record = json.loads((tmp_path / "o" / "result.json").read_text())
    assert record["version"] == v and record["success"] and {"status", "scene", "source", "summary"} <= set(record)


def test_version_without_metadata_reads_the_source_tree(monkeypatch, tmp_path):
    def missing(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(versioning.metadata, "version", missing)
    assert versioning.package_version() == PYPROJECT["version"]  # this tree's pyproject.toml
    other = tmp_path / "pyproject.toml"
    other.write_text('[project]\nname = "other"\nversion = "9.9.9"\n')
    assert versioning.source_tree_version(other) == versioning.UNKNOWN  # another project's file
    other.write_text('[project]\nname = "birod_ocp"\nversion = "1.2.3"\n')
    assert versioning.source_tree_version(other) == "1.2.3"
    other.write_text("[project\n")
    assert versioning.source_tree_version(other) == versioning.UNKNOWN
    assert versioning.source_tree_version(tmp_path / "absent.toml") == versioning.UNKNOWN

