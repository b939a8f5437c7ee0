"""The placement ILP of Sec. VII-D (Eq. 14-18) as a Drake MathematicalProgram.

Variables, in this order: t_c for each kept direct candidate c (object i, configuration j, area r,
location k), s_c for each kept stacked candidate (i, j on object r in configuration t, location k),
and, with `allow_unplaced`, one u_i per object (1 = object i left unplaced). They are binary, or
continuous in [0, 1] for the LP relaxation (`relaxed=True`). Drake minimises, so the cost is
-(sum w_c t_c + sum w_c s_c) + unplaced_penalty * sum u_i.

Constraint families, each built as one scipy.sparse matrix and added by `AddSparseRows` (a few
bindings per family, each over only the variables its rows use, because Drake's ClpSolver reserves
rows x variables per binding; one row is never one Python call):

- "coverage" (Eq. 15): sum of object i's t and s (+ u_i) = 1, per object.
- "chain_stacking" (Eq. 14): per base (r, t) that some s_c rests on,
  sum_{s_c on (r, t)} s_c - (t and s variables placing r in configuration t) <= 0:
  at most one object on r, and only if r itself is placed in configuration t by a candidate
  that `carries_pile`.
- "one_per_location" (Eq. 16): sum of t at area r, location k <= 1 (where two objects compete).
- "non_overlap" (Eq. 17): lattice cliques, or every pair with `non_overlap="pairs"`; with cliques,
  "non_overlap_pairs" rows are added lazily by `SeparateOverlaps` for thin overlaps no lattice
  point catches (see optimization.footprint_conflicts).
- Acyclicity needs no rows: stacked candidates against the stacking order are never made into
  variables (see optimization.candidate_pruning).

The program also keeps those matrices (`row_blocks`, and `LinearData` stacked), so that solvers
working on matrices (HiGHS, the column generation LP of optimization.column_generation, rounding
and polish) need not read 118k variables' bindings back out of `prog`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from pydrake.solvers import MathematicalProgram

from optimization.candidate_pruning import PruneCandidates, PrunedCandidates
from optimization.column_generation import MAX_BINDING_ENTRIES, AddSparseRowBlocks
from optimization.footprint_conflicts import (
    LatticeCliques,
    OverlappingPairs,
    OverlappingPairsAmong,
    PairsOutsideCliques,
)
from optimization.milp_translation import LinearProgramData
from optimization.placement_problem import DirectCandidates, PlacementProblem, StackedCandidates
from optimization.plan import PlacementInfeasibleError

NON_OVERLAP_MODES = ("cliques", "cliques+pairs", "pairs")


@dataclass(frozen=True)
class ProgramOptions:
    """How the program is built. Every field has a safe default."""

    # Keep the top_k best candidates per (object, base) pair; None keeps all.
    top_k: int | None = 10
    # Relax the binaries to continuous variables in [0, 1] (the LP relaxation).
    relaxed: bool = False
    # Replace full coverage (= 1) by "at most once", paying unplaced_penalty per unplaced object.
    allow_unplaced: bool = False
    # Objective units (log-potential) lost for each unplaced object; must be >= 0.
    unplaced_penalty: float = 100.0
    # Non-overlap rows: "cliques" (lattice cliques; the overlapping pairs no clique holds are
    # separated lazily by the solvers), "cliques+pairs" (lattice cliques and those pairs up front)
    # or "pairs" (one row per overlapping pair, all up front, as in the paper).
    non_overlap: str = "cliques"
    # Lattice spacing (m) of the clique rows.
    lattice_spacing_m: float = 0.05
    # Footprints overlapping by no more than this (m) along some axis do not conflict.
    overlap_tolerance_m: float = 1e-6

    def __post_init__(self) -> None:
        if self.non_overlap not in NON_OVERLAP_MODES:
            raise ValueError(
                f"non_overlap must be one of {NON_OVERLAP_MODES}, got {self.non_overlap!r}"
            )
        if self.unplaced_penalty < 0:
            raise ValueError(f"unplaced_penalty must be >= 0, got {self.unplaced_penalty}")
        if self.top_k is not None and self.top_k < 1:
            raise ValueError(f"top_k must be a positive integer or None, got {self.top_k}")


@dataclass(eq=False)
class PlacementProgram:
    """A built placement program and the map from its variables back to candidates."""

    prog: MathematicalProgram
    problem: PlacementProblem
    options: ProgramOptions
    pruned: PrunedCandidates
    # The kept candidates; row c of `direct` is variable t[c], of `stacked` is s[c]. Their rows in
    # the problem given are pruned.direct_rows[c] and pruned.stacked_rows[c].
    direct: DirectCandidates
    stacked: StackedCandidates
    t: np.ndarray  # decision variables
    s: np.ndarray
    u: np.ndarray
    # Objective coefficients to maximise, aligned with `variables`.
    weight: np.ndarray
    # Placed footprints of the kept direct candidates: centre (nt, 2) m, half extents (nt, 2) m,
    # yaw (nt,) rad.
    p_xy: np.ndarray
    half_extents: np.ndarray
    yaw: np.ndarray
    # Constraint family name -> number of rows (lazily added rows are counted as they come).
    family_rows: dict[str, int] = field(default_factory=dict)
    # Pairs (a, b) of t indices already written as pair rows (key a * nt + b).
    pair_keys: set[int] = field(default_factory=set)
    # (nt, q) 0/1: which lattice cliques each direct candidate is in (None unless "cliques").
    clique_membership: sp.csr_matrix | None = None
    build_seconds: float = 0.0
    # The rows of every family as added to `prog`, in order: (A over `variables`, lb, ub).
    row_blocks: list[tuple[sp.csr_matrix, np.ndarray, np.ndarray]] = field(default_factory=list)
    _data: LinearProgramData | None = field(default=None, repr=False)
    _rank: np.ndarray | None = field(default=None, repr=False)  # by weight within each object

    @property
    def variables(self) -> np.ndarray:
        """All decision variables, in program order: t, then s, then u."""
        return np.concatenate([self.t, self.s, self.u])

    def AddRows(self, name: str, A: sp.spmatrix, bound: float, equality: bool = False) -> None:
        """Adds the constraint family `name`, A x <= bound (== bound with `equality`) over
        `variables`, to `prog` (see AddSparseRows) and to the program's own matrices."""
        A = sp.csr_matrix(A)
        if A.shape[0] == 0:
            return
        AddSparseRows(self.prog, name, A, bound, self.variables, equality)
        lower = np.full(A.shape[0], bound if equality else -np.inf)
        self.row_blocks.append((A, lower, np.full(A.shape[0], float(bound))))
        self.family_rows[name] = self.family_rows.get(name, 0) + A.shape[0]
        self._data = None

    def LinearData(self) -> LinearProgramData:
        """The program as matrices, as TranslateLinearProgram(prog) reads them (rows in the order
        the families were added), from the sparse matrices the families were built from rather
        than from prog's bindings: c = -weight, the rows of `row_blocks`, bounds [0, 1], integral
        unless relaxed. Made again only after rows are added."""
        if self._data is None:
            n = self.num_variables
            blocks = self.row_blocks
            self._data = LinearProgramData(
                c=-self.weight,
                c0=0.0,
                A=sp.vstack([b[0] for b in blocks], format="csr")
                if blocks
                else sp.csr_matrix((0, n)),
                row_lb=np.concatenate([b[1] for b in blocks]) if blocks else np.zeros(0),
                row_ub=np.concatenate([b[2] for b in blocks]) if blocks else np.zeros(0),
                var_lb=np.zeros(n),
                var_ub=np.ones(n),
                integrality=np.full(n, 0 if self.options.relaxed else 1, dtype=np.int64),
                variables=self.variables,
            )
        return self._data

    def TopCandidates(self, m: int) -> np.ndarray:
        """(num_variables,) bool: each object's m candidates (t and s) of highest weight, and
        every unplaced slack u_i."""
        if self._rank is None:
            owner = np.concatenate([self.direct.object_index, self.stacked.object_index])
            order = np.lexsort((-self.weight[: len(owner)], owner))
            first = np.r_[True, owner[order][1:] != owner[order][:-1]]
            start = np.maximum.accumulate(np.where(first, np.arange(len(order)), 0))
            self._rank = np.zeros(self.num_variables, dtype=np.int64)  # 0 for every u_i
            self._rank[order] = np.arange(len(order)) - start
        return self._rank < m

    @property
    def num_variables(self) -> int:
        return len(self.t) + len(self.s) + len(self.u)

    @property
    def num_constraints(self) -> int:
        return int(sum(self.family_rows.values()))

    def Objective(self, x: np.ndarray) -> float:
        """The (maximised) objective at x, aligned with `variables`."""
        return float(self.weight @ x)

    def SeparateOverlaps(
        self, x: np.ndarray, used_tolerance: float = 1e-6, violation_tolerance: float = 1e-5
    ) -> int:
        """Lazy rows of Eq. 17 for `non_overlap="cliques"`: adds a pair row t_a + t_b <= 1 for
        every pair of overlapping direct candidates that x (aligned with `variables`) both uses
        (x > used_tolerance), that no lattice clique holds and that has no row yet (violated or
        not, so that fewer rounds are needed). Returns how many of those rows x violates by more
        than violation_tolerance (0: x satisfies every pair of Eq. 17, up to LP accuracy)."""
        nt = len(self.t)
        if self.options.non_overlap != "cliques" or nt == 0:
            return 0
        x = np.asarray(x, dtype=np.float64)
        pairs = OverlappingPairsAmong(
            np.flatnonzero(x[:nt] > used_tolerance),
            self.direct.area_index,
            self.direct.object_index,
            self.p_xy,
            self.half_extents,
            self.yaw,
            self.options.overlap_tolerance_m,
        )
        keys = pairs[:, 0] * nt + pairs[:, 1]
        new = ~np.isin(keys, np.fromiter(self.pair_keys, np.int64, len(self.pair_keys)))
        if self.clique_membership is not None and np.any(new):
            a, b = pairs[new, 0], pairs[new, 1]
            shared = self.clique_membership[a].multiply(self.clique_membership[b]).sum(axis=1)
            new[np.flatnonzero(new)[np.asarray(shared).reshape(-1) > 0]] = False
        pairs, keys = pairs[new], keys[new]
        if len(pairs) == 0:
            return 0
        self.pair_keys.update(keys.tolist())
        self.AddRows("non_overlap_pairs", _pair_rows(pairs, self.num_variables), 1.0)
        return int(np.sum(x[pairs[:, 0]] + x[pairs[:, 1]] > 1.0 + violation_tolerance))


