"""The dashboard at the size of a swarm: 64 robots of a generated tree, headless, at
80 × 24 and 200 × 60.

The model is fed synthetic traffic whose truth the tests keep: every robot's position,
link error, mode, missed ticks, and which robots fail (a lost token, outside the tank,
an infeasible safety solve, behind its tick rate) or wait (no telemetry). The keys are
applied with :func:`dashboards.view.handle_key`, the frames are :func:`render` output.
"""

from __future__ import annotations

import dataclasses
import io
import math
import re

import pytest
from rich.console import Console

from dashboards.live import PlainPrinter
from dashboards.model import DashboardModel
from dashboards.render import (
    LEADER_MARKER,
    MARKER,
    MARKER_GLYPHS,
    STYLE_LOST,
    count_glyph,
    render,
)
from dashboards.view import ViewState, handle_key, parse_keys, rows
from swarm.config.generate import generate_tree
from swarm.net.messages import Command, RobotState, Telemetry, Truth

# its module fixtures are built once: every test of the file on one xdist worker
pytestmark = pytest.mark.xdist_group("dashboard_swarm")

SIZES = [(80, 24), (200, 60)]
N = 64
T = 20.0          # s of simulation at the frame
LOST = {5, 23}
OUTSIDE = {41}
INFEASIBLE = {12}
BEHIND = {30}
WAITING = {50, 51, 52}
FAILING = LOST | OUTSIDE | INFEASIBLE | BEHIND
AVOID = {i for i in range(1, N + 1) if i % 7 == 0} - FAILING - WAITING
CRUISE = set(range(1, N + 1)) - FAILING - WAITING - AVOID
CONTACTS = 3


def err_of(i: int) -> float:
    """A distinct link error per robot; robot 17 the worst."""
    return 0.5 if i == 17 else 0.001 * ((i * 37) % 64) + 0.00001 * i


def missed_of(i: int) -> int:
    return 400 if i in BEHIND else (i * 13) % 11


class Swarm:
    """A 64-robot tree scenario with a tank around it, and the truth drawn from."""

    def __init__(self) -> None:
        sc = generate_tree(N, seed=7)
        xs = [r.initial[0] for r in sc.robots]
        ys = [r.initial[1] for r in sc.robots]
        self.tank = ((min(xs) - 1.0, min(ys) - 1.0, -3.0), (max(xs) + 1.0, max(ys) + 1.0, 3.0))
        self.scenario = dataclasses.replace(sc, tank=self.tank)
        self.pos: dict[int, tuple[float, float, float]] = {}
        for r in sc.robots:
            x, y, _ = r.initial
            if r.id in OUTSIDE:
                x = self.tank[1][0] + 2.0          # beyond the east wall
            self.pos[r.id] = (x, y, 0.0)
        self.leader_p = (0.5, 0.2, 0.0)

    def model(self) -> DashboardModel:
        m = DashboardModel(self.scenario, ns="big")
        now = 100.0
        for role, ident in (("physics", 0), ("camera", 0), ("leader", 0)):
            m.on_alive(role, ident, True, now=now)
        for i in range(1, N + 1):
            m.on_alive("robot", i, True, now=now)
        ids = tuple(sorted(self.pos))
        m.on_truth(Truth(1, T - 1.0, ids, tuple(self.pos[i] for i in ids),
                         ((0.0, 0.0, 0.0),) * len(ids), 0, 0.2), now=now)
        m.on_truth(Truth(2, T, ids, tuple(self.pos[i] for i in ids),
                         ((0.0, 0.0, 0.0),) * len(ids), CONTACTS, 0.2), now=now)
        m.on_state(RobotState(0, 1, T, self.leader_p, (0.0, 0.0, 0.0), 0.0, 0.0, 0, 3),
                   now=now)
        for i in range(1, N + 1):
            if i in WAITING:
                continue
            mode = int(i in AVOID)
            for k, t in enumerate((T - 6.0, T - 1.0)):
                m.on_telemetry(Telemetry(
                    i, k, t, mode, int(20 * t), 10 + i, 3, 20 + i, 10 + i, 10 + i,
                    err_of(i), (1.0, 0.1, 0.8), (1.02, 0.1, 0.8), self.pos[i],
                    self.pos[i], 0.004, {}, missed_of(i), t - 0.5,
                    7, 2 if (i in INFEASIBLE and k == 1) else 0), now=now)
            m.on_state(RobotState(i, 1, T - 0.5, self.pos[i], (0.1, 0.0, 0.0), 1.0, 0.1,
                                  mode, 10 + i), now=now)
            m.on_command(Command(i, 1, T - 0.5, (0.1, 0.0, 0.0)), now=now)
        for i in LOST:
            m.on_alive("robot", i, False, now=now + 1.0)
        for i in range(1, N + 1):
            m.on_bytes("state", 130, now + 1.0, robot_id=i)
        m.advance(now + 1.0)
        return m


