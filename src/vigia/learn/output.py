"""A fit as a factored file: the model's text, each fitted number's expected counts beside it."""

from __future__ import annotations

from collections import defaultdict

from vigia.formats.factored import dump_factored
from vigia.learn.em import Fit


def fitted_text(fit: Fit, sources: str = "") -> str:
    """The fitted model as factored text that :func:`~vigia.formats.factored.parse_factored`
    reads back; after each rule a comment gives its numbers' priors and expected counts, and
    the header lists the numbers the data left undetermined (at the prior)."""
    notes: dict[tuple[str, int], list[str]] = defaultdict(list)
    for n in fit.numbers:
        status = "" if n.determined else "  UNDETERMINED: left at the prior"
        notes[(n.kind, n.rule)].append(
            f"{n.part}: {n.value:.6g} (prior {n.prior:.6g}) from {n.events:.1f} of {n.trials:.1f} "
            f"expected steps{status}")
    undetermined = fit.undetermined
    header = [
        f"fitted by vigia learn from {fit.steps} steps{' of ' + sources if sources else ''}",
        f"prior: the numbers of {fit.prior.source}, {fit.strength:g} pseudo-counts per "
        "distribution",
        f"log-likelihood {fit.loglik[0]:.6g} -> {fit.loglik[-1]:.6g} in {len(fit.loglik) - 1} "
        f"EM iterations{'' if fit.converged else ' (not converged)'}",
        f"{len(fit.numbers) - len(undetermined)} numbers fitted, {len(undetermined)} "
        "undetermined (fewer than 1 expected step informed them; left at the prior):",
        *(f"  {n.name}" for n in undetermined),
    ]
    return dump_factored(fit.model, header=header,
                         notes={key: "\n".join(lines) for key, lines in notes.items()})
