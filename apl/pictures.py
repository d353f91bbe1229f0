"""Pictures a person can read: object names on the image, a caption beneath it.

A domain's renderer draws each object's name next to it with :func:`draw_names`, given
where each object appears in its image (a :class:`Tag`); :func:`picture` renders a state
with some objects' names marked (the arguments of an atom asked about, say) and a caption
in a band beneath. The caption texts of a task and of a plan's steps are made here too:
:func:`goal_text`, :func:`goal_status` (what the expert says of the goal in a state),
:func:`step_text` and :func:`plan_captions`. Text is drawn with Pillow's built-in font,
which needs no font files.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Collection, Iterable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from typing import Literal

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from apl.abstraction import Interpretation, goal_holds
from apl.domain import Domain
from apl.operators import GroundOperator
from apl.structs import Action, GroundAtom, Object, State

#: where a name tag sits against the point it labels
Side = Literal["above", "below", "right"]

#: pixels between a tag and its point, and around a tag's text
_GAP = 3
_PAD = 2
#: pixels of a caption line, and around the caption band's text
_LINE_PX = 14
_MARGIN = 4
#: a tag pushed further than this from its point is joined to it by a line
_LEADER_PX = 4

#: the names :func:`picture` asks the renderer to mark while it draws
_HIGHLIGHT: ContextVar[frozenset[str]] = ContextVar("highlight", default=frozenset())


@dataclass(frozen=True)
class Tag:
    """An object's name and the pixel ``(x, y)`` (x right, y down) of the point it labels."""

    name: str
    at: tuple[float, float]
    side: Side = "above"


@dataclass(frozen=True)
class _Style:
    """How a name tag's box is drawn: its fill, and its border's colour and width."""

    fill: tuple[int, int, int]
    outline: tuple[int, int, int]
    width: int


_PLAIN = _Style((255, 255, 255), (90, 90, 90), 1)
_MARKED = _Style((255, 225, 40), (200, 0, 0), 2)


@functools.cache
def _font() -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    return ImageFont.load_default(size=11)


def _box(tag: Tag, width: float, height: float, shift: float) -> tuple[float, ...]:
    """The tag's box (left, top, right, bottom), pushed ``shift`` pixels away from its point
    (up, for a tag to its right)."""
    x, y = tag.at
    if tag.side == "right":
        left, top = x + _GAP, y - height / 2 - shift
    elif tag.side == "above":
        left, top = x - width / 2, y - _GAP - height - shift
    else:
        left, top = x - width / 2, y + _GAP + shift
    return left, top, left + width, top + height


def _shifts(side: Side, step: float, limit: float) -> Iterator[float]:
    """How far to push a tag from its point, nearest first: away from the point for a tag
    above or below it, up or down for one to its right."""
    for k in range(int(limit / step) + 1):
        yield k * step
        if side == "right" and k:
            yield -k * step