def AddSparseRows(
    prog: MathematicalProgram,
    name: str,
    A: sp.spmatrix,
    bound: float,
    x: np.ndarray,
    equality: bool = False,
    max_entries: int = MAX_BINDING_ENTRIES,
) -> int:
    """Adds rows A x <= bound (== bound with `equality`) from a sparse A, described as `name`:
    one binding per block of rows, each over only the variables its rows use (see
    optimization.column_generation.AddSparseRowBlocks). Returns the number of bindings added."""
    lower = bound if equality else -np.inf
    return len(AddSparseRowBlocks(prog, A, lower, bound, x, name, max_entries))


def _incidence(rows, cols, shape, values=1.0) -> sp.csc_matrix:
    values = np.broadcast_to(np.asarray(values, dtype=np.float64), np.shape(rows))
    A = sp.csc_matrix((values, (rows, cols)), shape=shape)
    A.sum_duplicates()
    return A


def _pair_rows(pairs: np.ndarray, n_vars: int) -> sp.csc_matrix:
    rows = np.repeat(np.arange(len(pairs)), 2)
    return _incidence(rows, pairs.reshape(-1), (len(pairs), n_vars))


def _coverage_matrix(n_objects, d_obj, s_obj, allow_unplaced) -> sp.csc_matrix:
    n_u = n_objects if allow_unplaced else 0
    rows = np.concatenate([d_obj, s_obj, np.arange(n_u)])
    return _incidence(rows, np.arange(len(rows)), (n_objects, len(rows)))


