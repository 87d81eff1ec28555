"""The router-link rule of a robot (swarm/net/link.py) and the compose reader of the
network-namespace harness (swarm/ops/netns.py), without a network."""

from __future__ import annotations

from pathlib import Path

import pytest

from swarm.errors import ConfigError
from swarm.net.link import RouterLink
from swarm.ops.netns import load_compose

ROOT = Path(__file__).resolve().parents[1]


def test_cut_then_rejoin_is_reported_once_each_and_held_ticks_counted() -> None:
    """Kills: a cut reported every tick (re-announcing each time), held ticks not
    counted, a rejoin never reported (the robot would hold forever)."""
    link = RouterLink()
    assert [link.update(True, t) for t in (0.0, 0.05)] == [None, None]
    assert link.update(False, 0.1) == "cut" and not link.connected
    assert [link.update(False, t) for t in (0.15, 0.2, 0.25)] == [None, None, None]
    assert link.update(True, 0.3) == "rejoined" and link.connected
    assert link.update(True, 0.35) is None
    assert link.cuts == [{"cut_t": 0.1, "rejoined_t": 0.3, "held_ticks": 4}]
    assert link.update(False, 1.0) == "cut"
    assert link.cuts[-1]["rejoined_t"] is None
    assert link.held_ticks == 5


def test_committed_compose_file_is_readable_by_the_harness() -> None:
    """Every service of docker-compose.yml: its command, the router's healthcheck, the
    restart policy (kills a harness that ignores depends_on or restart)."""
    services = load_compose(ROOT / "docker-compose.yml")
    assert list(services)[:2] == ["router", "physics"]
    router = services["router"]
    assert router.command[0] == "router" and router.healthcheck[0] == "python"
    assert services["physics"].depends_on_healthy == ("router",)
    assert services["physics"].restart_max == 0          # the referee is not restarted
    assert services["robot1"].restart_max == 3
    assert services["dashboard"].tty
    assert "tcp/router:7447" in services["robot2"].command


def test_compose_reader_refuses_what_it_cannot_run(tmp_path: Path) -> None:
    bad = tmp_path / "c.yml"
    bad.write_text("services:\n  a:\n    command: swarm router\n")
    with pytest.raises(ConfigError, match="command: expected a list"):
        load_compose(bad)
    bad.write_text("services:\n  a:\n    command: [x]\n    restart: always\n")
    with pytest.raises(ConfigError, match="restart"):
        load_compose(bad)
