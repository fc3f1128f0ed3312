"""The notebooks of examples/notebooks/ on the site: MkDocs hook (mkdocs.yml ``hooks:``).

``on_files`` adds every ``examples/notebooks/*.ipynb`` as the page ``notebooks/<name>.ipynb``,
which the mkdocs-jupyter plugin renders (not executed here: CI executes the notebooks in a test,
and the build stays a matter of seconds); ``on_config`` lists them under *Notebooks* in the
navigation only when they exist, so the site builds strictly with or without them.
"""
from __future__ import annotations

from pathlib import Path

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File

NOTEBOOKS = Path(__file__).resolve().parents[2] / "examples" / "notebooks"
SECTION = "Notebooks"


def notebooks() -> list[Path]:
    return sorted(NOTEBOOKS.glob("*.ipynb"))


def on_config(config):
    pages = [{p.stem.replace("_", " ").capitalize(): f"notebooks/{p.name}"} for p in notebooks()]
    if pages and config["nav"] is not None:
        at = next((i for i, item in enumerate(config["nav"]) if "Examples gallery" in item), len(config["nav"]) - 1)
        config["nav"].insert(at + 1, {SECTION: pages})
    return config


@event_priority(100)  # before mkdocs-jupyter's on_files, which turns notebooks into pages
def on_files(files, config):
    for path in notebooks():
        files.append(File(f"notebooks/{path.name}", src_dir=str(NOTEBOOKS.parent),
                          dest_dir=config["site_dir"], use_directory_urls=config["use_directory_urls"]))
    return files
