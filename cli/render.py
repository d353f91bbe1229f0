"""``apl render``: a picture of a task's initial state, or a GIF of a plan for it: the scripted
demonstration, or with ``--run`` the plan a learning run's models find."""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import typer
from PIL import Image, ImageDraw, ImageFont

from apl.config import MAX_TASKS
from apl.domain import SPLITS
from apl.evaluation import plan_steps, plan_task
from apl.planning.bilevel import BilevelConfig

from .app import app
from .common import PluginsOption, TrustRunOption, fail, registry
from .options import plugin_choice
from .plan import make_domain, make_planner

#: pixels of the caption band under each frame (two lines), and of a character, about
_CAPTION_PX = 32
_CHAR_PX = 7


@app.command()
def render(
    domain: str = typer.Option(
        "pickplace1d", **plugin_choice("domains", "Without --run: the domain to render")
    ),
    task: int = typer.Option(0, min=0, max=MAX_TASKS - 1, help="Index of the task in its stream."),
    split: str = typer.Option("test", help=f"Task stream: {', '.join(SPLITS)}."),
    seed: int = typer.Option(0, help="Seed of the task stream (and, with --run, of planning)."),
    out: Path = typer.Option(None, help="PNG file for the initial state."),
    video: Path = typer.Option(
        None, help="GIF file of the plan, each frame captioned with the action that led to it."
    ),
    run: Path = typer.Option(
        None,
        "--run",
        help="Animate the plan this learning run's models find for evaluation task --task "
        "(the plan `apl plan --run RUN --seed SEED --out DIR` writes to DIR/plans), "
        "not the scripted demonstration.",
    ),
    plugins: list[Path] = PluginsOption,
    trust_run: bool = TrustRunOption,
) -> None:
    """Render a task's initial state (PNG), or a plan for it (GIF): the scripted
    demonstration, or with --run the learned models' plan."""
    if out is None and video is None:
        fail("give --out FILE.png, --video FILE.gif, or both")
    if split not in SPLITS:
        fail(f"unknown split {split!r}; choose one of {', '.join(SPLITS)}")
    if trust_run and run is None:
        fail("--trust-run goes with --run RUN: it lets that run's config.json name code")
    if run is not None and split != "test":
        fail("--run plans for the evaluation tasks: leave out --split (it is test)")
    from apl.domains.pybullet_world.render import plan_frames, save_gif, save_png

    reg = registry(plugins)
    if run is None:
        dom = make_domain(reg, domain)
    else:
        from apl.loop import learned_planner  # torch: seconds to import

        dom, bilevel = learned_planner(
            run, reg, make_planner(reg, "portfolio"), BilevelConfig(), trust=trust_run
        )
    chosen = dom.sample_tasks(split, task + 1, seed)[task]
    if out is not None:
        save_png(dom.render(chosen.init), out)
        typer.echo(f"wrote {out}")
    if video is not None:
        if run is None:
            actions = dom.demonstrate(chosen)
            steps = [repr(a) for a in actions]
        else:
            result = plan_task(bilevel, chosen, task, seed)
            if not result.solved:
                fail(f"{run}'s models found no plan for test task {task}: {result.reason}", 1)
            actions = result.actions
            steps = [f"{s} {a!r}" for s, a in zip(plan_steps(result.sketch), actions, strict=True)]
        frames = plan_frames(dom, chosen.init, actions)
        captions = [f"task {task}: initial state"] + [
            f"{i}/{len(steps)}: {step}" for i, step in enumerate(steps, 1)
        ]
        save_gif(captioned(frames, captions), video)
        typer.echo(f"wrote {video} ({len(frames)} frames)")
    dom.close()


def captioned(frames: Sequence[np.ndarray], captions: Sequence[str]) -> list[np.ndarray]:
    """Each frame with a white band beneath holding its caption (wrapped to the width)."""
    font = ImageFont.load_default(size=11)
    result = []
    for frame, caption in zip(frames, captions, strict=True):
        height, width = frame.shape[:2]
        image = Image.new("RGB", (width, height + _CAPTION_PX), "white")
        image.paste(Image.fromarray(frame), (0, 0))
        lines = textwrap.wrap(caption, width=width // _CHAR_PX)[:2]
        ImageDraw.Draw(image).multiline_text(
            (4, height + 3), "\n".join(lines), fill="black", font=font
        )
        result.append(np.asarray(image))
    return result
