"""docs/python_tutorial.md runs: its Python code blocks are executed in order, in one
namespace, in a scratch folder, and the plots it promises are written."""

import re

from conftest import REPO

TUTORIAL = REPO / "docs" / "python_tutorial.md"


def code_blocks(text: str) -> list:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_the_tutorial_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    blocks = code_blocks(TUTORIAL.read_text())
    assert len(blocks) >= 8
    namespace = {"__name__": "tutorial"}
    for k, block in enumerate(blocks):
        exec(compile(block, f"{TUTORIAL.name} block {k + 1}", "exec"), namespace)
    for name in ("before.png", "after.png", "ddv_actuator_improved.ron", "report/index.html"):
        assert (tmp_path / name).exists(), name
