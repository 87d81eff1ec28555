"""Rendering of the live dashboard with rich: pure, from a :class:`DashboardModel`.

:func:`render` returns one rich renderable (a :class:`Frame` of styled ``Text`` lines)
exactly ``height`` lines tall and ``width`` columns wide (80 × 24 and up; the map grows
with the window, the robot table gains columns, the alerts get more lines)::

    header: namespace, scenario, simulation time, processes alive, contacts
    ┌ map of the pool ───────────────┐ ╭ wire ─────────────────────────╮
    │   ·  ·  1        +             │ │ class   msgs/s   B/s ...      │
    │        +  2      O             │ │ ...                           │
    └ 1 cruise 1 avoid +desired ...  ┘ ╰───────────────────────────────╯
    id mode   ev  upd  red  err m ...   (one row per robot, then the leader)
    alerts: ...

Map symbols: a robot is drawn as its id, green in cruise mode, yellow in avoidance,
red when its liveliness token is gone; the virtual leader's id in magenta; ``+`` the
desired positions; ``O`` obstacles; ``·`` recent trails; the box-drawing border is the
tank's walls (dim when there is no tank: then it is only the bounds seen). North (+y)
is up; a character cell is taken as twice as tall as wide.

Notes
-----
The layout is a fixed grid of fixed-width ``Text`` lines rather than ``rich.table``
/ ``rich.layout``: measured on the development machine (2 cores, loaded by the swarm
itself), a frame with rich Tables and a Panel took 40-60 ms to render (the 3 × 14
cell robot table alone 27 ms), this one takes a few ms. At 10 frames/s that is the
difference between a quarter of a core and a few percent, taken from the robots.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from rich.console import Console, ConsoleOptions, RenderResult
from rich.measure import Measurement
from rich.segment import Segment
from rich.text import Text

from dashboards.model import DashboardModel, RobotView
from swarm.net.keys import DATA_CLASSES

__all__ = [
    "MIN_HEIGHT",
    "MIN_WIDTH",
    "Frame",
    "draw_map",
    "header_line",
    "render",
    "robot_table",
    "wire_panel",
]

MIN_WIDTH = 40    # columns below which the layout is not shrunk further
MIN_HEIGHT = 12   # lines
CELL_ASPECT = 2.0  # a character cell is about twice as tall as wide

STYLE_CRUISE = "bold green"
STYLE_AVOID = "bold yellow"
STYLE_LOST = "bold red"
STYLE_UNKNOWN = "bold white"
STYLE_LEADER = "bold magenta"
STYLE_DESIRED = "bold cyan"
STYLE_OBSTACLE = "bold red"
STYLE_TRAIL = "grey50"
STYLE_WALL = "bold blue"
STYLE_BOUNDS = "grey42"
_LEVEL_STYLE = {"error": "bold red", "warn": "yellow", "info": "cyan"}

_WIRE_MIN_W = 34  # columns of the wire panel at 80 columns
_MAP_MIN_W = 16
_NONE = "–"
_PER_ROBOT = DATA_CLASSES[:4]  # state cmd telemetry camera: the classes keyed by robot


def _mode_style(v: RobotView, model: DashboardModel | None = None) -> str:
    if model is not None and model.failure(v) is not None:
        return STYLE_LOST
    if v.ended:
        return STYLE_UNKNOWN
    if v.alive is False:
        return STYLE_LOST
    if v.role == "leader":
        return STYLE_LEADER
    if v.mode == 1:
        return STYLE_AVOID
    if v.mode == 0:
        return STYLE_CRUISE
    return STYLE_UNKNOWN


def _mode_name(v: RobotView, model: DashboardModel | None = None) -> str:
    if model is not None and model.failure(v) is not None:
        return "FAIL"
    if v.ended:
        return "done"
    if v.alive is False:
        return "lost"
    if v.role == "leader":
        return "leader"
    return {0: "cruise", 1: "avoid"}.get(v.mode, _NONE) if v.mode is not None else _NONE


# ---------------------------------------------------------------------------
# map
# ---------------------------------------------------------------------------

class _Grid:
    """Characters and styles of a W × H map interior."""

    def __init__(self, w: int, h: int, x0: float, y0: float, x1: float, y1: float) -> None:
        self.w, self.h = w, h
        self.x0, self.y0, self.x1, self.y1 = x0, y0, x1, y1
        self.chars = [[" "] * w for _ in range(h)]
        self.styles: list[list[str]] = [[""] * w for _ in range(h)]

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of a point, clamped to the interior."""
        c = int((x - self.x0) / (self.x1 - self.x0) * self.w) if math.isfinite(x) else 0
        r = int((self.y1 - y) / (self.y1 - self.y0) * self.h) if math.isfinite(y) else 0
        return min(max(r, 0), self.h - 1), min(max(c, 0), self.w - 1)

    def center(self, r: int, c: int) -> tuple[float, float]:
        """Centre (x, y), m, of a cell."""
        return (self.x0 + (c + 0.5) / self.w * (self.x1 - self.x0),
                self.y1 - (r + 0.5) / self.h * (self.y1 - self.y0))

    def put(self, r: int, c: int, ch: str, style: str) -> None:
        self.chars[r][c] = ch
        self.styles[r][c] = style

    def label(self, x: float, y: float, text: str, style: str) -> None:
        r, c = self.cell(x, y)
        c = max(0, min(c, self.w - len(text)))
        for k, ch in enumerate(text[: self.w]):
            self.put(r, c + k, ch, style)

    def fill(self, inside: Callable[[float, float], bool], lo: tuple[float, float],
             hi: tuple[float, float], ch: str, style: str) -> None:
        """Every cell of the box ``lo..hi`` (m) whose centre is ``inside``, and the cell
        of the box's centre in any case."""
        r1, c0 = self.cell(lo[0], lo[1])
        r0, c1 = self.cell(hi[0], hi[1])
        for r in range(r0, r1 + 1):
            for c in range(c0, c1 + 1):
                if inside(*self.center(r, c)):
                    self.put(r, c, ch, style)
        self.put(*self.cell(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])), ch, style)

    def lines(self) -> list[Text]:
        out = []
        for chars, styles in zip(self.chars, self.styles):
            t = Text(no_wrap=True, overflow="crop", end="")
            run_start = 0
            for c in range(1, self.w + 1):
                if c == self.w or styles[c] != styles[run_start]:
                    t.append("".join(chars[run_start:c]), styles[run_start] or None)
                    run_start = c
            out.append(t)
        return out


