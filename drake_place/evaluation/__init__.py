"""Measuring placements the way the paper did: metrics (R0, P@5, AUC), learning scenarios
(SESO, NENO, SENO, NESO, leave-one-object-out), heuristic baselines, and the experiments that
reproduce Tables I, II, V and VI beside the paper's figures (`RunExperiment`)."""
