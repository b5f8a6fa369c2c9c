"""Every benchmark script's imports resolve (checked without running the script, most of which
start their study at import): a renamed helper shows here, not in a later study."""
import ast
import importlib
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
OLD_CODE = {"refactor_equivalence.py"}  # half of it imports an older checkout's modules


@pytest.mark.parametrize("script", sorted(p.name for p in BENCHMARKS.glob("*.py") if p.name not in OLD_CODE))
def test_a_benchmark_scripts_imports_resolve(script, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    for node in ast.walk(ast.parse((BENCHMARKS / script).read_text(), script)):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module != "__future__":
            module = importlib.import_module(node.module)
            missing = [a.name for a in node.names if not hasattr(module, a.name)
                       and importlib.util.find_spec(f"{node.module}.{a.name}") is None]
            assert not missing, f"benchmarks/{script}, line {node.lineno}: {node.module} has no {missing}"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                importlib.import_module(alias.name)
