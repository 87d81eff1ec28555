"""Draw the Foxglove scene of a recording, from its SceneUpdate messages, with matplotlib.

    python scripts/render_scene.py run.mcap docs/figures/foxglove_scene.png [--at 12 30 45]

Reads ``/scene/pool`` and ``/scene/robots`` (``foxglove.SceneUpdate``, protobuf) out of
an MCAP recording of :mod:`swarm.ops.recording`, decodes them with the schema stored in
the file (``protobuf`` package: ``pip install -e '.[test]'``) and draws, seen from
above, what a 3-D panel would show at each requested simulation time: every cube,
sphere, line and text primitive of the latest scene at or before that time, in the
colours the scene gives them. It is a check of the scene data as much as a picture:
nothing is drawn that is not in the SceneUpdates.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def _scene_class(schema_data: bytes) -> Any:
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName("foxglove.SceneUpdate"))


def load_scenes(path: Path) -> dict[str, list[tuple[float, Any]]]:
    """``{topic: [(simulation time, SceneUpdate), ...]}`` of the two scene topics."""
    from mcap.reader import make_reader

    out: dict[str, list[tuple[float, Any]]] = {"/scene/pool": [], "/scene/robots": []}
    cls = None
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=list(out)):
            if cls is None:
                cls = _scene_class(schema.data)
            out[channel.topic].append((message.publish_time / 1e9,
                                       cls.FromString(message.data)))
    if not out["/scene/robots"]:
        raise SystemExit(f"{path}: no /scene/robots messages (recorded with --no-scene?)")
    return out


def _rgba(c: Any) -> tuple[float, float, float, float]:
    return (c.r, c.g, c.b, c.a)


def draw(ax: Any, updates: list[Any], title: str) -> None:
    """Draw the primitives of ``updates`` (SceneUpdate list, later ones on top), top view."""
    from matplotlib.patches import Circle, Rectangle

    for update in updates:
        for ent in update.entities:
            for cube in ent.cubes:
                p, s = cube.pose.position, cube.size
                ax.add_patch(Rectangle((p.x - s.x / 2, p.y - s.y / 2), s.x, s.y,
                                       color=_rgba(cube.color), zorder=1))
            for line in ent.lines:
                pts = [(q.x, q.y) for q in line.points]
                if line.type == 2:                    # LINE_LIST: pairs of points
                    for a, b in zip(pts[::2], pts[1::2]):
                        ax.plot([a[0], b[0]], [a[1], b[1]], color=_rgba(line.color),
                                linewidth=1.2, zorder=2)
                else:
                    ax.plot([q[0] for q in pts], [q[1] for q in pts], color=_rgba(line.color),
                            linewidth=2.0 if len(pts) == 2 else 1.2, zorder=3)
            for sph in ent.spheres:
                p = sph.pose.position
                ax.add_patch(Circle((p.x, p.y), sph.size.x / 2, color=_rgba(sph.color),
                                    zorder=4))
            for txt in ent.texts:
                p = txt.pose.position
                below = txt.text.startswith("leader")
                ax.annotate(txt.text, (p.x, p.y), xytext=(6, -12 if below else 6),
                            textcoords="offset points",
                            color="white", fontsize=8, zorder=5)
    ax.set_title(title, color="white", fontsize=10)
    ax.set_aspect("equal")
    ax.set_facecolor("#10161f")
    ax.tick_params(colors="0.7", labelsize=7)
    for spine in ax.spines.values():
        spine.set_color("0.4")
    ax.autoscale_view()


def render(path: Path, out: Path, times: list[float] | None) -> Path:
    """Write ``out`` (PNG): one panel per time (default: three spread over the run)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = load_scenes(path)
    robots = scenes["/scene/robots"]
    t0, t1 = robots[0][0], robots[-1][0]
    if not times:
        times = [t0 + (t1 - t0) * f for f in (0.3, 0.55, 0.8)]
    fig, axes = plt.subplots(1, len(times), figsize=(5.2 * len(times), 4.6), squeeze=False)
    xs, ys = [], []                   # one frame for every panel: all that is ever drawn
    for _, update in scenes["/scene/pool"][:1] + robots:
        for ent in update.entities:
            for prim in [*ent.spheres, *ent.cubes]:
                p, r = prim.pose.position, prim.size
                xs += [p.x - r.x / 2, p.x + r.x / 2]
                ys += [p.y - r.y / 2, p.y + r.y / 2]
    fig.patch.set_facecolor("#10161f")
    for ax, t in zip(axes[0], times):
        pool = [u for s, u in scenes["/scene/pool"] if s <= t][-1:]
        now = [u for s, u in robots if s <= t][-1:]
        if not now:
            raise SystemExit(f"{path}: no robot scene at or before t = {t:g} s")
        draw(ax, pool + now, f"t = {t:.1f} s")
        ax.set_xlim(min(xs) - 0.3, max(xs) + 0.3)
        ax.set_ylim(min(ys) - 0.3, max(ys) + 0.3)
    fig.suptitle(f"{path.name}: /scene/pool + /scene/robots (foxglove.SceneUpdate), top view",
                 color="white")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100, facecolor=fig.get_facecolor())
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("recording", type=Path)
    p.add_argument("out", type=Path)
    p.add_argument("--at", type=float, nargs="*", default=None, metavar="T",
                   help="simulation times to draw (default: three spread over the run)")
    args = p.parse_args(argv)
    print(render(args.recording, args.out, args.at))
    return 0


if __name__ == "__main__":
    sys.exit(main())
