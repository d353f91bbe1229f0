"""The worked example of docs/writing-a-domain.md, built from the page's own code blocks.

The page tells a reader to put the Python blocks of its worked-example section, in order,
in ``my_plugins/lights.py``; :func:`write_plugin` does exactly that, so the tests that use
it run the code the page shows, registered the way the page says.
"""

from __future__ import annotations

import re
import shlex
import sys
from pathlib import Path
from types import ModuleType

from apl.registry import Registry

GUIDE = Path(__file__).resolve().parent.parent / "docs" / "writing-a-domain.md"
#: the section whose Python blocks are the plugin file
WORKED_EXAMPLE = "The worked example: Lights"
#: the plugin folder and file the page names
FOLDER, FILE = "my_plugins", "lights.py"


def section(title: str) -> str:
    """The text of the page's ``## title`` section, up to the next ``## `` heading."""
    text = GUIDE.read_text()
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start : end if end >= 0 else len(text)]


def code_blocks(text: str, language: str) -> list[str]:
    """The fenced ``language`` blocks of ``text``, in order, indentation removed."""
    blocks = re.findall(rf"^( *)```{language}\n(.*?)^\1```", text, flags=re.M | re.S)
    return [
        "".join(line[len(indent) :] for line in body.splitlines(True)) for indent, body in blocks
    ]


def commands(text: str) -> list[list[str]]:
    """The arguments of each ``$ apl ...`` line of the console blocks of ``text``."""
    lines = [line for block in code_blocks(text, "console") for line in block.splitlines()]
    return [shlex.split(line)[2:] for line in lines if line.startswith("$ apl ")]


def write_plugin(root: Path) -> Path:
    """``root/my_plugins/lights.py``, the worked example's blocks joined; the folder."""
    folder = root / FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    (folder / FILE).write_text("\n\n".join(code_blocks(section(WORKED_EXAMPLE), "python")))
    return folder


def load_module(folder: Path) -> ModuleType:
    """The module the registry made of the plugin file, with the page's names in it."""
    lights = Registry.discover(plugin_dirs=[folder], use_env=False).load("domains", "lights")
    return sys.modules[lights.__module__]
