"""The shared-sparsity SVM of Sec. V-C (Eq. 3), a scikit-learn estimator.

Per task i (an object-area pair) the weights are theta_i = S_i + B_i: self-owned weights S_i,
penalised by lambda_s ||S||_{1,1} (few per task), and shared weights B_i, penalised by
lambda_b ||B||_{1,inf} = lambda_b sum_j max_i |B_i^j| (a feature is either used by all tasks or
by none). The training program is a Drake MathematicalProgram
(`optimization.shared_sparsity_program`), linear kernel only.

Readings made here:
- Features are standardised with a `StandardScaler` fitted on all training rows (as for the
  other SVMs), so one lambda means the same for every feature.
- The slack penalty of a row is C, times its class weight: with `class_weight="balanced"`
  n_i / (2 n_i,class) within its task i (as `IndependentSvms` does per task); with a dict
  {label: weight}, the weight of its label (1 for a label not in it), as SVC does.
- A task whose training rows all have one label cannot have a bounded bias; it is left out of
  the program and gets a constant decision (+1 or -1), and no vote (as in `IndependentSvms`).
- `max_rows_per_task`: at most this many training rows per task, drawn at random with
  `random_state` (None: all rows).
- At test time, rows of a known task use theta_i; unseen tasks (and `tasks=None`) use the vote
  of all tasks described in `drake_place.learning.svm`.
"""

from __future__ import annotations

import numpy as np

from drake_place.learning.forms import QuadraticForms
from drake_place.learning.svm import PlacementSvmBase, TaskIndex


def _StratifiedSubset(
    rows: np.ndarray, positive: np.ndarray, size: int, rng: np.random.Generator
) -> np.ndarray:
    """`size` of `rows`, at random, keeping the fraction of positives (and at least one row of
    each label), sorted."""
    pos, neg = rows[positive], rows[~positive]
    n_pos = int(np.clip(round(size * len(pos) / len(rows)), 1, min(len(pos), size - 1)))
    n_neg = min(size - n_pos, len(neg))
    pick = [rng.choice(pos, n_pos, replace=False), rng.choice(neg, n_neg, replace=False)]
    return np.sort(np.concatenate(pick))


class SharedSparsitySvm(PlacementSvmBase):
    """Eq. 3: sum_i (1/2 ||theta_i||^2 + C sum_j xi_ij) + lambda_s ||S||_{1,1}
    + lambda_b ||B||_{1,inf}, theta_i = S_i + B_i, hinge constraints per row.

    Learnt (beyond `PlacementSvmBase`'s): `S_`, `B_` (n_tasks, d), `intercepts_` (n_tasks,),
    `shared_support_` (bool (d,), features with max_i |B_i^j| > 1e-6 max |B|), `solve_s_`.
    Defaults lambda_s = 1, lambda_b = 10 are the best of a small grid on NENO-style splits of
    the single-object dataset (drake_place/models/README.md); with lambda_s >= lambda_b, S = 0
    (a weight always costs less in B)."""

    def __init__(
        self,
        C: float = 1.0,
        *,
        lambda_s: float = 1.0,
        lambda_b: float = 10.0,
        class_weight: str | dict | None = None,
        max_rows_per_task: int | None = None,
        solver: str = "clarabel",
        tol: float = 1e-8,
        random_state: int = 0,
    ):
        self.C = C
        self.lambda_s = lambda_s
        self.lambda_b = lambda_b
        self.class_weight = class_weight
        self.max_rows_per_task = max_rows_per_task
        self.solver = solver
        self.tol = tol
        self.random_state = random_state

    def fit(
        self, X: np.ndarray, y: np.ndarray, tasks: np.ndarray | None = None
    ) -> SharedSparsitySvm:
        # Imported here: `drake-place --help` imports this module; the solver is slow to load.
        from optimization.shared_sparsity_program import SolveSharedSparsity

        X, labels, y = self._ValidateFit(X, y)
        tasks = TaskIndex(tasks, len(X))
        if tasks is None:
            tasks = np.zeros(len(X), dtype=np.int64)
        if not (self.class_weight in (None, "balanced") or isinstance(self.class_weight, dict)):
            raise ValueError(
                f"class_weight {self.class_weight!r}: expected None, 'balanced' or a dict"
            )
        Z = self._FitScaler(X)
        self.tasks_, index = np.unique(tasks, return_inverse=True)
        n_tasks, d = len(self.tasks_), Z.shape[1]
        rng = np.random.default_rng(self.random_state)
        usable = np.array([y[index == k].any() and not y[index == k].all() for k in range(n_tasks)])
        if not usable.any():
            raise ValueError("SharedSparsitySvm.fit: every task's labels are all of one class")
        rows, costs = [], []
        for k in np.flatnonzero(usable):
            task_rows = np.flatnonzero(index == k)
            if self.max_rows_per_task is not None and len(task_rows) > self.max_rows_per_task:
                task_rows = _StratifiedSubset(task_rows, y[task_rows], self.max_rows_per_task, rng)
            cost = np.full(len(task_rows), float(self.C))
            if self.class_weight == "balanced":
                positive = y[task_rows]
                for label in (True, False):
                    count = np.sum(positive == label)
                    cost[positive == label] *= len(task_rows) / (2.0 * max(count, 1))
            elif isinstance(self.class_weight, dict):
                for label, weight in self.class_weight.items():
                    cost[labels[task_rows] == label] *= float(weight)
            rows.append(task_rows)
            costs.append(cost)
        rows = np.concatenate(rows)
        program_task = np.cumsum(usable) - 1  # Task k -> its index among the usable tasks.
        solution = SolveSharedSparsity(
            Z[rows],
            np.where(y[rows], 1.0, -1.0),
            program_task[index[rows]],
            int(usable.sum()),
            np.concatenate(costs),
            float(self.lambda_s),
            float(self.lambda_b),
            solver=self.solver,
            tolerance=self.tol,
        )
        self.S_ = np.zeros((n_tasks, d))
        self.B_ = np.zeros((n_tasks, d))
        self.intercepts_ = np.array([1.0 if y[index == k].all() else -1.0 for k in range(n_tasks)])
        self.S_[usable] = solution.S
        self.B_[usable] = solution.B
        self.intercepts_[usable] = solution.b
        self.solve_s_ = solution.solve_s
        self.n_rows_used_ = len(rows)
        self.forms_ = QuadraticForms(self.S_ + self.B_, self.intercepts_)
        self._SetShared()
        self._SetVote(Z, usable)
        return self

    def _SetShared(self) -> None:
        peak = np.abs(self.B_).max(axis=0)
        self.shared_support_ = peak > 1e-6 * max(float(peak.max()), 1e-300)

    def _ExtraArrays(self, prefix: str) -> dict[str, np.ndarray]:
        return {f"{prefix}S": self.S_, f"{prefix}B": self.B_}

    def _ImportExtra(self, arrays: dict[str, np.ndarray], prefix: str) -> None:
        self.S_ = np.asarray(arrays[f"{prefix}S"])
        self.B_ = np.asarray(arrays[f"{prefix}B"])
        self.intercepts_ = self.forms_.intercepts.copy()
        self._SetShared()
