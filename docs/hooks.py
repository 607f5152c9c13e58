"""MkDocs hooks (mkdocs.yml): the committed figures into the site, and links out of docs/.

The pages link the committed results where they lie in the repository, relative to docs/
(``../baselines/results/faults/faults.png``), so that they read as Markdown in a checkout too.
The site takes those files in under the same paths without the ``../`` (``baselines/...``,
``agents/...``), and the pages' links are rewritten to them.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[1]
#: repository folders whose committed figures the pages show
FIGURES = ("baselines/results", "agents/models")
_OUT_OF_DOCS = re.compile(r"\]\(\.\./((?:baselines|agents)/[^)]+)\)")


def on_files(files: Files, config: Any) -> Files:
    """Every committed figure under :data:`FIGURES`, at its repository path in the site."""
    for folder in FIGURES:
        for path in sorted((ROOT / folder).rglob("*.png")):
            rel = path.relative_to(ROOT).as_posix()
            files.append(File(rel, src_dir=str(ROOT), dest_dir=config["site_dir"],
                              use_directory_urls=config["use_directory_urls"]))  # fmt: skip
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    """Links to committed figures, ``../baselines/...``, to their copies in the site."""
    return _OUT_OF_DOCS.sub(lambda m: f"]({m.group(1)})" if _is_figure(m.group(1), files)
                            else m.group(0), markdown)  # fmt: skip


def _is_figure(path: str, files: Files) -> bool:
    return files.get_file_from_path(path.split("#")[0]) is not None