def _map_size(dx: float, dy: float, max_w: int, max_h: int) -> tuple[int, int]:
    """Interior (cols, rows) of a ``dx × dy`` m map inside ``max_w × max_h`` cells, with
    square metres (a row is CELL_ASPECT columns tall)."""
    k = min(max_w / dx, CELL_ASPECT * max_h / dy)   # columns per metre
    w = max(4, min(max_w, int(round(dx * k))))
    h = max(2, min(max_h, int(round(dy * k / CELL_ASPECT))))
    return w, h


def _border(left: str, fill: str, right: str, width: int,
            groups: Sequence[Sequence[tuple[str, str]]], style: str) -> Text:
    """``left fill group fill group ... fill right``, ``width`` columns; a group is
    pieces ``(text, style)`` kept together; groups that do not fit are left out."""
    t = Text(no_wrap=True, end="")
    t.append(left + fill, style=style)
    room = width - 3
    for group in groups:
        n = sum(len(text) for text, _ in group)
        if n + 1 > room:
            break
        for text, pstyle in group:
            t.append(text, pstyle or style)
        t.append(fill, style)
        room -= n + 1
    t.append(fill * max(0, width - 1 - t.cell_len), style)
    t.append(right, style)
    return t


def _in_circle(cx: float, cy: float, r: float) -> Callable[[float, float], bool]:
    """Inside the horizontal section of a sphere (its full radius: the robots swim at
    its depth in the planar scenarios)."""
    rr = r * r
    return lambda x, y: (x - cx) ** 2 + (y - cy) ** 2 <= rr


def _in_box(x0: float, y0: float, x1: float, y1: float) -> Callable[[float, float], bool]:
    return lambda x, y: x0 <= x <= x1 and y0 <= y <= y1


