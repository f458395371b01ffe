"""The posterior of the unknowns given the evidence, up to a constant:

    log p(theta | evidence) = log prior(theta) - 1/2 sum_i ((m_i(theta) - y_i) / sigma_i)^2

with m_i the metric the forward model predicts for evidence item i, y_i its value and sigma_i
its standard error (independent Gaussian errors). A rest heading (evidence.WRAPPED) is an
angle of a pose, known only modulo 2 pi: its prediction is taken on the branch nearest the
given value, m_i - y_i wrapped into [-pi, pi) (+179 deg against -179 deg: 2 deg apart, not
358). A heading change is the integral of the yaw rate over the run and a spin may exceed
2 pi: it is compared as it is. A run without a result (no contact, a
failed collision solve, ...) has likelihood 0, and so has one whose physics is not valid
(README, "What valid means") unless ``include_invalid``: the evidence says that a collision
happened which the model describes. Both are counted, by reason, for the report.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from pitsim.results import status_text
from pitsim.studies.reconstruct.evidence import EvidenceFile
from pitsim.studies.reconstruct.forward import ForwardModel

__all__ = ["Posterior"]

STATUS_OK = 0


class Posterior:
    """Vectorised log posterior, as emcee calls it with ``vectorize=True``: rows of SI
    unknowns in, rows of (log posterior, the predicted evidence...) out (emcee keeps the
    predictions as blobs)."""

    def __init__(self, evidence: EvidenceFile, forward: ForwardModel,
                 include_invalid: bool = False):
        self.evidence = evidence
        self.forward = forward
        self.include_invalid = include_invalid
        self.columns = [evidence.metric_names.index(n) for n in evidence.names]
        self.validity = evidence.metric_names.index("validity")
        self.wrapped = evidence.wrapped
        self.without_result: Counter[str] = Counter()
        self.invalid = 0
        self.outside_prior = 0

    def predictions(self, metrics: np.ndarray) -> np.ndarray:
        """The evidence items' predictions of each run's metrics; a rest heading on the
        branch nearest its given value."""
        predicted = metrics[:, self.columns]
        if self.wrapped.any():
            given = self.evidence.values[self.wrapped]
            residual = np.mod(predicted[:, self.wrapped] - given + np.pi, 2 * np.pi) - np.pi
            predicted[:, self.wrapped] = given + residual
        return predicted

    def log_likelihood(self, status: np.ndarray, metrics: np.ndarray) -> np.ndarray:
        """Gaussian log likelihood of each run's metrics; -inf for a run that does not count
        (and counted by its reason)."""
        z = (self.predictions(metrics) - self.evidence.values) / self.evidence.sigmas
        out = -0.5 * np.sum(z * z, axis=1)
        failed = status != STATUS_OK
        self.without_result.update(status_text(int(s)) for s in status[failed])
        if not self.include_invalid:
            invalid = ~failed & (metrics[:, self.validity] != 0)
            self.invalid += int(invalid.sum())
            failed |= invalid
        out[failed | ~np.isfinite(out)] = -np.inf
        return out

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        out = np.full((len(theta), 1 + len(self.columns)), np.nan)
        out[:, 0] = -np.inf
        prior = self.evidence.log_prior(theta)
        inside = np.isfinite(prior)
        self.outside_prior += int((~inside).sum())
        if inside.any():
            status, metrics = self.forward(theta[inside])
            out[inside, 0] = prior[inside] + self.log_likelihood(status, metrics)
            out[inside, 1:] = self.predictions(metrics)
        return out