def _overlaps(a: Sequence[float], b: Sequence[float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def draw_names(image: np.ndarray, tags: Iterable[Tag]) -> np.ndarray:
    """``image`` with each tag's name in a box by its point, the topmost point's first; a
    tag that would cover one drawn before it moves as little as it can (and is joined to
    its point by a line). Tags whose point lies outside the image are left out; names
    :func:`picture` was asked to highlight are drawn in yellow with a red border."""
    canvas = Image.fromarray(np.asarray(image, dtype=np.uint8))
    draw = ImageDraw.Draw(canvas)
    font = _font()
    marked = _HIGHLIGHT.get()
    height, width = image.shape[:2]
    placed: list[tuple[float, ...]] = []
    for tag in sorted(tags, key=lambda t: t.at[1]):
        x, y = tag.at
        if not (0 <= x < width and 0 <= y < height):
            continue
        left, top, right, bottom = draw.textbbox((0, 0), tag.name, font=font)
        w, h = right - left + 2 * _PAD, bottom - top + 2 * _PAD
        for shift in _shifts(tag.side, h / 2, height):
            box = _box(tag, w, h, shift)
            if not any(_overlaps(box, other) for other in placed):
                break
        dx = min(0.0, width - 1 - box[2]) - min(0.0, box[0])
        dy = min(0.0, height - 1 - box[3]) - min(0.0, box[1])
        box = (box[0] + dx, box[1] + dy, box[2] + dx, box[3] + dy)
        placed.append(box)
        style = _MARKED if tag.name in marked else _PLAIN
        if abs(shift) > _LEADER_PX:
            near = (min(max(x, box[0]), box[2]), min(max(y, box[1]), box[3]))
            draw.line([near, (x, y)], fill=style.outline, width=1)
        draw.rectangle(box, fill=style.fill, outline=style.outline, width=style.width)
        draw.text((box[0] + _PAD - left, box[1] + _PAD - top), tag.name, (0, 0, 0), font)
    return np.array(canvas)


@contextmanager
def highlighting(objects: Iterable[Object]) -> Iterator[None]:
    """While the block runs, :func:`draw_names` marks the names of ``objects``."""
    token = _HIGHLIGHT.set(frozenset(o.name for o in objects))
    try:
        yield
    finally:
        _HIGHLIGHT.reset(token)


def picture(
    domain: Domain,
    state: State,
    caption: str | None = None,
    highlight: Collection[Object] = (),
) -> np.ndarray:
    """``domain.render(state)``, its objects named, with ``caption`` (if any) in a band
    beneath and the names of ``highlight`` marked: for a query about one atom,
    ``picture(domain, state, f"Is {atom} true?", atom.objects)``. Called with the domain
    and state only, it is ``domain.render``, so ``functools.partial(picture, domain)``
    serves where a ``render(state)`` function is asked for."""
    with highlighting(highlight):
        image = domain.render(state)
    return image if caption is None else captioned([image], [caption])[0]


def _chunks(paragraph: str) -> list[str]:
    """The paragraph's words, where a space inside parentheses does not end a word, so that
    ``On(b3, b0)`` stays on one line."""
    words, depth, start = [], 0, 0
    for match in re.finditer(r"[() ]", paragraph):
        char = match.group()
        depth += {"(": 1, ")": -1}.get(char, 0)
        if char == " " and depth <= 0:
            words.append(paragraph[start : match.start()])
            start = match.end()
    words.append(paragraph[start:])
    return [w for w in words if w]


def wrap(text: str, width: float) -> list[str]:
    """``text`` in lines no wider than ``width`` pixels (a word wider than that stands on a
    line of its own); each newline of ``text`` starts a line."""
    font = _font()
    lines: list[str] = []
    for paragraph in text.split("\n"):
        line = ""
        for word in _chunks(paragraph):
            longer = f"{line} {word}" if line else word
            if line and font.getlength(longer) > width:
                lines.append(line)
                line = word
            else:
                line = longer
        lines.append(line)
    return lines


def captioned(images: Sequence[np.ndarray], captions: Sequence[str]) -> list[np.ndarray]:
    """Each image with a white band beneath holding its caption, wrapped to the width; every
    band is as tall as the longest caption needs, so that a GIF's frames share one size."""
    font = _font()
    wrapped = [wrap(c, img.shape[1] - 2 * _MARGIN) for img, c in zip(images, captions, strict=True)]
    band = 2 * _MARGIN + _LINE_PX * max((len(lines) for lines in wrapped), default=0)
    result = []
    for image, lines in zip(images, wrapped, strict=True):
        height, width = image.shape[:2]
        canvas = Image.new("RGB", (width, height + band), "white")
        canvas.paste(Image.fromarray(np.asarray(image, dtype=np.uint8)), (0, 0))
        draw = ImageDraw.Draw(canvas)
        for i, line in enumerate(lines):
            draw.text((_MARGIN, height + _MARGIN + i * _LINE_PX), line, (0, 0, 0), font)
        result.append(np.array(canvas))
    return result


def atoms_text(atoms: Iterable[GroundAtom]) -> str:
    """Atoms in order, comma-separated: ``On(b3, b0), On(b4, b2)``."""
    return ", ".join(map(repr, sorted(atoms)))


def goal_text(goal: Iterable[GroundAtom]) -> str:
    """``goal: On(b3, b0), On(b4, b2)``."""
    return f"goal: {atoms_text(goal)}"


def goal_status(state: State, goal: Iterable[GroundAtom], expert: Interpretation) -> str:
    """``goal reached`` when the expert says every goal atom holds in ``state``, else
    ``goal not reached: missing`` and the atoms that do not."""
    missing = [a for a in sorted(goal) if not goal_holds(state, [a], expert)]
    return f"goal not reached: missing {atoms_text(missing)}" if missing else "goal reached"


def step_text(
    number: int, steps: int, action: Action, operator: GroundOperator | None = None
) -> str:
    """``step 1/3: PickPlace0(b1, rob, t1), params 0.035``: the step's ground operator (or,
    without one, its controller and objects) and its action's parameters."""
    if operator is not None:
        name = repr(operator)
    elif action.objects:
        name = f"{action.controller.name}({', '.join(o.name for o in action.objects)})"
    else:
        name = action.controller.name
    params = ", ".join(f"{x:.3f}" for x in action.params)
    return f"step {number}/{steps}: {name}" + (f", params {params}" if params else "")


def plan_captions(
    title: str, goal: Iterable[GroundAtom], steps: Sequence[str], ending: str
) -> list[str]:
    """The captions of a plan's frames: ``title`` for the initial state, then each of
    ``steps`` (see :func:`step_text`), each with the goal beneath; the last one ends with
    ``ending`` (what :func:`goal_status` says, say)."""
    below = goal_text(goal)
    captions = [f"{line}\n{below}" for line in [title, *steps]]
    captions[-1] += f"\n{ending}"
    return captions