@pytest.fixture(scope="module")
def swarm() -> Swarm:
    return Swarm()


def frame(m: DashboardModel, view: ViewState, width: int, height: int) -> list[str]:
    lines = render(m, width, height, view).plain.split("\n")
    assert len(lines) == height and max(len(line) for line in lines) <= width
    return lines


def table(lines: list[str]) -> tuple[str, list[str]]:
    """The table's header and its rows (until the alerts line)."""
    head = next(k for k, line in enumerate(lines) if re.match(r"^\s*id mode ", line))
    out = []
    for line in lines[head + 1:]:
        if not re.match(r"^\s*\d+ ", line):
            break
        out.append(line)
    return lines[head], out


def ids_of(rows: list[str]) -> list[int]:
    return [int(r.split()[0]) for r in rows]


def cell(header: str, row: str, name: str) -> str:
    """A right-aligned column's value in a row, by its header."""
    end = header.index(name) + len(name)
    return row[:end].split()[-1]


def status(lines: list[str]) -> tuple[int, int, int]:
    """The keys line's ``first–last of total``."""
    m = re.match(r"^ (\d+)–(\d+) of (\d+)", lines[-1])
    assert m, lines[-1]
    return int(m[1]), int(m[2]), int(m[3])


# --------------------------------------------------------------------------- the table

@pytest.mark.parametrize(("width", "height"), SIZES)
def test_every_robot_is_reachable_by_scrolling(swarm, width, height):
    """Page by page, then row by row, every one of the 64 robots is listed, and the keys
    line gives the range shown and the total. Kills: a table cut at the screen (the
    issue: 13 of 50 and nothing said), a scroll that does not follow the selection, an
    off-by-one range, a page key that skips rows."""
    m = swarm.model()
    view = ViewState()
    seen: list[int] = []
    for _ in range(N):
        lines = frame(m, view, width, height)
        _, rows = table(lines)
        first, last, total = status(lines)
        assert total == N
        assert last - first + 1 == len(rows) and ids_of(rows) == list(range(first, last + 1))
        seen += ids_of(rows)
        if last == N:
            break
        handle_key(view, "pgdn", m)
    assert set(seen) == set(range(1, N + 1))
    assert len(rows) < N or height >= N + 10         # it did have to scroll at 80 × 24
    # row by row from the top: the selected robot is always on screen
    handle_key(view, "home", m)
    for i in range(1, N + 1):
        lines = frame(m, view, width, height)
        assert view.selected == i and i in ids_of(table(lines)[1])
        handle_key(view, "down", m)
    assert view.selected == N                         # the end stops there


@pytest.mark.parametrize(("width", "height"), SIZES)
def test_sort_by_error_puts_the_worst_first(swarm, width, height):
    """``s`` sorts by link error, worst first; ``S`` reverses. Kills: an ascending sort,
    a sort on the wrong field, robots without telemetry sorted above the worst."""
    m = swarm.model()
    view = ViewState()
    handle_key(view, "s", m)
    assert view.sort == "err"
    lines = frame(m, view, width, height)
    header, rows = table(lines)
    assert ids_of(rows)[0] == 17
    errs = [float(cell(header, r, "err m")) for r in rows]
    assert errs == sorted(errs, reverse=True)
    assert errs[0] == pytest.approx(err_of(17), abs=5e-4)
    known = [i for i in range(1, N + 1) if i not in WAITING]
    handle_key(view, "S", m)
    rows = table(frame(m, view, width, height))[1]
    assert ids_of(rows)[0] in WAITING                 # no error known: last when worst-first
    handle_key(view, "S", m)
    # all the way down the worst-first order: the robots with an error, by it, then the rest
    order = []
    for _ in range(N):
        lines = frame(m, view, width, height)
        order += [i for i in ids_of(table(lines)[1]) if i not in order]
        if status(lines)[1] == N:
            break
        handle_key(view, "pgdn", m)
    assert order[: len(known)] == sorted(known, key=lambda i: -err_of(i))
    assert set(order[len(known):]) == WAITING


