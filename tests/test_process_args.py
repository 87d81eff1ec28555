"""One argument block for every swarm process (``swarm.ops.commands.add_process_args``)."""

from __future__ import annotations

import pytest

from swarm.cli import build_parser

PROCESSES = [["agent", "paper_pool", "--id", "1"], ["leader", "paper_pool"],
             ["physics", "paper_pool"], ["camera", "paper_pool"]]


@pytest.mark.parametrize("argv", PROCESSES, ids=[a[0] for a in PROCESSES])
def test_every_process_takes_the_same_block(argv: list[str]) -> None:
    """Kills: a process shell left without one of the shared options (its own copy of
    the block drifting), e.g. ``--epoch`` or ``--ns`` missing from one of them."""
    args = build_parser().parse_args([*argv, "--connect", "tcp/127.0.0.1:1", "--ns", "x",
                                      "--epoch", "12.5", "--speed", "2", "--duration", "3"])
    assert (args.scenario, args.connect, args.ns) == ("paper_pool", ["tcp/127.0.0.1:1"], "x")
    assert (args.epoch, args.speed, args.duration) == (12.5, 2.0, 3.0)
    defaults = build_parser().parse_args(argv)
    assert (defaults.ns, defaults.epoch, defaults.speed, defaults.duration) == (
        "default", None, None, None)


@pytest.mark.parametrize("argv", PROCESSES, ids=[a[0] for a in PROCESSES])
@pytest.mark.parametrize("bad", ["0", "-1", "nan", "inf"])
def test_every_process_rejects_a_non_positive_duration(argv: list[str], bad: str,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    """Kills: a ``--duration`` of plain ``float`` type in one process (agent and leader
    had one), which would accept 0, negative or NaN durations and run no tick."""
    with pytest.raises(SystemExit):
        build_parser().parse_args([*argv, "--duration", bad])
    assert "expected a finite number > 0" in capsys.readouterr().err
