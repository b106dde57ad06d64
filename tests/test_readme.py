"""The README's Python examples run as written."""

import re
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_readme_example_runs(code, tmp_path, monkeypatch, maps_dir):
    if "ngspice" in code and shutil.which("ngspice") is None:
        pytest.skip("ngspice is not installed")
    # paths in the README are relative to the repository root; outputs go to tmp_path
    code = code.replace("../shared/maps", str(maps_dir))
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    import matplotlib.pyplot as plt

    plt.close("all")


def test_readme_has_the_two_quick_start_commands():
    text = (ROOT / "README.md").read_text()
    quick = text.split("## Quick start", 1)[1].split("##", 1)[0]
    commands = [ln for ln in re.findall(r"```bash\n(.*?)```", quick, flags=re.S)[0].splitlines()
                if ln.strip() and not ln.startswith("#")]
    assert len(commands) == 2
    assert "resistgrid demo" in commands[0]
    ci = (ROOT / ".ci" / "run").read_text()
    test_command = commands[1].rsplit("&&", 1)[1].strip()
    assert test_command in ci