def draw_map(model: DashboardModel, max_w: int, max_h: int) -> list[Text]:
    """The top-down map (x right, y up), border included, in at most max_w × max_h cells.

    Returns the lines (``Text``); the map keeps the pool's proportions, so it may be
    narrower or shorter than the room given.
    """
    (x0, y0), (x1, y1), is_tank = model.bounds()
    dx, dy = max(x1 - x0, 1e-6), max(y1 - y0, 1e-6)
    w, h = _map_size(dx, dy, max(4, max_w - 2), max(2, max_h - 2))
    g = _Grid(w, h, x0, y0, x1, y1)
    t = model.t
    rows = model.robot_rows()
    # trails, then desired positions, obstacles, robots: later ones draw over
    for v in rows:
        for x, y in v.trail:
            g.put(*g.cell(x, y), "·", STYLE_TRAIL)
    for v in rows:
        d = model.desired(v)
        if d is not None:
            g.put(*g.cell(d[0], d[1]), "+", STYLE_DESIRED)
    sc = model.scenario
    if sc is not None:
        for ob in sc.obstacles:
            center = getattr(ob, "center", None)
            radius = getattr(ob, "radius", None)
            lo, hi = getattr(ob, "lo", None), getattr(ob, "hi", None)
            if center is not None and radius is not None:
                cx, cy = center[0], center[1]
                g.fill(_in_circle(cx, cy, radius), (cx - radius, cy - radius),
                       (cx + radius, cy + radius), "O", STYLE_OBSTACLE)
            elif lo is not None and hi is not None:
                g.fill(_in_box(lo[0], lo[1], hi[0], hi[1]), (lo[0], lo[1]), (hi[0], hi[1]),
                       "O", STYLE_OBSTACLE)
    for v in sorted(rows, key=lambda v: v.role != "leader"):   # robots over the leader
        p = v.position(t)
        if p is not None:
            g.label(p[0], p[1], str(v.id), _mode_style(v, model))
    frame = STYLE_WALL if is_tank else STYLE_BOUNDS
    name = sc.name if sc is not None else (model.ns or "swarm")
    what = "tank" if is_tank else "bounds seen"
    scale = w / dx
    top = _border("┌", "─", "┐", w + 2, [
        [(f" {name} ", "bold")], [(f" {what} {dx:.1f}×{dy:.1f} m ", "")],
        [(f" 1 m = {scale:.0f} col ", "")]], frame)
    bottom = _border("└", "─", "┘", w + 2, [
        [(" ", ""), ("1", STYLE_CRUISE), (" cruise ", "")],
        [(" ", ""), ("1", STYLE_AVOID), (" avoid ", "")],
        [(" ", ""), ("+", STYLE_DESIRED), (" desired ", "")],
        [(" ", ""), ("O", STYLE_OBSTACLE), (" obstacle ", "")],
        [(" ", ""), ("·", STYLE_TRAIL), (" trail ", "")]], frame)
    out = [top]
    for line in g.lines():
        row = Text(no_wrap=True, end="")
        row.append("│", style=frame)
        row.append_text(line)
        row.append("│", style=frame)
        out.append(row)
    out.append(bottom)
    return out


# ---------------------------------------------------------------------------
# the frame and fixed-width cells
# ---------------------------------------------------------------------------

class Frame:
    """A block of pre-laid ``Text`` lines, rendered as they are (no wrapping).

    Parameters
    ----------
    lines : list of Text
        One per terminal line, each at most ``width`` cells.
    width : int
        Width of the block, cells.
    """

    def __init__(self, lines: list[Text], width: int) -> None:
        self.lines = lines
        self.width = width

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        new_line = Segment.line()
        last = len(self.lines) - 1
        for k, line in enumerate(self.lines):
            yield from line.render(console)
            if k != last:
                yield new_line

    def __rich_measure__(self, console: Console, options: ConsoleOptions) -> Measurement:
        return Measurement(self.width, self.width)

    @property
    def plain(self) -> str:
        """The text of the frame, without styles (tests, text captures)."""
        return "\n".join(line.plain for line in self.lines)


def _fit(t: Text, width: int) -> Text:
    """``t`` cropped (with an ellipsis) or padded to exactly ``width`` cells."""
    if t.cell_len > width:
        t.truncate(width, overflow="ellipsis")
    elif t.cell_len < width:
        t.pad_right(width - t.cell_len)
    return t


def _cell(text: str, width: int, justify: str = "right") -> str:
    if len(text) > width:
        return text[: max(0, width - 1)] + "…"
    return text.rjust(width) if justify == "right" else text.ljust(width)


# ---------------------------------------------------------------------------
# wire panel
# ---------------------------------------------------------------------------

