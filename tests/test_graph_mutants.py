"""Mutation-driven tests of swarm/control/graph.py (docs/MUTATION.md, round 3 run F).

Each test names, in its docstring, the mutmut mutants of run F it kills (names are
``swarm.control.graph.<function>__mutmut_<n>``; the changed lines are in
bench/results/mutation-round3-rest.json). Unit tests only.
"""

from __future__ import annotations

import numpy as np
import pytest

from swarm.control.graph import FormationGraph, Link, gamma_bound
from swarm.errors import GraphError


@pytest.mark.parametrize(("ids", "links", "message"), [
    ((0, 1), [Link(0, 5)],
     "link 1 (0→5) names unknown robot 5; robots are [0, 1]"),
    ((0, 1, 2), [Link(0, 1), Link(1, 1)],
     "link 2 joins robot 1 to itself"),
    ((0, 1, 2), [Link(0, 0)],
     "link 1 joins robot 0 to itself"),
    ((3, 4), [Link(3, 4), Link(4, 3)],
     "every robot has a parent: robot 3 is on a cycle (the links contain a cycle and no root)"),
    ((0, 1, 2, 3), [Link(0, 1)],
     "expected exactly one root (the virtual leader), found [0, 2, 3]: "
     "robots [2, 3] have no parent"),
])
def test_graph_errors_name_the_link_and_robot(ids, links, message: str) -> None:
    """Links are numbered from 1 in the order given; the cycle message names the first
    robot; every extra root is listed. Kills ``FormationGraph.__init__`` 35 and 36
    (``l − 1`` / ``l + 2`` in the unknown-robot message), 40 and 41 (the same in the
    self-link message), 52 (``ids[1]``) and 54 (``roots[2:]``)."""
    with pytest.raises(GraphError) as info:
        FormationGraph(ids, links)
    assert str(info.value) == message


def test_gamma_bound_counts_an_eigenvalue_equal_to_tol_as_zero() -> None:
    """``|λ| ≤ tol`` is zero (docstring): with eigenvalues 0, 1e-9 and 2 the bound is 1.
    Kills ``gamma_bound`` 10 (``>= tol`` takes 1e-9 as the smallest non-zero one)."""
    assert gamma_bound(np.diag([0.0, 1e-9, 2.0])) == 1.0


def test_gamma_bound_of_one_robot_is_a_clear_error() -> None:
    """Kills ``gamma_bound`` 12–15 (the message replaced or its case changed)."""
    with pytest.raises(GraphError) as info:
        gamma_bound(np.zeros((1, 1)))
    assert str(info.value) == "the Laplacian has no non-zero eigenvalue (a graph with one robot)"
