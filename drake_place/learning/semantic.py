"""The semantic-preference model of Sec. VII-C (Eq. 11-13).

Eq. 11 learns the stability weights theta_s and the semantic weights theta_p in one max-margin
problem, but its cost (1/2 (||theta_s||^2 + ||theta_p||^2) + C (sum xi^s + sum xi^p)) and its
constraints (Eq. 12 on theta_s only, Eq. 13 on theta_p only) separate, so it is two soft-margin
SVMs, as the paper says ("to learn theta_s and theta_p respectively"). The semantic one is
`SemanticSvm`: a soft-margin SVM on the 801 semantic features phi_p of an (object, base) pair,
labelled by semantic correctness (preference grade >= 2), with log psi_p = theta_p . phi_p + b.
We keep a bias b (the OCR of Eq. 12-13 shows none; Eq. 2 has one) and standardise the features
as for the stability SVMs; the polynomial kernel (Table VI) is available too.
"""

from __future__ import annotations

from drake_place.learning.svm import JointSvm


class SemanticSvm(JointSvm):
    """Soft-margin SVM on semantic features (Eq. 13); the parameters of `JointSvm`."""