def _chain_matrix(problem, direct, stacked, n_vars) -> sp.csc_matrix:
    """Rows per base (r, t) used by some s; +1 on the s resting on it, -1 on r's placements in
    configuration t that can carry a pile (its t and s variables flagged `carries_pile`)."""
    max_config = int(problem.NumConfigurations().max())
    nt = len(direct)
    keys, s_row = np.unique(
        stacked.base_object * max_config + stacked.base_configuration, return_inverse=True
    )
    placed_key = np.concatenate(
        [
            direct.object_index * max_config + direct.configuration,
            stacked.object_index * max_config + stacked.configuration,
        ]
    )
    position = np.minimum(np.searchsorted(keys, placed_key), len(keys) - 1)
    hit = keys[position] == placed_key
    hit &= np.concatenate([direct.carries_pile, stacked.carries_pile])
    rows = np.concatenate([s_row.reshape(-1), position[hit]])
    cols = np.concatenate([nt + np.arange(len(stacked)), np.flatnonzero(hit)])
    values = np.concatenate([np.ones(len(stacked)), -np.ones(int(hit.sum()))])
    return _incidence(rows, cols, (len(keys), n_vars), values)


def _location_matrix(direct, n_vars) -> sp.csc_matrix:
    """Rows per (area, location) where candidates of at least two objects compete."""
    max_loc = int(direct.location.max()) + 1
    _, row = np.unique(direct.area_index * max_loc + direct.location, return_inverse=True)
    row = row.reshape(-1)
    n_rows = int(row.max()) + 1
    first_obj = np.full(n_rows, -1)
    first_obj[row[::-1]] = direct.object_index[::-1]
    mixed = np.zeros(n_rows, dtype=bool)
    np.logical_or.at(mixed, row, direct.object_index != first_obj[row])
    take = mixed[row]
    new_row = (np.cumsum(mixed) - 1)[row[take]]
    return _incidence(new_row, np.flatnonzero(take), (int(mixed.sum()), n_vars))


