"""Judging a drawn matplotlib figure as a reader would: which texts meet, which panels are blank, what it says.

Used on the reproduction's figures as they are written (tests/paper/conftest.py) and on staged ones.
"""

import itertools

import numpy as np

#: px (at 100 dpi, 1.4 pt): the least room between two texts; touching is meeting (the quick reproduction's
#: Fig. 5 had its suptitle's lower edge exactly on its panel titles' upper edge, 0 px between them)
CLEARANCE = 2.0


def texts(fig):
    """(what, artist) of every visible, non-empty text of ``fig`` but the tick labels: suptitle, the figure's
    texts (caption), the panels' titles, axis labels, offset texts and texts in the panels, and legends."""
    found = []
    if fig._suptitle is not None:
        found.append(("suptitle", fig._suptitle))
    for sup in ("_supxlabel", "_supylabel"):
        if getattr(fig, sup, None) is not None:
            found.append((sup, getattr(fig, sup)))
    found += [(f"figure text {i}", t) for i, t in enumerate(fig.texts) if t is not fig._suptitle]
    for n, ax in enumerate(fig.axes):
        found += [(f"axes {n} {w} title", a) for w, a in (("center", ax.title), ("left", ax._left_title),
                                                           ("right", ax._right_title))]
        found += [(f"axes {n} xlabel", ax.xaxis.label), (f"axes {n} ylabel", ax.yaxis.label),
                  (f"axes {n} x offset", ax.xaxis.get_offset_text()),
                  (f"axes {n} y offset", ax.yaxis.get_offset_text())]
        found += [(f"axes {n} text {i}", t) for i, t in enumerate(ax.texts)]
        if ax.get_legend() is not None:
            found.append((f"axes {n} legend", ax.get_legend()))
    return [(w, a) for w, a in found if a.get_visible() and (not hasattr(a, "get_text") or a.get_text().strip())]


def ticks(fig):
    """(what, artist) of every tick label that is drawn (inside the view limits)."""
    out = []
    for n, ax in enumerate(fig.axes):
        for axis in (ax.xaxis, ax.yaxis):
            drawn = [label for tick in axis._update_ticks() for label in (tick.label1, tick.label2)]
            out += [(f"axes {n} tick {t.get_text()!r}", t) for t in drawn if t.get_visible() and t.get_text().strip()]
    return out


def meet(a, b, clearance: float = CLEARANCE) -> bool:
    return (a.x0 < b.x1 + clearance and b.x0 < a.x1 + clearance) and (a.y0 < b.y1 + clearance
                                                                       and b.y0 < a.y1 + clearance)


def problems(fig) -> list[str]:
    """Every pair of texts (titles, suptitle, axis labels, caption, panel texts, legends; and each of them against
    every tick label) whose window extents come closer than ``CLEARANCE``, and every text that leaves the figure."""
    renderer = fig.canvas.get_renderer()
    boxes = [(w, a.get_window_extent(renderer)) for w, a in texts(fig)]
    tick_boxes = [(w, a.get_window_extent(renderer)) for w, a in ticks(fig)]
    out = [f"{w1} meets {w2}" for (w1, b1), (w2, b2) in itertools.combinations(boxes, 2) if meet(b1, b2)]
    out += [f"{w1} meets {w2}" for (w1, b1), (w2, b2) in itertools.product(boxes, tick_boxes) if meet(b1, b2)]
    width, height = fig.bbox.width, fig.bbox.height
    out += [f"{w} leaves the figure" for w, b in boxes + tick_boxes
            if b.x0 < -0.5 or b.y0 < -0.5 or b.x1 > width + 0.5 or b.y1 > height + 0.5]
    return out


def has_data(ax) -> bool:
    """Whether ``ax`` draws a finite data point (reference lines such as ``axhline`` do not count)."""
    for line in ax.lines:
        if line.get_transform() is ax.transData:
            x, y = (np.asarray(v, dtype=float) for v in line.get_data())
            if np.any(np.isfinite(x) & np.isfinite(y)):
                return True
    return any(len(c.get_offsets()) for c in ax.collections)


def inspect(fig) -> dict:
    """What the tests ask of a figure, read while it is open (as laid out when saved)."""
    return {"problems": problems(fig),
            "suptitle": fig._suptitle.get_text() if fig._suptitle is not None else "",
            "titles": [ax.get_title() for ax in fig.axes],
            "labels": [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes],
            "figure texts": [t.get_text() for t in fig.texts if t is not fig._suptitle],
            "empty and unexplained": [n for n, ax in enumerate(fig.axes)
                                      if not has_data(ax) and not any(t.get_text().strip() for t in ax.texts)],
            "panel texts": [t.get_text() for ax in fig.axes for t in ax.texts],
            "legends": [[t.get_text() for t in ax.get_legend().get_texts()] if ax.get_legend() else []
                        for ax in fig.axes]}


def inspecting(output, seen: dict):
    """A stand-in for ``output.write`` that writes as it does and, at each PNG, inspects the figure being written
    (the newest open one) into ``seen[name]``."""
    from pathlib import Path

    import matplotlib.pyplot as plt

    real = output.write

    def write(path, fill):
        written = real(path, fill)
        if Path(path).suffix == ".png":
            seen[Path(path).stem] = inspect(plt.figure(plt.get_fignums()[-1]))
        return written

    return write
