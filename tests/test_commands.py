"""Every command the README and docs/cli.md show runs as written and exits 0.

The commands are read from the documents' shell blocks (a ``\\`` continues a line, ``#``
starts a comment; a synopsis with placeholders such as ``CONFIG`` is not a command), and run
in order, each document in a fresh copy of ``configs/``, after ``make run``'s own command
(the README's ``outputs/default``).  A command whose flags, defaults or outputs drift from
what the document says fails here.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RODSIM = Path(sys.executable).parent / "rodsim"
MAKE_RUN = ".venv/bin/rodsim run configs/default.yaml -o outputs/default"


def commands(text: str) -> list[str]:
    """The rodsim commands of a markdown document's shell blocks, in order."""
    out, inside, lang, buf = [], False, "", []
    for line in text.splitlines():
        if line.startswith("```"):
            if inside and lang in ("sh", "bash", "console", ""):
                joined = re.sub(r"\s*\\\n\s*", " ", "\n".join(buf))
                for cmd in joined.splitlines():
                    cmd = re.split(r"\s+#", cmd.strip())[0].strip()
                    synopsis = re.search(r"\b[A-Z]{3,}\b", cmd)
                    if cmd.startswith((".venv/bin/rodsim ", "rodsim ")) and not synopsis:
                        out.append(cmd)
            inside, lang, buf = not inside, line[3:].strip(), []
            continue
        if inside:
            buf.append(line)
    return out


def test_the_reader_finds_the_commands():
    text = (
        "```sh\n.venv/bin/rodsim run a.yaml \\\n    x=1   # note\nrodsim sweep CONFIG AXIS\n```\n"
    )
    text += "```python\nrodsim.run('a')\n```\n```\nrodsim show b.yaml\n```\n"
    assert commands(text) == [".venv/bin/rodsim run a.yaml x=1", "rodsim show b.yaml"]


@pytest.mark.parametrize("doc", ["README.md", "docs/cli.md"])
def test_every_command_of_the_document_runs(doc, tmp_path):
    pytest.importorskip("matplotlib")
    found = commands((ROOT / doc).read_text())
    assert len(found) >= 5, found
    shutil.copytree(ROOT / "configs", tmp_path / "configs")
    for cmd in [MAKE_RUN, *found]:
        line = re.sub(r"^(\.venv/bin/)?rodsim ", f"{RODSIM} ", cmd)
        res = subprocess.run(line, shell=True, cwd=tmp_path, capture_output=True, text=True)
        assert res.returncode == 0, f"{doc}: {cmd}\n{res.stderr[-2000:]}"
        assert "Traceback" not in res.stderr, f"{doc}: {cmd}\n{res.stderr[-2000:]}"
