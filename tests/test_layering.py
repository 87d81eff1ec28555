"""The package layers and the one direction of their dependencies, checked on the source.

Layers, lowest first (docs/ARCHITECTURE.md):

- ``swarm.errors``            exceptions, imports nothing of the project;
- ``swarm.control``           control mathematics: pure, no I/O, no clock, no Zenoh;
- ``swarm.config``            scenario files and camera set-ups, built on ``control``;
- ``swarm.net``               the wire (keys, schemas, clock, Zenoh sessions);
- ``swarm.ops``               router, launcher, compose, wire monitor, recording;
- ``agents``, ``simulator``, ``dashboards``: the plugins, found through entry points.

Mutation killed: adding ``import zenoh`` (or ``from swarm.net import keys``) to any module
of ``swarm/control`` fails ``test_control_is_pure``; ``from simulator import physics`` in
any ``swarm`` module fails ``test_swarm_imports_no_plugin``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# What each layer may import from the project (besides itself and the standard library).
ALLOWED = {
    "swarm.control": {"swarm.errors"},
    "swarm.config": {"swarm.errors", "swarm.control"},
    "swarm.net": {"swarm.errors", "swarm.control", "swarm.config"},
    "swarm.ops": {"swarm.errors", "swarm.control", "swarm.config", "swarm.net"},
}
# Third-party packages that mean I/O, a process or a screen: never in the pure core.
IMPURE = {"zenoh", "cv2", "rich", "yaml", "msgpack", "socket", "subprocess", "threading",
          "asyncio", "signal", "time"}
PROJECT = ("swarm", "agents", "simulator", "dashboards")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) for every import in a file, nested ones included."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _module_name(path).split(".")[: -node.level]
                mod = ".".join([*base, node.module] if node.module else base)
            else:
                mod = node.module or ""
            out.append((node.lineno, mod))
            # `from swarm import keys` imports the submodule swarm.keys
            if mod.split(".")[0] in PROJECT:
                out += [(node.lineno, f"{mod}.{a.name}") for a in node.names]
    return out


def _layer(module: str) -> str | None:
    for layer in ALLOWED:
        if module == layer or module.startswith(layer + "."):
            return layer
    return None


def _files(package: str) -> list[Path]:
    return sorted((ROOT / package.replace(".", "/")).rglob("*.py"))


@pytest.mark.parametrize("layer", list(ALLOWED))
def test_layers_import_only_below(layer: str) -> None:
    bad = []
    for path in _files(layer):
        for line, mod in _imports(path):
            if not mod.startswith(PROJECT) or mod == "swarm":
                continue
            target = "swarm.errors" if mod.startswith("swarm.errors") else (
                _layer(mod) or mod.split(".")[0])
            if target in (layer, "swarm.errors") or target in ALLOWED[layer]:
                continue
            bad.append(f"{path.relative_to(ROOT)}:{line} imports {mod}")
    assert not bad, "layering broken:\n" + "\n".join(bad)


def test_control_is_pure() -> None:
    bad = [f"{p.relative_to(ROOT)}:{line} imports {mod}"
           for p in _files("swarm.control") for line, mod in _imports(p)
           if mod.split(".")[0] in IMPURE]
    assert not bad, "swarm.control must stay pure:\n" + "\n".join(bad)


def test_swarm_imports_no_plugin() -> None:
    bad = [f"{p.relative_to(ROOT)}:{line} imports {mod}"
           for p in _files("swarm") for line, mod in _imports(p)
           if mod.split(".")[0] in ("agents", "simulator", "dashboards")]
    assert not bad, "swarm must not import its plugins:\n" + "\n".join(bad)


def test_no_flat_modules_left() -> None:
    """Only the CLI entry and the shared errors sit at the top of ``swarm``."""
    top = sorted(p.name for p in (ROOT / "swarm").glob("*.py"))
    assert top == ["__init__.py", "__main__.py", "cli.py", "errors.py"], top


def test_checker_sees_a_violation(tmp_path: Path) -> None:
    """The checker itself bites: an impure import in a control-like file is found."""
    f = tmp_path / "bad.py"
    f.write_text("import zenoh\nfrom swarm.net import keys\n", encoding="utf-8")
    mods = [m for _, m in _imports(f)]
    assert "zenoh" in mods and "swarm.net.keys" in mods