def _si(n: float) -> str:
    """Compact count: 987, 12.3k, 456k, 4.6M."""
    n = float(n)
    if abs(n) < 1000:
        return f"{n:.0f}"
    for unit, div in (("k", 1e3), ("M", 1e6), ("G", 1e9)):
        if abs(n) < 1000 * div or unit == "G":
            v = n / div
            return f"{v:.1f}{unit}" if abs(v) < 100 else f"{v:.0f}{unit}"
    return f"{n:.0f}"   # unreachable


def _boxed(title: str, body: list[Text], width: int, height: int, style: str) -> list[Text]:
    """``body`` in a rounded box of exactly ``width`` × ``height`` cells."""
    inner = width - 4
    top = Text()
    top.append("╭─", style=style)
    top.append(f" {title} ", style="bold")
    top.append("─" * max(0, width - 1 - top.cell_len), style=style)
    top.append("╮", style=style)
    _fit(top, width)
    out = [top]
    rows = body[: max(0, height - 2)]
    rows += [Text("") for _ in range(height - 2 - len(rows))]
    for line in rows:
        row = Text()
        row.append("│ ", style=style)
        row.append_text(_fit(line.copy(), inner))
        row.append(" │", style=style)
        out.append(row)
    out.append(Text("╰" + "─" * (width - 2) + "╯", style=style))
    return out


def wire_panel(model: DashboardModel, width: int, height: int) -> list[Text]:
    """The wire panel, ``width`` × ``height``: per key class msgs/s and bytes/s over the
    sliding window and totals; savings against continuous control; drops here."""
    inner = width - 4
    cols = [("class", 9, "left"), ("msgs/s", 6, "right"), ("B/s", 6, "right"),
            ("msgs", 6, "right")]
    if inner >= 37:
        cols.append(("bytes", 6, "right"))
    body: list[Text] = [Text(" ".join(_cell(h, w, j) for h, w, j in cols),
                             style="bold underline")]
    for klass, (mps, bps) in model.rates().items():
        m, b = model.total(klass)
        vals = [klass, f"{mps:.1f}", _si(bps), _si(m), _si(b)]
        body.append(Text(" ".join(_cell(v, w, j) for v, (_h, w, j) in zip(vals, cols))))
    s = model.savings()
    t = Text("savings vs continuous ")
    if s is None:
        t.append(_NONE, style="bold")
        body.append(t)
    else:
        saving, sent, continuous = s
        t.append(f"{100 * saving:.1f} %", style="bold green" if saving > 0 else "bold red")
        body.append(t)
        body.append(Text(f" state+cmd {sent} / {continuous:.0f} msgs", style="grey62"))
    drops = sum(model.drops.values())
    d = Text("dropped here ")
    d.append(str(drops), style="bold red" if drops else "bold")
    if drops:
        d.append(" (" + ", ".join(f"{k} {n}" for k, n in model.drops.items()) + ")")
    body.append(d)
    if model.robot_wire and height - 2 > len(body) + 2:
        # what each robot (and the leader) put on the wire, as far as room allows
        pcols = [("robot", 8, "left"), ("state", 6, "right"), ("cmd", 6, "right"),
                 ("tel", 6, "right"), ("cam", 6, "right")][: 5 if inner >= 36 else 4]
        body.append(Text(""))
        body.append(Text(" ".join(_cell(h, w, j) for h, w, j in pcols),
                         style="bold underline"))
        for rid in sorted(model.robot_wire):
            per = model.robot_wire[rid]
            name = f"{rid} leader" if rid == model.leader_id else str(rid)
            vals = [name, *(_si(per.msgs(k)) for k in _PER_ROBOT)]
            body.append(Text(" ".join(_cell(v, w, j) for v, (_h, w, j) in zip(vals, pcols))))
    return _boxed(f"wire · last {model.window.window:g} s", body, width, height, "grey50")


# ---------------------------------------------------------------------------
# robot table
# ---------------------------------------------------------------------------

def _f(x: float | None, fmt: str) -> str:
    return _NONE if x is None or not math.isfinite(x) else format(x, fmt)


def _deg(x: float | None, fmt: str = ".1f") -> str:
    return _NONE if x is None else format(math.degrees(x), fmt)


def _i(x: int | None) -> str:
    return _NONE if x is None else str(x)


@dataclass(frozen=True)
class _Col:
    header: str
    width: int
    cell: Callable[[DashboardModel, RobotView], str]
    justify: str = "right"


