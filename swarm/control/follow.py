"""Whom a robot follows when its parent's process is gone: a pure policy.

A robot follows its nominal parent in the tree. When the parent's liveliness token
disappears (its process died or hangs past the Zenoh lease), the robot follows the
**nearest live ancestor** instead, through the composed desired link of the ancestors
in between (:meth:`~swarm.control.controller.RobotController.reattach`); when every
ancestor up to the root is gone it follows the root (the virtual leader). Two guards:

* **cut off from the router**: when the root's token vanished too, it is the robot's
  own link to the router that is down (every remote token vanishes at once), not its
  parent; it keeps following whom it follows now;
* **back, but silent**: the nominal parent's token is back, but no state from the
  restarted process arrived yet; the robot keeps its current target until one does.

Pure logic: no clock, no Zenoh, no I/O. The robot process (``agents/robot.py``) feeds it
the liveliness it observes and acts on the answer.
"""

from __future__ import annotations

from collections.abc import Container, Sequence

from swarm.control.graph import FormationGraph

__all__ = ["ancestors_of", "choose_target", "skipped"]


def ancestors_of(graph: FormationGraph, robot: int) -> tuple[int, ...]:
    """The ancestors of ``robot`` up to (not including) the root, parent first.

    >>> from swarm.control.graph import FormationGraph, Link
    >>> g = FormationGraph([0, 1, 2, 3], [Link(0, 1), Link(1, 2), Link(2, 3)])
    >>> ancestors_of(g, 3)
    (2, 1)
    >>> ancestors_of(g, 1)
    ()
    """
    out: list[int] = []
    node = graph.parent(robot)
    while node is not None and node != graph.root:
        out.append(node)
        node = graph.parent(node)
    return tuple(out)


def choose_target(ancestors: Sequence[int], root: int, lost: Container[int], current: int,
                  *, nominal_has_state: bool) -> int:
    """Whom to follow this tick.

    Parameters
    ----------
    ancestors : sequence of int
        The robot's ancestors up to (not including) the root, parent first
        (:func:`ancestors_of`); empty when the parent is the root.
    root : int
        The root of the tree (the virtual leader).
    lost : container of int
        The ids whose liveliness tokens are gone (ancestors and root).
    current : int
        Whom the robot follows now.
    nominal_has_state : bool
        Whether a state of the nominal parent (``ancestors[0]``, or the root) has been
        received since the robot last forgot it.

    Returns
    -------
    int
        The nearest ancestor not in ``lost`` (the root if all are); ``current`` when the
        root is lost too (cut off from the router) or when the answer is the nominal
        parent but no state from it has arrived yet.

    >>> choose_target((2, 1), 0, lost={2}, current=2, nominal_has_state=True)
    1
    >>> choose_target((2, 1), 0, lost={2, 0}, current=2, nominal_has_state=True)
    2
    """
    if root in lost:
        return current                      # cut off from the router: keep what we have
    target = next((a for a in ancestors if a not in lost), root)
    nominal = ancestors[0] if ancestors else root
    if target == nominal and current != nominal and not nominal_has_state:
        return current                      # back, but no fresh state from it yet
    return target


def skipped(ancestors: Sequence[int], target: int) -> tuple[int, ...]:
    """The ancestors between ``target`` and the robot, ``target``'s side first.

    Their nominal links, in this order, compose the desired link from ``target`` to
    the robot's lost parent (the ``via`` of
    :meth:`~swarm.control.controller.RobotController.reattach`).

    >>> skipped((3, 2, 1), 1)
    (2, 3)
    >>> skipped((3, 2, 1), 0)
    (1, 2, 3)
    """
    k = ancestors.index(target) if target in ancestors else len(ancestors)
    return tuple(reversed(ancestors[:k]))
