"""The shared-sparsity program (Eq. 3) against independent SVMs and its shared-support limit."""

from __future__ import annotations

import numpy as np
import pytest

from drake_place.learning import IndependentSvms, MakeStabilityModel, SharedSparsitySvm
from optimization.shared_sparsity_program import (
    BuildSharedSparsityProgram,
    SolveSharedSparsity,
)


def _TaskData(seed: int, n_tasks: int = 3, rows: int = 120, d: int = 8, shared: int = 3):
    """Rows of n_tasks tasks whose labels depend on the first `shared` features (with task-own
    weights) plus label noise; the other features are noise."""
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n_tasks * rows, d))
    tasks = np.repeat(np.arange(n_tasks), rows)
    weights = np.zeros((n_tasks, d))
    weights[:, :shared] = rng.uniform(0.5, 2.0, size=(n_tasks, shared)) * rng.choice(
        [-1, 1], size=(n_tasks, shared)
    )
    margin = np.einsum("nd,nd->n", X, weights[tasks]) + 0.3 * rng.normal(size=len(X))
    return X, margin > 0, tasks


def test_tiny_lambdas_reproduce_independent_linear_svms():
    X, y, tasks = _TaskData(0, rows=240)
    train = np.arange(len(X)) % 2 == 0
    X, y, tasks, X_test, y_test, tasks_test = (
        X[train],
        y[train],
        tasks[train],
        X[~train],
        y[~train],
        tasks[~train],
    )
    shared = SharedSparsitySvm(C=1.0, lambda_s=1e-7, lambda_b=1e-7).fit(X, y, tasks=tasks)
    independent = IndependentSvms(kernel="linear", C=1.0, tol=1e-7).fit(X, y, tasks=tasks)
    # Same optimisation problem (libsvm's SVC solves Eq. 2 per task): same weights, decisions.
    np.testing.assert_allclose(shared.forms_.weights, independent.forms_.weights, atol=2e-3)
    agree = np.sign(shared.decision_function(X_test, tasks_test)) == np.sign(
        independent.decision_function(X_test, tasks_test)
    )
    assert agree.mean() > 0.98
    # The learnt models are good ones, too.
    assert shared.score(X_test, y_test, tasks=tasks_test) > 0.85


def test_lambda_s_zero_is_exactly_independent_svms():
    X, y, tasks = _TaskData(2, n_tasks=2, rows=80, d=5)
    shared = SharedSparsitySvm(C=0.5, lambda_s=0.0, lambda_b=3.0).fit(X, y, tasks=tasks)
    independent = IndependentSvms(kernel="linear", C=0.5, tol=1e-8).fit(X, y, tasks=tasks)
    assert np.abs(shared.B_).max() < 1e-12
    np.testing.assert_allclose(shared.forms_.weights, independent.forms_.weights, atol=1e-4)
    np.testing.assert_allclose(shared.forms_.intercepts, independent.forms_.intercepts, atol=1e-4)


def test_huge_lambda_s_gives_shared_support_across_tasks():
    X, y, tasks = _TaskData(3, n_tasks=4, rows=100, d=10, shared=3)
    model = SharedSparsitySvm(C=1.0, lambda_s=1e6, lambda_b=20.0).fit(X, y, tasks=tasks)
    # S is forced to zero: every task's weights are its shared part B_i.
    assert np.abs(model.S_).max() < 1e-6
    np.testing.assert_allclose(model.forms_.weights, model.B_, atol=1e-9)
    # ||B||_{1,inf}: each feature is used by every task or by none.
    support = model.shared_support_
    assert 1 <= support.sum() < X.shape[1]
    per_task = np.abs(model.B_) > 1e-4 * np.abs(model.B_).max()
    for i in range(len(model.tasks_)):
        np.testing.assert_array_equal(per_task[i], support)
    # The informative features are the shared ones.
    assert support[:3].all()


def test_independent_models_use_features_the_shared_ones_do_not():
    """Without the l1,inf pressure (tiny lambdas) the support is not shared: noise features get
    nonzero weights in some tasks (the contrast to the test above)."""
    X, y, tasks = _TaskData(3, n_tasks=4, rows=100, d=10, shared=3)
    model = SharedSparsitySvm(C=1.0, lambda_s=1e-7, lambda_b=1e-7).fit(X, y, tasks=tasks)
    theta = model.forms_.weights
    assert (np.abs(theta[:, 3:]) > 1e-3).any()


def test_program_is_built_from_matrix_constraints_not_rows():
    X, y, tasks = _TaskData(4, n_tasks=3, rows=200, d=6)
    prog, variables = BuildSharedSparsityProgram(
        X, np.where(y, 1.0, -1.0), tasks, 3, np.ones(len(X)), 1.0, 1.0
    )
    # theta = S + B, |S| <= U, |B| <= m, xi >= 0, and one hinge block per task.
    assert len(prog.GetAllConstraints()) == 4 + 3
    assert prog.num_vars() == 4 * 3 * 6 + 3 + len(X) + 6
    assert variables["theta"].shape == (3, 6)


def test_program_rejects_a_task_of_one_label():
    X, y, tasks = _TaskData(5, n_tasks=2, rows=30, d=4)
    y = y.copy()
    y[tasks == 1] = True
    with pytest.raises(ValueError, match="task 1 lacks rows of both labels"):
        SolveSharedSparsity(X, np.where(y, 1.0, -1.0), tasks, 2, np.ones(len(X)), 1.0, 1.0)


def test_one_label_task_gets_a_constant_and_no_vote():
    X, y, tasks = _TaskData(6, n_tasks=3, rows=60, d=4)
    y = y.copy()
    y[tasks == 2] = False
    model = SharedSparsitySvm(C=1.0).fit(X, y, tasks=tasks)
    np.testing.assert_array_equal(model.decision_function(X[:5], np.full(5, 2)), -np.ones(5))
    assert model.vote_scales_[2] == 0 and np.all(model.vote_scales_[:2] > 0)


def test_subsampling_per_task_is_seeded_and_keeps_both_labels():
    X, y, tasks = _TaskData(7, n_tasks=2, rows=150, d=4)
    a = SharedSparsitySvm(max_rows_per_task=40, random_state=3).fit(X, y, tasks=tasks)
    b = SharedSparsitySvm(max_rows_per_task=40, random_state=3).fit(X, y, tasks=tasks)
    assert a.n_rows_used_ == 80
    np.testing.assert_array_equal(a.forms_.weights, b.forms_.weights)


def test_shared_model_is_linear_only():
    with pytest.raises(ValueError, match="linear only"):
        MakeStabilityModel("shared", "poly")
    assert isinstance(MakeStabilityModel("shared", "linear", C=2.0), SharedSparsitySvm)
