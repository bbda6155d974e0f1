"""The navigators the bench compares, each a decisor run by the same Supervisor and adapter.

- ``vigia``: vigia's supervisor with a decision strategy (MLS, the paper's choice, by default;
  QMDP, POLICY, any of :data:`vigia.decision.STRATEGIES`);
- ``nav2``: Nav2's default tree (:class:`vigia.decision.nav2.Nav2Tree`), reading the stack's error
  codes and running Nav2's behaviors through the stack;
- ``nav2+``: the same tree with vigia's other recoveries (NP with marking, GO, RL, SH) added to its
  round robin (each after one of Nav2's) and retries for as many turns of it as Nav2's tree has of
  its own (12), so what is left to vigia is choosing, not having more actions;
- ``round-robin``: vigia's seven actions in a fixed order, the next recovery on any symptom after
  Follow Path, no belief (:class:`vigia.sim.baselines.RoundRobinRecovery`): Table 2's recoveries
  NP, RL, GO, MA, SH in turn, then GU (the task given up) at the next symptom.

None has a loop of its own: the Supervisor ticks, the adapter runs the stack, each decisor decides
from the belief or from what it has observed (:meth:`vigia.decision.Decisor.observe`).
"""

from __future__ import annotations

from vigia.core.alpha import AlphaVectors
from vigia.core.telemetry import ReportsStack
from vigia.decision import STRATEGIES, Decisor, solved_decisor
from vigia.decision.nav2 import PLUS_ROUND_ROBIN, ROUND_ROBIN, Nav2Tree
from vigia.errors import ConfigError, UnknownNameError
from vigia.model import POMDP
from vigia.sim.baselines import RoundRobinRecovery

NAVIGATORS: tuple[str, ...] = ("vigia", "nav2", "nav2+", "round-robin")
#: The round-robin baseline's cycle: Table 2's recoveries in the table's order.
CYCLE: tuple[str, ...] = ("NP", "RL", "GO", "MA", "SH")


def check_navigator(name: str, decisor: str | None = None) -> None:
    """Refuse an unknown navigator or strategy, or a strategy for a baseline (typed errors)."""
    if name not in NAVIGATORS:
        raise UnknownNameError("navigator", name, NAVIGATORS)
    if decisor is not None and name != "vigia":
        raise ConfigError(f"--decisor picks vigia's strategy; the {name} navigator has its own "
                          "(leave --decisor out, or use --navigator vigia)")
    if decisor is not None and decisor not in STRATEGIES:
        raise UnknownNameError("strategy", decisor, STRATEGIES)


def make_navigator(name: str, model: POMDP, *, stack: ReportsStack | None = None,
                   decisor: str | None = None, alpha: AlphaVectors | None = None) -> Decisor:
    """The navigator ``name`` as a decisor for ``model``; ``stack`` is the adapter Nav2's tree
    reads error codes from; ``decisor`` (and ``alpha`` for POLICY) pick vigia's strategy."""
    check_navigator(name, decisor)
    if name == "vigia":
        return solved_decisor(decisor or "MLS", model, alpha=alpha)
    if name == "round-robin":
        recoveries = RoundRobinRecovery(model, nominal="FP", recoveries=CYCLE, give_up="GU",
                                        quiet="none", tries=len(CYCLE), forgive=False)
        recoveries.name = name
        return recoveries
    round_robin = PLUS_ROUND_ROBIN if name == "nav2+" else ROUND_ROBIN
    return Nav2Tree(model, round_robin=round_robin, stack=stack, name=name)
