"""The examples of docs/python.md marked `<!-- doc-test -->` run as written (in a
folder holding a copy of scenes/plane), so the guide cannot drift from the module."""

import os
import re
import shutil
from pathlib import Path

import pytest

from conftest import REPO

DOC = REPO / "docs" / "python.md"
BLOCKS = re.findall(r"<!-- doc-test -->\n```python\n(.*?)```", DOC.read_text(), re.S)


def test_the_guide_has_tested_examples():
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize("code", BLOCKS, ids=[f"example{i}" for i in range(len(BLOCKS))])
def test_example_runs(code: str, tmp_path: Path, capsys):
    shutil.copytree(REPO / "scenes" / "plane", tmp_path / "scenes" / "plane")
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        exec(compile(code, str(DOC), "exec"), {"__name__": "__doc_example__"})
    finally:
        os.chdir(cwd)
    assert capsys.readouterr().out.strip()
