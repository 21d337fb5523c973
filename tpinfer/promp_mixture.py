"""The thesis' ProMP benchmark: Ewerton et al. 2015's mixture of interaction ProMPs, K chosen in fit.

:class:`tpinfer.InteractionProMP` with ``n_components = K > 1`` is the mixture
(chapter 4, eq 4.2 per component, responsibilities from each component's
likelihood of the observed human movement). Ewerton fixed K by hand; here K
is chosen inside :meth:`MixtureInteractionProMP.fit` from the training
demonstrations only:

- **Score.** Leave-one-out: for every training demonstration k and every
  candidate K in ``1..max_components`` (K <= N - 2, so each fold keeps more
  demonstrations than components), the mixture is fitted on the other N - 1
  and predicts demonstration k's robot movement from its human movement
  (eq 4.2, responsibility-weighted); the score is the robot RMSE.
- **Choice.** The one-standard-error rule (Hastie, Tibshirani, Friedman,
  *Elements of Statistical Learning* §7.10): the smallest K whose mean
  leave-one-out RMSE is within one standard error (over the folds) of the
  lowest mean. A component that only splits noise does not lower the held-out
  error by more than its own spread, so K = 1 stays when the demonstrations
  show one interaction pattern.

The mixture's EM seed is fixed once from ``random_state``, so every fold and
the final fit use the same initialisation draws (deterministic per seed).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from tpinfer._validate import integer
from tpinfer.demonstration import Demonstration, Prediction, as_demo_list, check_demonstrations
from tpinfer.errors import NotFittedError, TPInferError
from tpinfer.params import Params
from tpinfer.promp import InteractionProMP, as_generator


def one_standard_error_choice(scores: np.ndarray) -> int:
    """Index of the smallest candidate whose mean score is within one standard error of the best mean.

    Args:
        scores: (C, N) score of candidate c on fold n (lower is better; inf for a failed fold).
    """
    finite = np.where(np.isfinite(scores), scores, np.nan)
    means = np.array([np.mean(s) if np.all(np.isfinite(s)) else np.inf for s in scores])
    best = int(np.argmin(means))
    if not np.isfinite(means[best]):
        return 0
    n = scores.shape[1]
    se = float(np.nanstd(finite[best], ddof=1) / np.sqrt(n)) if n > 1 else 0.0
    return int(np.flatnonzero(means <= means[best] + se)[0])


class MixtureInteractionProMP(Params):
    """Mixture of interaction ProMPs (Ewerton 2015) with K chosen by leave-one-out on the training set.

    Args:
        max_components: the largest K tried (K = 1 .. max_components, capped at N - 2;
            with 3 demonstrations only K = 1).
        random_state: Generator, int seed or None (seed 0) for the mixture EM.
        n_basis, width, ridge, obs_noise, cov_reg, n_pca: as :class:`InteractionProMP`.

    Fitted attributes: ``model_`` (the :class:`InteractionProMP` with the chosen K,
    fitted on all demonstrations), ``n_components_chosen_`` (K),
    ``n_components_`` (components EM left non-empty), ``candidates_`` (the K
    tried), ``loo_rmse_`` (len(candidates_), N) held-out robot RMSE per fold [m].
    """

    def __init__(self, max_components: int = 3, random_state: np.random.Generator | int | None = None, *,
                 n_basis: int = 15, width: float | None = None, ridge: float = 1e-6, obs_noise: float = 1e-5,
                 cov_reg: float = 1e-4, n_pca: int = 5) -> None:
        self.max_components = max_components
        self.random_state = random_state
        self.n_basis = n_basis
        self.width = width
        self.ridge = ridge
        self.obs_noise = obs_noise
        self.cov_reg = cov_reg
        self.n_pca = n_pca
        self._parameters_changed()

    def _parameters_changed(self) -> None:
        """Check the settings (at construction and in ``set_params``)."""
        integer(self.max_components, "max_components", "MixtureInteractionProMP", low=1)
        self._promp(1, 0)  # validates the ProMP settings

    def _promp(self, k: int, seed: int) -> InteractionProMP:
        return InteractionProMP(n_basis=self.n_basis, width=self.width, ridge=self.ridge, obs_noise=self.obs_noise,
                                n_components=k, cov_reg=self.cov_reg, n_pca=self.n_pca, random_state=seed)

    def _fold_rmse(self, k: int, seed: int, train: list[Demonstration], held: Demonstration) -> float:
        try:
            pred = self._promp(k, seed).fit(train).predict(held.human)
        except TPInferError:
            return float("inf")
        return float(np.sqrt(np.mean(np.sum((pred.robot - held.robot) ** 2, axis=1))))

    def fit(self, demos: Sequence[Demonstration]) -> MixtureInteractionProMP:
        """Choose K by leave-one-out (module docstring), then fit the mixture on all ``demos``; return self."""
        demos = as_demo_list(demos)
        check_demonstrations(demos, min_count=2)
        N = len(demos)
        integer(self.max_components, "max_components", "MixtureInteractionProMP", low=1)
        seed = int(as_generator(self.random_state).integers(2**31 - 1))
        cands = list(range(1, max(1, min(int(self.max_components), N - 2)) + 1))
        scores = np.array([[self._fold_rmse(k, seed, demos[:i] + demos[i + 1:], demos[i]) for i in range(N)]
                           for k in cands]) if len(cands) > 1 else np.zeros((1, N))
        choice = cands[one_standard_error_choice(scores)]
        self.model_ = self._promp(choice, seed).fit(demos)
        self.n_components_chosen_ = choice
        self.n_components_ = self.model_.n_components_
        self.candidates_ = tuple(cands)
        self.loo_rmse_ = scores
        return self

    #: It predicts from the first part of a human movement (``predict(..., phase=...)``).
    supports_partial = True

    def predict(self, human, known_frames: Mapping | None = None, *, phase: float | str | None = None,
                sample_dt: float | None = None) -> Prediction:
        """The chosen mixture's prediction (eq 4.2 per component, responsibility-weighted); see
        :meth:`InteractionProMP.predict` (``phase``, ``sample_dt``: a partial observation)."""
        if not hasattr(self, "model_"):
            raise NotFittedError("MixtureInteractionProMP: call fit(demos) before predict")
        return self.model_.predict(human, known_frames, phase=phase, sample_dt=sample_dt)


__all__ = ["MixtureInteractionProMP", "one_standard_error_choice"]
