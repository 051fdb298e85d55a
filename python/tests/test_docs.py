"""Every Python block of docs/python.md, README.md and python/README.md, run as written, in doc order, in a
fresh folder laid out like the checkout (scenes/ and docs/ linked in)."""

import os
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAGES = ["docs/python.md", "README.md", "python/README.md"]


def blocks(page):
    text = (ROOT / page).read_text()
    for m in re.finditer(r"^```python\n(.*?)^```", text, re.S | re.M):
        line = text[: m.start()].count("\n") + 1
        yield pytest.param(m.group(1), id=f"{page}:{line}")


@pytest.fixture(scope="module")
def checkout(tmp_path_factory):
    d = tmp_path_factory.mktemp("checkout")
    for name in ("scenes", "docs"):
        (d / name).symlink_to(ROOT / name)
    return d


@pytest.mark.parametrize("code", [b for p in PAGES for b in blocks(p)])
def test_block_runs_as_written(code, checkout, monkeypatch):
    monkeypatch.chdir(checkout)
    exec(compile(code, "<doc>", "exec"), {"__name__": "__doc__"})


def test_every_page_has_blocks():
    for p in PAGES:
        assert list(blocks(p)), p
