"""The shape of the code that runs a swarm: no function longer than 60 lines in
``swarm/ops/``, ``swarm/control/controller.py`` and the process shells.

The process shells are those of docs/ARCHITECTURE.md's table ("process shell" column):
``agents/*.py`` (robot, leader, steering console), the robot link's drivers and fake
firmware (``agents/drivers/link.py``, ``agents/drivers/firmware.py``), the simulator's
nodes (``simulator/*_node.py``), the video sources and the calibration command
(``simulator/capture.py``, ``simulator/mjpeg.py``, ``simulator/calibrate_cmd.py``), the
shells' common run loop (``swarm/net/node.py``), the command line (``swarm/cli.py``) and
the figures (``dashboards/report.py``) and the dashboard's shells (``dashboards/live.py``,
``dashboards/bridge.py``).
A function's length runs from its ``def`` line to its last line, docstring included; a
nested function counts inside its parent and on its own.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MAX_LINES = 60

CHECKED = (
    "swarm/ops/*.py",
    "swarm/control/controller.py",
    "agents/*.py",
    "agents/drivers/link.py",
    "agents/drivers/firmware.py",
    "simulator/*_node.py",
    "simulator/capture.py",
    "simulator/mjpeg.py",
    "simulator/calibrate_cmd.py",
    "swarm/net/node.py",
    "swarm/cli.py",
    "dashboards/report.py",
    "dashboards/live.py",
    "dashboards/bridge.py",
)


def long_functions(paths: list[Path], root: Path = ROOT,
                   limit: int = MAX_LINES) -> list[str]:
    """``"file:function:length"`` for every function (or method, qualified by its class)
    of ``paths`` longer than ``limit`` lines."""
    out = []
    for path in paths:
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node, qualname in _functions(tree):
            length = (node.end_lineno or node.lineno) - node.lineno + 1
            if length > limit:
                out.append(f"{path.relative_to(root)}:{qualname}:{length}")
    return out


def _functions(tree: ast.AST, prefix: str = ""
               ) -> list[tuple[ast.FunctionDef | ast.AsyncFunctionDef, str]]:
    found: list[tuple[ast.FunctionDef | ast.AsyncFunctionDef, str]] = []
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            found.append((node, prefix + node.name))
            found += _functions(node, f"{prefix}{node.name}.")
        elif isinstance(node, ast.ClassDef):
            found += _functions(node, f"{prefix}{node.name}.")
        else:
            found += _functions(node, prefix)
    return found


def _checked() -> list[Path]:
    paths = sorted({p for pattern in CHECKED for p in ROOT.glob(pattern)})
    for pattern in CHECKED:     # a renamed shell must not silently leave the check
        assert any(ROOT.glob(pattern)), f"{pattern}: no such file (update CHECKED)"
    return paths


def test_no_function_over_60_lines_in_ops_controller_and_shells() -> None:
    """Every function of the checked files is at most 60 lines. Mutation killed: a
    function grown past 60 lines (e.g. recording.record's subscription inlined again)."""
    too_long = long_functions(_checked())
    assert too_long == [], ("functions over 60 lines (split them by concern): "
                            + ", ".join(too_long))


def test_a_61_line_function_is_named_with_its_file_and_length(tmp_path: Path) -> None:
    """The check itself: a 61-line method is reported as ``file:Class.name:61``, a
    60-line function and a nested one inside it are not. Mutation killed: a checker
    that counts from the first body line, skips methods or nested functions, or
    reports nothing."""
    def body(n: int) -> str:       # a def line and n - 1 lines of body
        return "".join(f"        x{i} = {i}\n" for i in range(n - 1))

    src = ("class Shell:\n    def tick(self) -> None:\n" + body(61)
           + "\n\ndef fine() -> None:\n    def inner() -> None:\n        pass\n"
           + "".join(f"    y{i} = {i}\n" for i in range(57)))
    mod = tmp_path / "pkg" / "shell.py"
    mod.parent.mkdir()
    mod.write_text(src)
    assert long_functions([mod], root=tmp_path) == ["pkg/shell.py:Shell.tick:61"]
    assert long_functions([mod], root=tmp_path, limit=59) == [
        "pkg/shell.py:Shell.tick:61", "pkg/shell.py:fine:60"]
