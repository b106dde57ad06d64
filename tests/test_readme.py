"""The Python examples of the README and of the guide's pages run as written."""

import re
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: The README and every Markdown page of the documentation (its build folder aside).
PAGES = [ROOT / "README.md"] + sorted(
    p for p in DOCS.rglob("*.md") if "_build" not in p.relative_to(DOCS).parts
)


def _blocks():
    for page in PAGES:
        name = page.relative_to(ROOT).as_posix()
        found = re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S)
        for i, code in enumerate(found):
            yield pytest.param(name, code, id=f"{name}:block{i}")


@pytest.mark.parametrize(("page", "code"), list(_blocks()))
def test_example_runs(page, code, tmp_path, monkeypatch, maps_dir):
    if "ngspice" in code and shutil.which("ngspice") is None:
        pytest.skip("ngspice is not installed")
    if "petsc" in code:  # the optional extra, which .ci/run installs
        pytest.importorskip("petsc4py.PETSc",
                            reason="petsc4py is not installed (the optional [petsc] extra)")
    # paths in the examples are relative to the repository root; outputs go to tmp_path
    code = code.replace("../shared/maps", str(maps_dir))
    monkeypatch.chdir(tmp_path)
    exec(compile(code, page, "exec"), {})
    import matplotlib.pyplot as plt

    plt.close("all")


def test_the_guide_has_examples():
    pages = {param.values[0] for param in _blocks()}
    assert "README.md" in pages
    assert {"docs/planning.md", "docs/spice.md"} <= pages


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


def test_readme_links_point_at_pages_that_exist():
    text = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text)
    assert any(link.startswith("docs/") for link in links)
    for link in links:
        if "://" not in link:
            assert (ROOT / link).exists(), link
