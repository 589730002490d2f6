"""The plot of a sweep: one figure of the table against one swept input (x), one line per value of
a second input (``by``) and of any other swept input; failed points, missing figures and points
without a value of x are left out. Written with matplotlib's Agg backend (no display needed)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from hybrid_sim.sweep.point import STATUS_OK


def _number(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return float(v) if math.isfinite(v) else None


def _label(v: Any) -> str:
    if isinstance(v, str) and "/" in v:
        return Path(v).stem
    return "default" if v is None else f"{v:g}" if isinstance(v, float) else str(v)


def plot_sweep(rows: list[dict[str, Any]], figure: str, x: str, path: Path, by: str | None = None,
               swept: tuple[str, ...] = ()) -> Path | None:
    """Write the plot to ``path`` (PNG); None when no successful point has the figure."""
    good = [r for r in rows if r.get("status") == STATUS_OK and _number(r.get(figure)) is not None
            and r.get(x) is not None]  # a point that does not set x (e.g. a listed one) has no place
    if not good:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # the other swept inputs that vary among the plotted points (a constant one would only clutter)
    others = [k for k in swept if k not in (x, by) and len({_label(r.get(k)) for r in good}) > 1]
    group_keys = ([by] if by else []) + others
    numeric_x = all(_number(r.get(x)) is not None for r in good)
    categories = sorted({_label(r.get(x)) for r in good}) if not numeric_x else []
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in good:
        groups.setdefault(tuple(_label(r.get(k)) for k in group_keys), []).append(r)
    fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=110)
    for key, members in sorted(groups.items()):
        if numeric_x:
            members.sort(key=lambda r: float(r[x]))
            xs = [float(r[x]) for r in members]
        else:
            members.sort(key=lambda r: categories.index(_label(r.get(x))))
            xs = [categories.index(_label(r.get(x))) for r in members]
        label = ", ".join(f"{k}={v}" for k, v in zip(group_keys, key)) or None
        ax.plot(xs, [float(r[figure]) for r in members], marker="o", label=label)
    if not numeric_x:
        ax.set_xticks(range(len(categories)), categories)
    ax.set_xlabel(x)
    ax.set_ylabel(figure)
    ax.set_title(f"{figure} vs {x}" + (f" by {by}" if by else ""))
    ax.grid(True, alpha=0.3)
    if len(groups) > 1:
        ax.legend(fontsize="small")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path
