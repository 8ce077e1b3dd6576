"""The layout's import contract: each dependency stays behind the stage that owns it.

* python-can (``can``) is imported only in ``edge/sources/`` (frame I/O) and by the tools that make
  and send frames (the simulator writes logs, the benchmarks feed buses);
* zenoh only on the publishing and receiving sides (``edge/publish/``, ``edge/wayside/``), the
  commands that open sessions, and the benchmarks;
* the numerical core (``edge/estimate/``, ``edge/assess/``, and ``edge/kernels/``, the compiled
  kernels' loader) imports only the standard library, numpy, scipy and the project's own records,
  configuration, errors and start-up cache folder (``edge/cachefolder.py``, itself held to these
  rules); the one exception is the look-up's own file format (YAML) in
  ``edge/assess/calibration.py``.

Imports inside functions count too (a lazy import is still a dependency).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

EDGE = Path(__file__).resolve().parents[1] / "edge"

RULES: list[tuple[str, tuple[str, ...]]] = [
    # (top-level module, the folders/files of edge/ allowed to import it)
    ("can", ("sources", "sim", "bench")),
    ("zenoh", ("publish", "wayside", "commands", "bench")),
]
# kernels: the compiled kernels' loader (stdlib + numpy); cachefolder: the design cache's folder (stdlib)
CORE = ("estimate", "assess", "kernels", "cachefolder")
CORE_ALLOWED_THIRD_PARTY = {"numpy", "scipy"}
CORE_FILE_FORMATS = {"assess/calibration.py": {"yaml"}}  # the look-up file's reader and writer
CORE_ALLOWED_PROJECT = (
    "edge.estimate",
    "edge.assess",
    "edge.kernels",
    "edge.config",
    "edge.errors",
    "edge.records",
    "edge.cachefolder",
)


def imports_of(path: Path, edge: Path = EDGE) -> list[tuple[int, str]]:
    """(line, dotted module) for every import statement in one file, relative ones resolved."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = ".".join(path.relative_to(edge.parent).with_suffix("").parts[:-1])
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.append((node.lineno, module))
    return found


def violations(edge: Path = EDGE) -> list[str]:
    """Every import that breaks the contract, as 'file:line: reason'."""
    out = []
    for path in sorted(edge.rglob("*.py")):
        rel = path.relative_to(edge)
        stage = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        for line, module in imports_of(path, edge):
            top = module.split(".")[0]
            for name, allowed in RULES:
                if top == name and stage not in allowed:
                    out.append(f"edge/{rel}:{line}: imports {module!r}; only {', '.join(allowed)} may")
            if stage in CORE:
                project = top == "edge"
                if project and not module.startswith(CORE_ALLOWED_PROJECT):
                    out.append(f"edge/{rel}:{line}: numerical core imports {module!r}")
                allowed = CORE_ALLOWED_THIRD_PARTY | CORE_FILE_FORMATS.get(rel.as_posix(), set())
                if not project and top not in sys.stdlib_module_names and top not in allowed:
                    out.append(f"edge/{rel}:{line}: numerical core imports third-party {module!r}")
    return out


def test_the_tree_keeps_the_import_contract() -> None:
    assert violations() == []


def test_the_contract_catches_a_violation(tmp_path: Path) -> None:
    """The checker itself: python-can in decode, zenoh in the core, a CAN-aware core all fail."""
    edge = tmp_path / "edge"
    for folder, body in {
        "decode": "import can\n",
        "estimate": "def f():\n    import zenoh\n",
        "assess": "from edge.sources.bus import open_bus\nimport pandas\n",
        "sources": "import can\n",
    }.items():
        (edge / folder).mkdir(parents=True)
        (edge / folder / "m.py").write_text(body)
    found = violations(edge)
    assert any("edge/decode/m.py:1: imports 'can'" in v for v in found)
    assert any("edge/estimate/m.py:2: imports 'zenoh'" in v for v in found)
    assert any("numerical core imports 'edge.sources.bus'" in v for v in found)
    assert any("third-party 'pandas'" in v for v in found)
    assert not any("edge/sources/" in v for v in found)
    assert len(found) == 5  # zenoh in the core breaks two rules