@pytest.mark.parametrize(("width", "height"), SIZES)
def test_failing_filter_shows_exactly_the_failing_robots_in_red(swarm, width, height):
    """``f`` filters to the failing robots: exactly those built to fail, each red with
    its reason. Kills: a filter that misses the lost robots (no telemetry change), the
    outside one or the one whose safety solve was infeasible; a failing row drawn like
    the others; the reason dropped at 80 columns."""
    m = swarm.model()
    view = ViewState()
    handle_key(view, "f", m)
    assert view.filter == "fail"
    f = render(m, width, height, view)
    lines = f.plain.split("\n")
    header, rows = table(lines)
    assert set(ids_of(rows)) == FAILING and len(rows) == len(FAILING)
    assert status(lines) == (1, len(FAILING), len(FAILING))
    reasons = {5: "lost", 23: "lost", 41: "outside the tank", 12: "no safe command",
               30: "behind its tick rate"}
    for row in rows:
        rid = int(row.split()[0])
        note = row[header.index("note"):]
        assert note.strip() and reasons[rid][: len(note.strip()) - 1] in note, (rid, row)
    # red: the style of every failing row's id and mode cells
    head = next(k for k, line in enumerate(lines) if re.match(r"^\s*id mode ", line))
    for k in range(head + 1, head + 1 + len(rows)):
        first = [str(s.style) for s in f.lines[k].spans if s.start == 0]
        assert first and STYLE_LOST in first[0], (lines[k], first)   # id and mode cells
    ok = next(k for k, line in enumerate(render(m, width, height).plain.split("\n"))
              if re.match(r"^\s*1 cruise", line))
    assert all(STYLE_LOST not in str(s.style) for s in render(m, width, height).lines[ok].spans)
    # the other filters: avoidance and waiting, exactly
    handle_key(view, "f", m)
    assert set(ids_of(table(frame(m, view, width, 200 if height > 60 else height))[1])) \
        <= AVOID
    handle_key(view, "f", m)
    assert set(ids_of(table(frame(m, view, width, height))[1])) == WAITING


# --------------------------------------------------------------------------- summary

def summary_counts(line: str) -> dict[str, str]:
    """The counts of a summary line, whatever the length of its labels."""
    pats = {
        "cruise": r"(?:cruise |cru |C)(\d+)", "avoid": r"(?:avoidance |avoid |avd |A)(\d+)",
        "wait": r"(?:waiting |wait |W)(\d+)", "fail": r"(?:failing |fail |FAIL |F)(\d+)",
        "contacts": r"(?:contacts |cont |×)(\d+)",
        "worst": r"(?:worst error |worst |e)(\d*\.\d+)(?: m)?(?: \(robot |@| r)(\d+)",
        "saved": r"(?:wire saved |saved |s)(\d+(?:\.\d)?) ?%",
    }
    out = {}
    for k, p in pats.items():
        m = re.search(p, line)
        assert m, (k, line)
        out[k] = m.group(1) if k != "worst" else f"{m.group(1)}@{m.group(2)}"
    return out


def test_summary_line_holds_every_count_at_80_columns(swarm):
    """Every count, the worst robot and the savings are on the first line at 80 columns
    (and 40), at 200 with the long labels, also when the numbers are large. Kills: the
    issue's cut header (``robots 50  co…``: contacts off screen), a count dropped to make
    room, categories that do not add up to the robots."""
    m = swarm.model()
    want = {"cruise": str(len(CRUISE)), "avoid": str(len(AVOID)), "wait": str(len(WAITING)),
            "fail": str(len(FAILING)), "contacts": str(CONTACTS)}
    for width in (80, 200):
        line = frame(m, ViewState(), width, 24)[0]
        got = summary_counts(line)
        assert {k: got[k] for k in want} == want, line
        assert got["worst"].endswith("@17") and float(got["worst"].split("@")[0]) == \
            pytest.approx(0.5, abs=0.01)
        saving = m.savings()[0]
        assert float(got["saved"]) == pytest.approx(100 * saving, abs=0.6)
    assert "avoidance" in frame(m, ViewState(), 200, 24)[0]      # long labels when wide
    # large numbers: thousands of contacts, a late time, a three-digit robot id
    m.contacts = 123456
    m.t = 98765.4
    m.robots[17].err = 12.345
    m.robots[17].id = 17
    line = render(m, 80, 24).plain.split("\n")[0]
    got = summary_counts(line)
    assert got["contacts"] == "123456" and got["worst"].startswith("12.3")
    assert sum(int(got[k]) for k in ("cruise", "avoid", "wait", "fail")) == N
    narrow = render(m, 40, 12).plain.split("\n")[0]
    assert summary_counts(narrow)["contacts"] == "123456"


