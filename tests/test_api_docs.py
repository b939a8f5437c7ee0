"""docs/api.md's examples run as written, the public API resolves, and the notebooks use only
it (issue 22)."""

import ast
import importlib
import json
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PUBLIC = (
    "drake_place",
    "drake_place.perception",
    "drake_place.candidates",
    "drake_place.features",
    "drake_place.scoring",
    "drake_place.learning",
    "drake_place.visualization",
    "station",
    "optimization",
)


def _Examples() -> list[str]:
    text = (REPO / "docs" / "api.md").read_text()
    return re.findall(r"```python\n(.*?)```", text, re.S)


@pytest.mark.parametrize("index", range(len(_Examples())))
def test_the_api_examples_run(index, capsys):
    exec(compile(_Examples()[index], f"docs/api.md example {index + 1}", "exec"), {})
    assert capsys.readouterr().out.strip()


@pytest.mark.parametrize("package", PUBLIC)
def test_every_public_name_resolves(package):
    module = importlib.import_module(package)
    assert module.__all__
    for name in module.__all__:
        assert getattr(module, name) is not None, f"{package}.{name}"


def _NotebookImports(path: Path) -> list[tuple[str, list[str]]]:
    notebook = json.loads(path.read_text())
    source = "\n".join("".join(c["source"]) for c in notebook["cells"] if c["cell_type"] == "code")
    imports = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            imports.append((node.module, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            imports += [(a.name, []) for a in node.names]
    return imports


@pytest.mark.parametrize("path", sorted((REPO / "notebooks").glob("*.ipynb")), ids=lambda p: p.name)
def test_the_notebooks_use_only_the_public_api(path):
    ours = ("drake_place", "station", "optimization")
    for module, names in _NotebookImports(path):
        if module.split(".")[0] not in ours:
            continue
        assert module in PUBLIC, f"{path.name} imports from {module}"
        exported = importlib.import_module(module).__all__
        assert set(names) <= set(exported), f"{path.name}: {set(names) - set(exported)}"
