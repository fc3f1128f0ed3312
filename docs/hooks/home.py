"""The site's home page is the README: MkDocs hook (mkdocs.yml ``hooks:``).

``docs/index.md`` is a placeholder; ``on_page_markdown`` replaces its text by README.md with the
links rewritten for the site: ``docs/x.md`` becomes ``x.md``; a link to a file outside docs/ (the
changelog, the licence) becomes its plain text, since the site does not hold it. One text, so
the home page cannot drift from the README.
"""
from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"
_LINK = re.compile(r"(!?)\[([^\]]*)\]\(([^)\s]+)\)")


def site_text(readme: str) -> str:
    def link(m: re.Match) -> str:
        bang, text, target = m.groups()
        if re.match(r"[a-z]+://", target):
            return m.group(0)
        if target.startswith("docs/"):
            return f"{bang}[{text}]({target[len('docs/'):]})"
        return text
    return _LINK.sub(link, readme)


def on_page_markdown(markdown, page, config, files):
    if page.file.src_uri == "index.md":
        return site_text(README.read_text(encoding="utf-8"))
    return markdown