# --------------------------------------------------------------------------- map

def map_block(lines: list[str]) -> tuple[list[str], int]:
    """The map's interior rows and their first column on screen."""
    top = next(k for k, line in enumerate(lines) if line.startswith("┌"))
    bottom = next(k for k, line in enumerate(lines) if line.startswith("└"))
    right = lines[top].index("┐")
    return [line[1:right] for line in lines[top + 1: bottom]], 1


def expected_cell(p, lo, hi, w: int, h: int) -> tuple[int, int]:
    """Where a point must be on a w × h map of ``lo..hi`` (x right, y up), clamped."""
    c = int((p[0] - lo[0]) / (hi[0] - lo[0]) * w)
    r = int((hi[1] - p[1]) / (hi[1] - lo[1]) * h)
    return min(max(r, 0), h - 1), min(max(c, 0), w - 1)


@pytest.mark.parametrize(("width", "height"), SIZES)
def test_each_marker_is_at_its_robots_true_position(swarm, width, height):
    """Every robot's marker is at the cell of its true position in the tank (several in
    a cell: their number), and each label on the map is the id of a robot whose marker
    it touches, never two labels run together. Kills: x or y flipped or scaled wrong, a
    robot missing, a count glyph with the wrong number, a label beside another robot's
    marker, labels overlapping into one number (the issue's ``45411745087``)."""
    m = swarm.model()
    for layout in ("split", "map"):
        view = ViewState(layout=layout)
        lines = frame(m, view, width, height)
        inner, _ = map_block(lines)
        h, w = len(inner), len(inner[0])
        lo, hi = swarm.tank[0][:2], swarm.tank[1][:2]
        want: dict[tuple[int, int], list[int]] = {}
        for rid, p in swarm.pos.items():
            want.setdefault(expected_cell(p, lo, hi, w, h), []).append(rid)
        for (r, c), ids in want.items():
            assert inner[r][c] == count_glyph(len(ids)), ((r, c), ids, inner[r])
        markers = {(r, c) for r in range(h) for c in range(w)
                   if inner[r][c] in MARKER_GLYPHS}
        leader = expected_cell(swarm.leader_p, lo, hi, w, h)
        assert markers == set(want)                 # nothing drawn where no robot is
        if leader not in want:
            assert inner[leader[0]][leader[1]] == LEADER_MARKER
        labelled = 0
        for r, row in enumerate(inner):
            for mt in re.finditer(r"\d+", row):
                rid = int(mt.group())
                beside = {(r, mt.start() - 1), (r, mt.end())}
                owner = [rc for rc, ids in want.items() if rid in ids]
                if rid == 0:
                    assert leader in beside
                    continue
                touching = {rc for rc in beside if rc in markers or rc == leader}
                assert owner and touching == {owner[0]}, (rid, row)   # one marker: its own
                labelled += 1
        assert labelled >= (5 if width < 100 else 30)   # labels where they fit


def test_zoom_centres_the_selected_robot_and_marks_it_and_its_parent(swarm):
    """``z`` zooms in around the selected robot: its marker is at the centre of the map,
    labelled, in reverse video; its parent underlined. Kills: a zoom about the pool's
    centre, a selection not shown on the map."""
    m = swarm.model()
    view = ViewState()
    view.selected = 33
    parent = swarm.scenario.graph.parent(33)
    for _ in range(2):
        handle_key(view, "z", m)
    assert view.zoom == 4
    f = render(m, 200, 60, view)
    lines = f.plain.split("\n")
    inner, _ = map_block(lines)
    h, w = len(inner), len(inner[0])
    r, c = h // 2, w // 2
    assert inner[r][c] == MARKER or inner[r][c] in MARKER_GLYPHS
    assert re.search(r"(?<!\d)33(?!\d)", inner[r][max(0, c - 3): c + 4]), inner[r]
    top = next(k for k, line in enumerate(lines) if line.startswith("┌"))
    styles = [s for s in f.lines[top + 1 + r].spans if "reverse" in str(s.style)]
    assert styles and any(s.start <= c + 1 < s.end for s in styles)
    # the whole pool: the parent's marker, at its true cell, is underlined
    handle_key(view, "Z", m)
    handle_key(view, "Z", m)
    assert view.zoom == 1
    f = render(m, 200, 60, view)
    lines = f.plain.split("\n")
    inner, _ = map_block(lines)
    top = next(k for k, line in enumerate(lines) if line.startswith("┌"))
    h, w = len(inner), len(inner[0])
    r, c = expected_cell(swarm.pos[parent], swarm.tank[0][:2], swarm.tank[1][:2], w, h)
    spans = f.lines[top + 1 + r].spans
    assert any("underline" in str(s.style) and s.start <= c + 1 < s.end for s in spans), (
        parent, inner[r])