def _non_overlap_matrix(program_parts, options, n_vars) -> tuple[sp.csc_matrix, sp.csr_matrix]:
    """The rows of Eq. 17 and the (q, nt) lattice cliques (empty for "pairs")."""
    area, owner, p_xy, half, yaw = program_parts
    if options.non_overlap == "pairs":
        pairs = OverlappingPairs(area, owner, p_xy, half, yaw, options.overlap_tolerance_m)
        return _pair_rows(pairs, n_vars), sp.csr_matrix((0, len(area)))
    cliques = LatticeCliques(
        area, owner, p_xy, half, yaw, options.lattice_spacing_m, options.overlap_tolerance_m
    )
    rows = _incidence(*cliques.nonzero(), (cliques.shape[0], n_vars))
    if options.non_overlap == "cliques":
        return rows, cliques
    pairs = OverlappingPairs(area, owner, p_xy, half, yaw, options.overlap_tolerance_m)
    pair_rows = _pair_rows(PairsOutsideCliques(pairs, cliques), n_vars)
    return sp.vstack([rows, pair_rows], format="csc"), cliques


def MissingObjects(problem: PlacementProblem, pruned: PrunedCandidates) -> list[str]:
    """Names of objects with no candidate at all (neither on an area nor on another object)."""
    has = np.zeros(len(problem.objects), dtype=bool)
    has[problem.direct.object_index[pruned.direct_rows]] = True
    has[problem.stacked.object_index[pruned.stacked_rows]] = True
    return [o.name for o, h in zip(problem.objects, has, strict=True) if not h]


def BuildPlacementProgram(
    problem: PlacementProblem, options: ProgramOptions | None = None
) -> PlacementProgram:
    """Prunes the candidates and builds the program (binary, or relaxed with options.relaxed).

    Raises PlacementInfeasibleError (a ValueError) naming the objects that have no candidate at
    all, unless allow_unplaced."""
    options = options or ProgramOptions()
    start = time.perf_counter()
    if not problem.objects:
        raise ValueError("the placement problem has no objects")
    pruned = PruneCandidates(problem, options.top_k)
    missing = MissingObjects(problem, pruned)
    if missing and not options.allow_unplaced:
        raise PlacementInfeasibleError(
            f"objects {missing} cannot be placed: no candidate puts them on an area or on "
            "another object (pass allow_unplaced=True for a partial plan)",
            unplaced=tuple(missing),
        )
    direct = problem.direct.Subset(pruned.direct_rows)
    stacked = problem.stacked.Subset(pruned.stacked_rows)
    nt, ns = len(direct), len(stacked)
    nu = len(problem.objects) if options.allow_unplaced else 0
    n_vars = nt + ns + nu

    # Variables and objective.
    prog = MathematicalProgram()
    make = prog.NewContinuousVariables if options.relaxed else prog.NewBinaryVariables
    t = make(nt, "t") if nt else np.zeros(0, dtype=object)
    s = make(ns, "s") if ns else np.zeros(0, dtype=object)
    u = make(nu, "u") if nu else np.zeros(0, dtype=object)
    x = np.concatenate([t, s, u])
    if options.relaxed:
        prog.AddBoundingBoxConstraint(np.zeros(n_vars), np.ones(n_vars), x)
    weight = np.concatenate([direct.weight, stacked.weight, np.full(nu, -options.unplaced_penalty)])
    prog.AddLinearCost(-weight, 0.0, x)

    program = PlacementProgram(
        prog=prog,
        problem=problem,
        options=options,
        pruned=pruned,
        direct=direct,
        stacked=stacked,
        t=t,
        s=s,
        u=u,
        weight=weight,
        p_xy=np.zeros((0, 2)),
        half_extents=np.zeros((0, 2)),
        yaw=np.zeros(0),
    )
    # Constraint families, one sparse matrix each.
    n_objects = len(problem.objects)
    program.AddRows(
        "coverage",
        _coverage_matrix(n_objects, direct.object_index, stacked.object_index, nu > 0),
        1.0,
        equality=True,
    )
    if ns:
        program.AddRows("chain_stacking", _chain_matrix(problem, direct, stacked, n_vars), 0.0)
    p_xy, half, yaw = problem.PlacedFootprints(pruned.direct_rows)
    program.p_xy, program.half_extents, program.yaw = p_xy, half, yaw
    if nt:
        program.AddRows("one_per_location", _location_matrix(direct, n_vars), 1.0)
        parts = (direct.area_index, direct.object_index, p_xy, half, yaw)
        rows, cliques = _non_overlap_matrix(parts, options, n_vars)
        program.AddRows("non_overlap", rows, 1.0)
        if cliques.shape[0]:
            program.clique_membership = sp.csr_matrix(cliques.T)
    program.build_seconds = time.perf_counter() - start
    return program