def _reduction(m: DashboardModel, v: RobotView) -> str:
    r = v.reduction
    return _NONE if r is None else f"{100 * r:.0f}%"


def _since(m: DashboardModel, v: RobotView) -> str:
    s = v.since_event(m.t)
    return _NONE if s is None else f"{s:.1f}s"


def _defl(k: int) -> Callable[[DashboardModel, RobotView], str]:
    def cell(m: DashboardModel, v: RobotView) -> str:
        d = v.deflection
        return _NONE if d is None else _deg(d[k], "+.1f")
    return cell


def _link(k: int) -> Callable[[DashboardModel, RobotView], str]:
    def cell(m: DashboardModel, v: RobotView) -> str:
        if v.link is None:
            return _NONE
        return _deg(v.link[k]) if k < 2 else f"{v.link[2]:.2f}"
    return cell


def _pos(k: int) -> Callable[[DashboardModel, RobotView], str]:
    def cell(m: DashboardModel, v: RobotView) -> str:
        p = v.position(m.t)
        return _NONE if p is None else f"{p[k]:+.2f}"
    return cell


_COLUMNS: tuple[_Col, ...] = (
    _Col("id", 3, lambda m, v: str(v.id)),
    _Col("mode", 6, lambda m, v: _mode_name(v, m), "left"),
    _Col("ev", 4, lambda m, v: _i(v.events)),
    _Col("upd", 4, lambda m, v: _i(v.updates)),
    _Col("red", 4, _reduction),
    _Col("err m", 5, lambda m, v: _f(v.err, ".3f")),
    _Col("α°", 6, _link(0)),
    _Col("β°", 5, _link(1)),
    _Col("d m", 4, _link(2)),
    _Col("Δα°", 5, _defl(0)),
    _Col("last", 5, _since),
    _Col("σ mm", 4, lambda m, v: _f(None if v.kf_std is None else 1000 * v.kf_std, ".1f")),
    _Col("drop", 4, lambda m, v: str(v.dropped) if v.role != "leader" else _NONE),
)
"""Columns every width shows (68 cells)."""

_EXTRA: tuple[_Col, ...] = (
    _Col("Δβ°", 5, _defl(1)),
    _Col("ticks", 6, lambda m, v: _i(v.ticks)),
    _Col("miss", 5, lambda m, v: _i(v.missed_ticks)),
    _Col("cbf/inf", 7, lambda m, v: _NONE if v.safety_interventions is None
         else f"{v.safety_interventions}/{v.safety_infeasible}"),
    _Col("avoid", 5, lambda m, v: _i(v.avoidance_ticks)),
    _Col("st/cmd", 9, lambda m, v: _NONE if v.state_msgs is None
         else f"{v.state_msgs}/{v.cmd_msgs}"),
    _Col("fixes", 5, lambda m, v: str(v.fixes)),
    _Col("x m", 6, _pos(0)),
    _Col("y m", 6, _pos(1)),
)
"""Columns added, in this order, while the width allows."""


def _columns(width: int) -> list[_Col]:
    cols = list(_COLUMNS)
    used = sum(c.width + 1 for c in cols) - 1
    for c in _EXTRA:
        if used + c.width + 1 > width:
            break
        cols.append(c)
        used += c.width + 1
    return cols


def robot_table(model: DashboardModel, width: int, max_rows: int | None = None) -> list[Text]:
    """The per-robot table: a header line, then one line per robot, then the leader.

    Columns: id; mode (cruise / avoid / lost / leader); ev communication events; upd
    parent-state updates; red the reduction so far ``1 − upd / ticks``; err m link
    error; α° β° d m the actual link; Δα° (Δβ°) deflection of the desired link from
    the nominal one; last simulation seconds since the last event; σ mm Kalman
    uncertainty; drop messages the robot dropped; and, wider: ticks, miss (missed
    ticks), cbf/inf (ticks the safety filter changed the command / found no safe one;
    – for a robot whose telemetry is version 1), avoid (ticks in avoidance), st/cmd
    (messages sent), fixes (camera fixes seen here), x m, y m.
    """
    cols = _columns(width)
    head = Text(" ".join(_cell(c.header, c.width, c.justify) for c in cols),
                style="bold underline")
    out = [_fit(head, width)]
    rows = model.robot_rows()
    if max_rows is not None:
        rows = rows[: max(0, max_rows)]
    for v in rows:
        style = _mode_style(v, model)
        line = Text(style="grey62" if v.role == "leader" else "")
        for k, c in enumerate(cols):
            if k:
                line.append(" ")
            text = _cell(c.cell(model, v), c.width, c.justify)
            line.append(text, style=style if k < 2 else None)
        out.append(_fit(line, width))
    return out