# --------------------------------------------------------------------------- detail

def test_detail_view_shows_the_link_threshold_sigma_safety_and_messages(swarm):
    """Enter shows the selected robot: its link actual / desired / error from its last
    telemetry, the threshold of eq. (10) against its error (sparklines), Kalman σ, the
    safety filter's counts, its last messages, its parent. Kills: another robot's
    numbers, a desired angle shown unwrapped, the threshold drawn in avoidance."""
    m = swarm.model()
    view = ViewState()
    view.selected = 12
    handle_key(view, "enter", m)
    text = render(m, 200, 60, view).plain
    panel = "\n".join(line[line.index("╭─ robot 12"):] if "╭─ robot 12" in line else
                      line for line in text.split("\n"))
    parent = swarm.scenario.graph.parent(12)
    assert f"robot 12 · parent {parent} · fail" in panel
    assert "no safe command" in panel
    assert re.search(r"α°\s+\+57\.3\s+\+58\.4\s+-1\.1", panel)       # 1.0 vs 1.02 rad
    assert re.search(r"d m\s+0\.800\s+0\.800\s+\+0\.000", panel)
    assert "σ 4.0 mm" in panel and "safety 7 changed, 2 infeasible" in panel
    assert re.search(r"state ev 22 cruise", panel) and re.search(r"cmd\s+u \+0\.10", panel)
    # threshold c0 + σ e^{−γ t} (the robot never left cruise): at t = 20 s
    params = swarm.scenario.trigger
    thr = params.c0 + params.sigma * math.exp(-params.gamma * T)
    assert f"thr {thr:.3f} m" in panel
    assert re.search(r"thr [▁▂▃▄▅▆▇█ ]{10,}", panel) and re.search(r"err [▁▂▃▄▅▆▇█ ]{10,}",
                                                                     panel)
    # in avoidance there is no threshold
    view.selected = 14
    assert "thr –" in render(m, 200, 60, view).plain
    # p goes to the parent, Esc closes
    handle_key(view, "p", m)
    assert view.selected == swarm.scenario.graph.parent(14)
    handle_key(view, "esc", m)
    assert not view.detail


# --------------------------------------------------------------------------- keys, modes

def test_terminal_key_sequences_are_parsed():
    """Kills: an arrow read as Esc + letters (``[A`` would sort and filter), a lone Esc
    lost, Enter not recognised from a terminal in cbreak mode (CR)."""
    assert parse_keys("\x1b[A\x1b[B\x1b[5~\x1b[6~\x1bOH\x1b[F") == [
        "up", "down", "pgup", "pgdn", "home", "end"]
    assert parse_keys("s\rf\x1b\tq") == ["s", "enter", "f", "esc", "tab", "q"]
    assert parse_keys("\x1b[1;5C7\n") == ["7", "enter"]     # unknown CSI skipped whole


def test_goto_an_id_and_quit(swarm):
    """Digits then Enter select that robot (showing it even under a filter that hides
    it); q quits. Kills: digits taken as other keys, the filter hiding the target."""
    m = swarm.model()
    view = ViewState()
    handle_key(view, "f", m)
    for k in "42\r":
        for key in parse_keys(k):
            handle_key(view, key, m)
    assert view.selected == 42 and view.filter == "all" and not view.detail
    assert 42 in ids_of(table(frame(m, view, 80, 24))[1])
    handle_key(view, "9", m)
    handle_key(view, "9", m)
    handle_key(view, "enter", m)
    assert view.message == "no robot 99" and "no robot 99" in frame(m, view, 80, 24)[-1]
    handle_key(view, "q", m)
    assert view.quit


