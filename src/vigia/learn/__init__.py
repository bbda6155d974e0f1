"""Learning a factored model's numbers from recorded runs (EM; docs/learning.md).

:func:`read_runs` reads traces and bags into :class:`Runs`; :func:`fit` runs EM from a model
whose numbers are the prior; :func:`fitted_text` writes the result as a factored file.
"""

from vigia.learn.data import from_trajectories, read_runs
from vigia.learn.em import PRIOR_STRENGTH, Fit, LearnError, Runs, fit, loglik
from vigia.learn.output import fitted_text
from vigia.learn.params import Number

__all__ = ["PRIOR_STRENGTH", "Fit", "LearnError", "Number", "Runs", "fit", "fitted_text",
           "from_trajectories", "loglik", "read_runs"]