# ---------------------------------------------------------------------------
# header, alerts, layout
# ---------------------------------------------------------------------------

def header_line(model: DashboardModel, width: int) -> Text:
    """Namespace, scenario, simulation time, processes alive, contacts, clearance."""
    t = Text()
    t.append(" swarm dashboard ", style="bold reverse")
    if model.ns:
        t.append(f"  ns {model.ns}")
    if model.scenario is not None:
        t.append(f"  {model.scenario.name}")
    t.append("  t ")
    t.append(_NONE if model.t is None else f"{model.t:.1f} s", style="bold")
    if model.finished:
        failed = sum(model.failure(v) is not None for v in model.real_robots)
        t.append("  run finished", style="bold red" if failed else "bold green")
        if failed:
            t.append(f" ({failed} failed)", style="bold red")
    alive, known = model.alive_count()
    t.append("  alive ")
    t.append(f"{alive}/{known}", style="bold green" if alive == known and known else "bold red")
    t.append(f"  robots {len(model.real_robots)}")
    if model.contacts is not None:
        t.append("  contacts ")
        t.append(str(model.contacts), style="bold red" if model.contacts else "bold")
    if model.min_clearance is not None and model.min_clearance < 1e4:
        t.append(f"  clearance {model.min_clearance:.3f} m")
    return _fit(t, width)


def _alert_lines(model: DashboardModel, width: int, n: int) -> list[Text]:
    """The alerts on exactly ``n`` lines (what does not fit is left out)."""
    alerts = model.alerts()
    lines: list[Text] = []
    if not alerts:
        lines.append(Text("alerts: none", style="green"))
    else:
        cur = Text("alerts: ", style="bold")
        for a in alerts:
            piece = "! " + a.text
            if cur.cell_len > 8 and cur.cell_len + 3 + len(piece) > width:
                lines.append(cur)
                if len(lines) == n:
                    break
                cur = Text(" " * 8)
            elif cur.cell_len > 8:
                cur.append(" · ", style="grey50")
            cur.append(piece, style=_LEVEL_STYLE.get(a.level, ""))
        else:
            lines.append(cur)
    lines = lines[:n] + [Text("") for _ in range(n - len(lines))]
    return [_fit(line, width) for line in lines]


def render(model: DashboardModel, width: int, height: int) -> Frame:
    """The whole dashboard: exactly ``height`` lines of ``width`` cells.

    Parameters
    ----------
    model : DashboardModel
    width, height : int
        Terminal size in cells; below MIN_WIDTH × MIN_HEIGHT the layout is that of
        the minimum size (and the terminal crops it).

    Returns
    -------
    Frame
        Header line; the map beside the wire panel; the robot table; the alerts.
    """
    width = max(MIN_WIDTH, int(width))
    height = max(MIN_HEIGHT, int(height))
    n_alert = 1 if height < 36 else 2 if height < 50 else 3
    rows = model.robot_rows()
    # the map keeps at least 8 lines; the table shows what is left of its rows
    max_rows = max(1, height - 1 - n_alert - 1 - 8)
    table_h = 1 + min(len(rows), max_rows)
    mid_h = height - 1 - n_alert - table_h
    wire_w = _WIRE_MIN_W if width < 100 else min(52, _WIRE_MIN_W + (width - 100) // 2)
    map_lines = draw_map(model, max(_MAP_MIN_W, width - wire_w - 1), mid_h)
    map_w = max(line.cell_len for line in map_lines)
    wire_w = max(20, width - map_w - 1) if width - map_w - 1 < 60 else 60
    wire = wire_panel(model, wire_w, mid_h)
    map_lines += [Text(" " * map_w) for _ in range(mid_h - len(map_lines))]
    middle = []
    for left, right in zip(map_lines, wire):
        line = _fit(left, map_w)
        line.append(" ")
        line.append_text(right)
        middle.append(_fit(line, width))
    lines = [header_line(model, width), *middle, *robot_table(model, width, max_rows),
             *_alert_lines(model, width, n_alert)]
    return Frame(lines, width)