def test_no_color_keeps_the_selection_visible(swarm):
    """With ``--no-color`` (rich's no_color) there are no colour codes, and the selected
    row is still marked (reverse video). Kills: a selection shown by colour alone."""
    m = swarm.model()
    out = io.StringIO()
    console = Console(width=80, height=24, file=out, force_terminal=True, no_color=True,
                      color_system="truecolor", legacy_windows=False)
    console.print(render(m, 80, 24, ViewState(selected=3)))
    data = out.getvalue()
    assert not re.search(r"\x1b\[[0-9;]*3[0-7](;|m)", data)     # no foreground colours
    assert not re.search(r"\x1b\[[0-9;]*38;", data)
    assert "\x1b[7m" in data or re.search(r"\x1b\[[0-9;]*;7m", data)


def test_plain_mode_prints_lines_for_a_log(swarm):
    """The plain mode: the summary line, each alert once, and at the end every robot.
    Kills: escape codes in a log, alerts repeated every frame, a final table cut to the
    screen."""
    m = swarm.model()
    out = io.StringIO()
    p = PlainPrinter(out, every=5.0)
    p.frame(m, 0.0)
    p.frame(m, 1.0)                  # nothing new: no line
    p.frame(m, 6.0)                  # a summary again
    p.close(m)
    text = out.getvalue()
    assert "\x1b" not in text
    lines = text.split("\n")
    assert sum(1 for line in lines if line.startswith("alert ")) == len(m.alert_log)
    assert sum("contacts 3" in line for line in lines) == 3
    rows = [line for line in lines if re.match(r"^\s*\d+ (cruise|avoid|wait|FAIL|lost)", line)]
    assert sorted(int(r.split()[0]) for r in rows) == list(range(1, N + 1))


def test_key_reader_uses_cbreak_and_restores_the_terminal():
    """On a pseudo-terminal: keys are read without Enter and without echo, nothing
    blocks when nothing was typed, and the terminal's mode is given back on exit.
    Kills: a canonical-mode read (a key waits for Enter), a blocking read (the frames
    would stop), a terminal left without echo after the dashboard."""
    import os
    import pty
    import termios

    from dashboards.live import KeyReader

    master, slave = pty.openpty()
    try:
        before = termios.tcgetattr(slave)
        with KeyReader(slave) as keys:
            assert keys.fd == slave
            mode = termios.tcgetattr(slave)
            assert not mode[3] & termios.ICANON and not mode[3] & termios.ECHO
            assert mode[3] & termios.ISIG              # Ctrl-C still a signal
            assert keys.read() == []                   # nothing typed: no wait
            os.write(master, b"s\x1b[6~f")
            assert keys.wait(2.0)
            assert keys.read() == ["s", "pgdn", "f"]
        assert termios.tcgetattr(slave) == before
        assert keys.fd is None
    finally:
        os.close(master)
        os.close(slave)


def test_any_key_sequence_keeps_a_whole_frame_and_the_selection_listed(swarm):
    """600 random keys at random sizes: every frame is exactly the terminal's size, the
    range line is consistent, and a selected robot that the filter lists is on screen.
    Kills: an index error on an empty filter, a scroll position past the end, a frame a
    line short after a layout change."""
    import random

    m = swarm.model()
    view = ViewState()
    rng = random.Random(7)
    keys = ["up", "down", "pgup", "pgdn", "home", "end", "s", "S", "f", "enter", "esc",
            "p", "z", "Z", "tab", "1", "7", "q", "x", "backspace"]
    for _ in range(600):
        handle_key(view, rng.choice(keys), m)
        view.quit = False
        width, height = rng.choice([(40, 12), (80, 24), (113, 37), (200, 60)])
        lines = frame(m, view, width, height)
        first, last, total = status(lines) if not lines[-1].startswith(" 0 of 0") else (
            0, 0, 0)
        assert 0 <= first <= last <= total
        if view.layout != "map" and total and height >= 24:
            shown = ids_of(table(lines)[1])
            assert len(shown) == last - first + 1
            if view.selected in {v.id for v in rows(m, view)}:
                assert view.selected in shown


def test_key_reader_gives_up_when_the_terminal_hangs_up():
    """The terminal goes away (its other end closed, as when an SSH connection drops):
    the reader stops, so that the UI loop does not spin on a descriptor that is always
    readable. Kills: an endless busy loop at 100 % of a core after a hang-up."""
    import os
    import pty

    from dashboards.live import KeyReader

    master, slave = pty.openpty()
    try:
        with KeyReader(slave) as keys:
            os.write(master, b"q")
            assert keys.read() == ["q"]
            os.close(master)
            master = -1
            keys.wait(1.0)
            assert keys.read() == []
            assert keys.fd is None and not keys.wait(0.0)
    finally:
        if master >= 0:
            os.close(master)
        os.close(slave)
