"""The learner: what the robot knows of its world, the data it has gathered, its models.

The learner is built from a :class:`WorldView`, which carries a domain's types, predicates
(names and argument types only), controllers and simulator, and nothing else: no expert
interpretation, no reference operators. Labels reach it only as answers the learning loop
adds to its dataset. ``retrain`` rebuilds everything from the data, as the paper does after
every episode: classifiers per predicate, then operators under the learned interpretation,
then a sampler per operator.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from apl.config import SAMPLER_ITERATIONS, SAMPLER_RESTARTS, SAMPLER_WARM_ITERATIONS
from apl.domain import Domain
from apl.learning.cache import AbstractionCache, FitCache
from apl.learning.classifier import ClassifierFactory, PredicateClassifier
from apl.learning.dataset import AtomDataset, Transition, train_classifiers
from apl.learning.models import Models
from apl.learning.operator_learning import Partition, learn_operators
from apl.learning.sampler_learning import SamplerMemory, learn_samplers
from apl.planning.bilevel import BilevelConfig, BilevelPlanner, Simulator
from apl.planning.planner import TaskPlanner
from apl.structs import Controller, Predicate, State, Type

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class WorldView:
    """The parts of a domain the learner may see."""

    name: str
    types: tuple[Type, ...]
    predicates: tuple[Predicate, ...]
    controllers: tuple[Controller, ...]
    simulate: Simulator
    #: ``simulate`` is a function of its arguments (the domain draws no randomness: its
    #: ``rng_state()`` is None), so a repeated call may reuse the first one's result
    deterministic: bool = False

    @classmethod
    def of(cls, domain: Domain) -> WorldView:
        return cls(
            domain.name,
            domain.types,
            domain.predicates,
            domain.controllers,
            domain.simulate,
            deterministic=domain.rng_state() is None,
        )


class Learner:
    """Data and models of one run; ``retrain`` is deterministic given the data and seed."""

    def __init__(
        self,
        world: WorldView,
        classifier: ClassifierFactory,
        *,
        seed: int,
        min_operator_data: int = 10,
        min_operator_share: float = 0.0,
        sampler_iterations: int = SAMPLER_ITERATIONS,
        sampler_restarts: int = SAMPLER_RESTARTS,
        sampler_warm_iterations: int = SAMPLER_WARM_ITERATIONS,
    ) -> None:
        self.world = world
        self.classifier = classifier
        self.seed = seed
        self.min_operator_data = min_operator_data
        self.min_operator_share = min_operator_share
        self.sampler_iterations = sampler_iterations
        self.sampler_restarts = sampler_restarts
        self.sampler_warm_iterations = sampler_warm_iterations
        self.dataset = AtomDataset()
        self.transitions: list[Transition] = []
        self.models: Models | None = None
        #: the last retraining's operators with the transitions each was learned from
        #: (not saved: retraining a resumed run's data gives them again)
        self.partitions: tuple[Partition, ...] = ()
        # the last retraining's fits: most episodes leave some predicates' labels and some
        # partitions' transitions unchanged, and refitting those would give the same models;
        # the samplers' memory also holds what warm starts continue from (checkpointed)
        self.classifier_cache: FitCache[PredicateClassifier] = FitCache()
        self.sampler_memory = SamplerMemory()
        # each transition state's atoms under the models that did not change (not saved:
        # a resumed run recomputes them, to the same sets)
        self.abstractions = AbstractionCache()

    def retrain(self) -> Models:
        """Classifiers, then operators under them, then samplers. Classifiers are fitted as
        if from scratch (one whose training data did not change since the last retraining
        is reused, which gives the same model as refitting it); samplers continue from the
        last retraining's fit of the same operator (see :class:`SamplerMemory`)."""
        interpretation = train_classifiers(
            self.dataset,
            self.world.predicates,
            self.classifier,
            self.seed,
            self.classifier_cache,
            previous=self.models.interpretation if self.models is not None else None,
        )
        partitions = learn_operators(
            self.transitions,
            self.world.predicates,
            interpretation,
            self.min_operator_data,
            self.abstractions,
            self.min_operator_share,
        )
        self.partitions = tuple(partitions)
        operators = learn_samplers(
            partitions,
            self.seed,
            self.sampler_iterations,
            self.sampler_memory,
            restarts=self.sampler_restarts,
            warm_iter=self.sampler_warm_iterations,
        )
        self.classifier_cache.rotate()
        self.sampler_memory.rotate()
        log.info("retrained: %d labelled atoms, %d operators", len(self.dataset), len(operators))
        self.models = Models(self.world.predicates, interpretation, tuple(operators), self.dataset)
        return self.models

    def planner(self, task_planner: TaskPlanner, config: BilevelConfig) -> BilevelPlanner:
        """A bilevel planner over the current models."""
        models = self.require_models()
        return planner_for(self.world, models, task_planner, config)

    def require_models(self) -> Models:
        if self.models is None:
            raise RuntimeError("the learner has no models yet: call retrain() first")
        return self.models


def planner_for(
    world: WorldView, models: Models, task_planner: TaskPlanner, config: BilevelConfig
) -> BilevelPlanner:
    return BilevelPlanner(
        domain_name=world.name,
        types=world.types,
        predicates=world.predicates,
        operators=models.operators,
        interpretation=models.interpretation,
        simulate=world.simulate,
        planner=task_planner,
        config=config,
    )


def demonstrations(domain: Domain, n: int, seed: int) -> list[Transition]:
    """The transitions of the scripted demonstrations on the first ``n`` demo tasks."""
    transitions: list[Transition] = []
    for task in domain.sample_tasks("demo", n, seed):
        state = task.init
        for action in domain.demonstrate(task):
            nxt = domain.simulate(state, action)
            transitions.append(Transition(state, action, nxt))
            state = nxt
    return transitions


def demonstrated_states(domain: Domain, split: str, n: int, seed: int) -> list[State]:
    """The initial states of the first ``n`` tasks of ``split`` and every state their
    scripted demonstrations reach, in order (the scenes a classifier is checked on)."""
    states: list[State] = []
    for task in domain.sample_tasks(split, n, seed):
        state = task.init
        states.append(state)
        for action in domain.demonstrate(task):
            state = domain.simulate(state, action)
            states.append(state)
    return states
