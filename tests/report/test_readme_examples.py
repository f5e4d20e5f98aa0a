"""The README's Python examples run from the repository root and print what their comments say.

A ```python block whose last line is ``print(...)  # <number>...`` promises that number: the block is
run in a fresh interpreter (cwd = the repository root, one torch thread) and its last output line
must be that number. Blocks without such a comment only have to run.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.M | re.S)
PROMISE = re.compile(r"print\(.*\)\s*#\s*(-?\d[\d.]*)")


def examples(md: str) -> list[tuple[str, str | None]]:
    """(code, promised output or None) for every ```python block of ``md``."""
    out = []
    for code in BLOCK.findall(md):
        last = code.rstrip("\n").splitlines()[-1]
        m = PROMISE.search(last)
        out.append((code, m.group(1).rstrip(".") if m else None))
    return out


def test_examples_finds_blocks_and_their_promised_output():
    md = "x\n```python\nprint(1 + 1)  # 2, as arithmetic says\n```\n```bash\necho\n```\n```python\nimport os\n```\n"
    assert examples(md) == [("print(1 + 1)  # 2, as arithmetic says\n", "2"), ("import os\n", None)]


@pytest.mark.timeout(300)
@pytest.mark.parametrize("code,promised", [pytest.param(c, p, id=f"block{i}")
                                           for i, (c, p) in enumerate(examples((ROOT / "README.md").read_text()))])
def test_readme_python_example_runs_and_prints_its_comment(code, promised):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    if promised is not None:
        assert proc.stdout.strip().splitlines()[-1] == promised
