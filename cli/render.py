"""``apl render``: a picture of a task's initial state, or a GIF of a plan for it: the scripted
demonstration, or with ``--run`` the plan a learning run's models find. Objects are named
in every picture, and each caption gives the goal; a plan's last frame says whether the
expert finds the goal reached. For a task the run's models do not solve, the pictures
show the deepest partial refinement planning found, captioned with the step that failed,
and the command exits 0 after a line saying so."""

from __future__ import annotations

from pathlib import Path

import typer

from apl.config import MAX_TASKS
from apl.domain import SPLITS
from apl.evaluation import plan_task
from apl.operators import GroundOperator
from apl.pictures import captioned, goal_status, goal_text, plan_captions, step_text
from apl.planning.bilevel import BilevelConfig
from apl.structs import Action

from .app import app
from .common import PluginsOption, TrustRunOption, fail, registry
from .options import plugin_choice
from .plan import make_domain, make_planner


@app.command()
def render(
    domain: str = typer.Option(
        "pickplace1d", **plugin_choice("domains", "Without --run: the domain to render")
    ),
    task: int = typer.Option(0, min=0, max=MAX_TASKS - 1, help="Index of the task in its stream."),
    split: str = typer.Option("test", help=f"Task stream: {', '.join(SPLITS)}."),
    seed: int = typer.Option(0, help="Seed of the task stream (and, with --run, of planning)."),
    out: Path = typer.Option(
        None,
        help="PNG file for the initial state, captioned with the goal (with --run, for a "
        "task not solved: the state where planning's deepest partial refinement stopped).",
    ),
    video: Path = typer.Option(
        None,
        help="GIF file of the plan, each frame captioned with the step that led to it; the "
        "last says whether the goal is reached.",
    ),
    run: Path = typer.Option(
        None,
        "--run",
        help="Animate the plan this learning run's models find for evaluation task --task "
        "(the plan `apl plan --run RUN --seed SEED --out DIR` writes to DIR/plans), "
        "not the scripted demonstration; for a task they do not solve, the deepest partial "
        "refinement (exit 0).",
    ),
    max_samples: int = typer.Option(
        BilevelConfig.max_samples,
        min=1,
        help="With --run: refinement samples per task, as `apl plan --max-samples` takes.",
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
    if run is None and max_samples != BilevelConfig.max_samples:
        fail("--max-samples goes with --run RUN: without it the demonstration is drawn")
    from apl.domains.pybullet_world.render import plan_states, save_gif, save_png

    reg = registry(plugins)
    if run is None:
        dom = make_domain(reg, domain)
    else:
        from apl.loop import learned_planner  # torch: seconds to import

        dom, bilevel = learned_planner(
            run,
            reg,
            make_planner(reg, "portfolio"),
            BilevelConfig(max_samples=max_samples),
            trust=trust_run,
        )
    chosen = dom.sample_tasks(split, task + 1, seed)[task]
    title = f"task {task} ({split}, seed {seed}): initial state"
    actions: list[Action] = []
    sketch: list[GroundOperator | None] = []
    failure = ""
    if run is not None:
        result = plan_task(bilevel, chosen, task, seed)
        if result.solved:
            actions, sketch = result.actions, list(result.sketch)
        else:
            typer.echo(f"test task {task} not solved: {result.reason}")
            failure = f"not solved: {result.reason}"
            if result.partial is not None:
                actions, sketch = result.partial.actions, list(result.partial.sketch)
                failure = f"not solved: {result.partial.describe()}"
    elif video is not None:
        actions = dom.demonstrate(chosen)
        sketch = [None] * len(actions)
    states = plan_states(dom, chosen.init, actions)
    ending = goal_status(states[-1], chosen.goal, dom.expert_interpretation())
    steps = [
        step_text(i, len(sketch), action, op)
        for i, (action, op) in enumerate(zip(actions, sketch, strict=False), 1)
    ]
    captions = plan_captions(title, chosen.goal, steps, f"{failure}\n{ending}".strip())
    if out is not None:  # the initial state, or where planning stopped short of the goal
        start = f"{title}\n{goal_text(chosen.goal)}"
        shown, caption = (states[-1], captions[-1]) if failure else (chosen.init, start)
        save_png(captioned([dom.render(shown)], [caption])[0], out)
        typer.echo(f"wrote {out}")
    if video is not None:
        frames = captioned([dom.render(s) for s in states], captions)
        save_gif(frames, video)
        typer.echo(f"wrote {video} ({len(frames)} frames)")
    dom.close()
