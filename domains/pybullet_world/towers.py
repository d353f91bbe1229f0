"""The scripted tower builder and the reference operators for blocks on a table.

Both are written against :class:`TabletopSymbols`, so Blocks and Two Rooms share them; Two
Rooms adds ``NextToTable`` to the operators' preconditions.

The demonstrator is the classic two-phase blocks-world script. A block is *well placed*
when it sits where the goal wants it (on the table, or on a block that is itself well
placed); a block the goal does not mention is well placed on the table. Phase one moves
every clear block that is not well placed and not on the table: onto its goal support if
that is well placed and clear, else onto a free table spot. Phase two stacks, bottom up,
each block whose goal support is now well placed and clear. With n blocks that is at
most 2(n - 1) + 2(n - 1) actions: 20 for six blocks.

Blocks go down on the table at a random free spot, drawn with a generator seeded by the
state the script starts from, so the script stays a function of its task. Its put-downs
are the data a learned PutOnTable sampler is fitted to: from the first free point of a
fixed grid (as before), 42 of Blocks' 44 demonstrated put-downs went to two grid corners,
the sampler learned those, and on six-block tables it kept putting blocks where they
blocked the next Pick (docs/domains.md).
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence

import numpy as np

from apl.abstraction import goal_holds
from apl.operators import Operator
from apl.structs import (
    Action,
    Array,
    Controller,
    GroundAtom,
    LiftedAtom,
    Object,
    State,
    Variable,
)

from .tabletop import BLOCK, TabletopSymbols, free_spot, rests_on

Simulate = Callable[[State, Action], State]
_TABLE = "table"


class _Script:
    """One run of the tower script from a state; ``plan`` grows as it simulates."""

    def __init__(
        self, symbols: TabletopSymbols, simulate: Simulate, state: State, robot: Object
    ) -> None:
        self.symbols = symbols
        self.simulate = simulate
        self.state = state
        self.robot = robot
        self.plan: list[Action] = []
        self._interp = symbols.interpretation()
        self._rng = np.random.default_rng(zlib.crc32(state.vec(state.objects).tobytes()))

    def holds(self, atom: GroundAtom) -> bool:
        return bool(self._interp[atom.predicate](self.state, [atom.objects])[0])

    def support(self, block: Object) -> Object | str | None:
        if self.holds(self.symbols.on_table(block)):
            return _TABLE
        for other in self.state.objects_of(BLOCK):
            if other != block and rests_on(self.state[block], self.state[other]):
                return other
        return None

    def well_placed(self, block: Object, need: dict[Object, Object | str]) -> bool:
        want = need.get(block, _TABLE)
        have = self.support(block)
        if want == _TABLE or have != want:
            return have == want
        assert isinstance(want, Object)
        return self.well_placed(want, need)

    def _ready(self, support: Object, need: dict[Object, Object | str]) -> bool:
        """Whether a block can go onto ``support`` for good: it is well placed and clear."""
        return self.well_placed(support, need) and self.holds(self.symbols.clear(support))

    def act(self, action: Action) -> bool:
        """Simulate ``action``; False (and nothing recorded) when it changed nothing."""
        nxt = self.simulate(self.state, action)
        if nxt.allclose(self.state):
            return False
        self.plan.append(action)
        self.state = nxt
        return True

    def put_down(self, block: Object) -> bool:
        others = [self.state[b][:2] for b in self.state.objects_of(BLOCK) if b != block]
        uv = free_spot(self.symbols.table, others, self._rng)
        if uv is None:
            return False
        return self.act(self.symbols.put_on_table.action([self.robot], [float(x) for x in uv]))

    def move(self, block: Object, onto: Object | str) -> bool:
        pick = self.symbols.pick.action([self.robot, block], [])
        if not self.act(pick):
            return False
        if onto == _TABLE:
            return self.put_down(block)
        assert isinstance(onto, Object)
        return self.act(self.symbols.stack.action([self.robot, onto], []))

    def run(self, goal: frozenset[GroundAtom]) -> bool:
        sym = self.symbols
        need: dict[Object, Object | str] = {}
        for atom in goal:
            if atom.predicate == sym.on:
                need[atom.objects[0]] = atom.objects[1]
            elif atom.predicate == sym.on_table:
                need[atom.objects[0]] = _TABLE
        blocks = self.state.objects_of(BLOCK)
        held = [b for b in blocks if self.holds(sym.holding(self.robot, b))]
        if held and not self.put_down(held[0]):
            return False
        for _ in range(len(blocks)):
            loose = [
                b
                for b in blocks
                if self.support(b) != _TABLE
                and not self.well_placed(b, need)
                and self.holds(sym.clear(b))
            ]
            if not loose:
                break
            block = loose[0]
            want = need.get(block, _TABLE)
            direct = isinstance(want, Object) and self._ready(want, need)
            if not self.move(block, want if direct else _TABLE):
                return False
        for _ in range(len(blocks)):
            ready = [
                b
                for b, want in sorted(need.items())
                if isinstance(want, Object)
                and not self.well_placed(b, need)
                and self._ready(want, need)
                and self.holds(sym.clear(b))
            ]
            if not ready:
                break
            if not self.move(ready[0], need[ready[0]]):
                return False
        return goal_holds(self.state, goal, self._interp)


def build_towers(
    symbols: TabletopSymbols,
    simulate: Simulate,
    state: State,
    goal: frozenset[GroundAtom],
    robot: Object,
) -> tuple[list[Action], State, bool]:
    """Script a plan for the block part of ``goal``: (plan, final state, whether it holds)."""
    block_goal = frozenset(a for a in goal if a.predicate in symbols.predicates)
    script = _Script(symbols, simulate, state, robot)
    ok = script.run(block_goal)
    return script.plan, script.state, ok


def put_on_table_sampler(symbols: TabletopSymbols) -> Callable[..., Array]:
    """A reference sampler for PutOnTable: a random table spot clear of every other block."""

    def sample(state: State, objects: Sequence[Object], rng: np.random.Generator) -> Array:
        held = objects[1]
        others = [state[b][:2] for b in state.objects_of(BLOCK) if b != held]
        uv = free_spot(symbols.table, others, rng)
        return rng.uniform(0.0, 1.0, size=2) if uv is None else uv

    return sample


def tabletop_operators(
    symbols: TabletopSymbols, robot: Variable, context: frozenset[LiftedAtom] = frozenset()
) -> list[Operator]:
    """Pick, Unstack, Stack and PutOnTable as an expert would write them.

    ``context`` is added to every precondition (Two Rooms: the robot is next to the table).
    """
    s = symbols
    block, other = Variable("?block", BLOCK), Variable("?other", BLOCK)
    hand_empty = s.gripper_open.lifted(robot)
    holding = s.holding.lifted(robot, block)
    clear_b, clear_o = s.clear.lifted(block), s.clear.lifted(other)
    on_table, on = s.on_table.lifted(block), s.on.lifted(block, other)

    def op(
        name: str,
        params: tuple[Variable, ...],
        pre: set[LiftedAtom],
        add: set[LiftedAtom],
        delete: set[LiftedAtom],
        ctrl_args: tuple[Variable, ...],
        controller: Controller,
        sampler: Callable[..., Array] | None = None,
    ) -> Operator:
        return Operator(
            name,
            params,
            frozenset(pre) | context,
            frozenset(add),
            frozenset(delete),
            controller,
            ctrl_args,
            sampler,
        )

    return [
        op(
            "Pick",
            (robot, block),
            {hand_empty, clear_b, on_table},
            {holding},
            {hand_empty, clear_b, on_table},
            (robot, block),
            s.pick,
        ),
        op(
            "Unstack",
            (robot, block, other),
            {hand_empty, clear_b, on},
            {holding, clear_o},
            {hand_empty, clear_b, on},
            (robot, block),
            s.pick,
        ),
        op(
            "Stack",
            (robot, block, other),
            {holding, clear_o},
            {on, clear_b, hand_empty},
            {holding, clear_o},
            (robot, other),
            s.stack,
        ),
        op(
            "PutOnTable",
            (robot, block),
            {holding},
            {on_table, clear_b, hand_empty},
            {holding},
            (robot,),
            s.put_on_table,
            put_on_table_sampler(s),
        ),
    ]
