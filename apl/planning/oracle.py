"""The oracle: bilevel planning over a domain's reference operators and its expert's
interpretation, which ``apl plan --oracle`` and ``check_domain`` run."""

from __future__ import annotations

from apl.domain import Domain
from apl.planning.bilevel import BilevelConfig, BilevelPlanner
from apl.planning.planner import TaskPlanner


def oracle_planner(domain: Domain, planner: TaskPlanner, config: BilevelConfig) -> BilevelPlanner:
    """A bilevel planner over the domain's reference operators and expert interpretations."""
    return BilevelPlanner(
        domain_name=domain.name,
        types=domain.types,
        predicates=domain.predicates,
        operators=domain.reference_operators(),
        interpretation=domain.expert_interpretation(),
        simulate=domain.simulate,
        planner=planner,
        config=config,
    )
