"""The formation graph: a rooted spanning tree of virtual links (docs/MATH.md §1, §6).

Robots are vertices, virtual links are directed edges parent → child. The matrices
follow section III-A of the paper:

* incidence ``D ∈ R^{N×M}``: ``d_il = −1`` if robot i is the parent of link l, ``+1``
  if it is the child, else 0;
* in-incidence ``D̄ = (D > 0)``;
* Laplacian ``L = D̄ Dᵀ`` (N×N), which reproduces the paper's eqs. (17) and (18);
* edge Laplacian ``L_e = Dᵀ D̄`` (M×M), the closed-loop matrix of the link errors
  under continuous control, ``Δė = −k L_e Δe`` (docs/MATH.md §7).

Robots are addressed by their scenario ids; rows follow the order of ``robot_ids``,
columns the order of ``links``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from swarm.errors import GraphError

__all__ = ["FormationGraph", "Link", "gamma_bound"]


@dataclass(frozen=True)
class Link:
    """A directed virtual link ``parent → child`` (one edge of the tree)."""

    parent: int
    child: int


@dataclass(frozen=True)
class FormationGraph:
    """A validated rooted spanning tree over ``robot_ids``.

    Parameters
    ----------
    robot_ids : sequence of int
        The N robots, the row order of every matrix (the root included).
    links : sequence of Link
        The M = N − 1 links, the column order of every matrix.

    Raises
    ------
    GraphError
        If the links do not form a rooted spanning tree: an unknown robot, a robot with
        two parents, a self-loop, a cycle, more than one root, or a robot not reachable
        from the root. The message names the offending robot.
    """

    robot_ids: tuple[int, ...]
    links: tuple[Link, ...]
    root: int = field(init=False)
    _index: dict[int, int] = field(init=False, repr=False, compare=False)
    _parent: dict[int, int] = field(init=False, repr=False, compare=False)
    _children: dict[int, tuple[int, ...]] = field(init=False, repr=False, compare=False)
    _link_of_child: dict[int, int] = field(init=False, repr=False, compare=False)

    def __init__(self, robot_ids: Sequence[int], links: Sequence[Link]) -> None:
        ids = tuple(int(i) for i in robot_ids)
        object.__setattr__(self, "robot_ids", ids)
        object.__setattr__(self, "links", tuple(links))
        if len(set(ids)) != len(ids):
            dup = next(i for i in ids if ids.count(i) > 1)
            raise GraphError(f"robot {dup} is listed twice")
        index = {rid: k for k, rid in enumerate(ids)}
        parent: dict[int, int] = {}
        link_of_child: dict[int, int] = {}
        for l, link in enumerate(self.links):
            for end in (link.parent, link.child):
                if end not in index:
                    raise GraphError(f"link {l + 1} ({link.parent}→{link.child}) names "
                                     f"unknown robot {end}; robots are {list(ids)}")
            if link.parent == link.child:
                raise GraphError(f"link {l + 1} joins robot {link.child} to itself")
            if link.child in parent:
                raise GraphError(f"robot {link.child} has two parents: "
                                 f"{parent[link.child]} and {link.parent}")
            parent[link.child] = link.parent
            link_of_child[link.child] = l
        roots = [i for i in ids if i not in parent]
        if len(roots) != 1:
            if not roots:
                raise GraphError(f"every robot has a parent: robot {ids[0]} is on a cycle "
                                 f"(the links contain a cycle and no root)")
            raise GraphError(f"expected exactly one root (the virtual leader), found {roots}: "
                             f"robots {roots[1:]} have no parent")
        root = roots[0]
        children: dict[int, list[int]] = {i: [] for i in ids}
        for link in self.links:
            children[link.parent].append(link.child)
        # Reachability from the root: whatever is not reached sits on a cycle.
        seen = {root}
        stack = [root]
        while stack:
            for c in children[stack.pop()]:
                if c not in seen:
                    seen.add(c)
                    stack.append(c)
        unreached = [i for i in ids if i not in seen]
        if unreached:
            raise GraphError(f"robot {unreached[0]} is on a cycle and not reachable from "
                             f"the root {root}")
        object.__setattr__(self, "root", root)
        object.__setattr__(self, "_index", index)
        object.__setattr__(self, "_parent", parent)
        object.__setattr__(self, "_children", {k: tuple(v) for k, v in children.items()})
        object.__setattr__(self, "_link_of_child", link_of_child)

    # -- structure ------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of robots N (the root included)."""
        return len(self.robot_ids)

    @property
    def m(self) -> int:
        """Number of links M = N − 1."""
        return len(self.links)

    def parent(self, robot: int) -> int | None:
        """The parent of ``robot``, or None for the root."""
        return self._parent.get(robot)

    def children(self, robot: int) -> tuple[int, ...]:
        """The children of ``robot`` in link order."""
        return self._children[robot]

    def incoming_link(self, robot: int) -> int | None:
        """Column index of the link whose child is ``robot`` (None for the root)."""
        return self._link_of_child.get(robot)

    def path_from_root(self, robot: int) -> list[int]:
        """Link indices on the path root → … → ``robot``, root side first."""
        path: list[int] = []
        node = robot
        while node in self._link_of_child:
            l = self._link_of_child[node]
            path.append(l)
            node = self.links[l].parent
        path.reverse()
        return path

    def topological_order(self) -> list[int]:
        """Robots in breadth-first order from the root (parents before children)."""
        order = [self.root]
        for r in order:
            order.extend(self._children[r])
        return order

    def depth(self, robot: int) -> int:
        """Number of links between the root and ``robot``."""
        return len(self.path_from_root(robot))

    # -- matrices (section III-A) ------------------------------------------------------
    def incidence(self) -> np.ndarray:
        """Incidence matrix ``D`` (N×M): −1 parent, +1 child (section III-A)."""
        D = np.zeros((self.n, self.m))
        for l, link in enumerate(self.links):
            D[self._index[link.parent], l] = -1.0
            D[self._index[link.child], l] = 1.0
        return D

    def in_incidence(self) -> np.ndarray:
        """In-incidence matrix ``D̄ = (D > 0)`` (N×M)."""
        return (self.incidence() > 0).astype(float)

    def laplacian(self) -> np.ndarray:
        """Laplacian ``L = D̄ Dᵀ`` (N×N), eqs. (17)–(18)."""
        return self.in_incidence() @ self.incidence().T

    def edge_laplacian(self) -> np.ndarray:
        """Edge Laplacian ``L_e = Dᵀ D̄`` (M×M): ``Δė = −k L_e Δe`` (docs/MATH.md §7)."""
        return self.incidence().T @ self.in_incidence()


def gamma_bound(laplacian: np.ndarray, tol: float = 1e-9) -> float:
    """Upper bound of the trigger's decay rate γ (eq. (10), docs/MATH.md §6).

    ``γ ≤ min_{λ_i ≠ 0} Re(λ_i) / 2`` over the eigenvalues of L. The paper prints
    "max"; docs/MATH.md §6 reads it as "min", the bound that keeps every mode's decay faster
    than the threshold's.

    Parameters
    ----------
    laplacian : ndarray, shape (N, N)
    tol : float
        Eigenvalues with ``|λ| ≤ tol`` count as zero.
    """
    eig = np.linalg.eigvals(np.asarray(laplacian, dtype=float))
    nonzero = [lam.real for lam in eig if abs(lam) > tol]
    if not nonzero:
        raise GraphError("the Laplacian has no non-zero eigenvalue (a graph with one robot)")
    return min(nonzero) / 2.0
