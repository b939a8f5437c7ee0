"""The paper's figures, transcribed from its tables (Jiang, Lim, Zheng & Saxena, IJRR 2012), so
that every row we print stands beside the number it reproduces.

The source is an OCR copy (`shared/paper/learning-to-place-new-objects-in-a-scene.txt`); its
Tables I and V are clean, Tables II and VI are partly garbled:
- Table II (area-wise listing) is complete but for four R0 values, which we *derive* from the
  `Average` column: the average is over the 27 (object, area) tasks (4 per rack, 8 on flat,
  4 in the pen holder, 2 on the hook, 1 in the stemware holder; e.g. chance: 4 (3.8 + 5.0 + 4.8)
  + 8 (6.6) + 4 (128.0) + 2 (78.0) + 18.0 = 27 (29.4)), so a missing value is what makes that sum
  match; derived values are listed in `DERIVED`. The racks' columns appear in the order rack1,
  rack2, rack3. Every row's R0 and P@5, and the AUC of chance, SESO and NENO, check against
  their averages this way; the AUCs of flat-up and lowest do not (their task-weighted means are
  0.65 and 0.82 against the printed 0.63 and 0.80), a discrepancy in the paper or its OCR.
  Of the object-wise listing, only the averages and the chance, flat-up and lowest rows of
  candy cane, disc, spoon and tuning fork are legible (their column assignment checks by the
  same sum against the area-wise listing); every other object-wise cell is None.
- Table VI's 16 category headers are unreadable; the rows (16 values and an average) are clean.
  The text says the 'table' heuristic "performs well on clothes", which makes column 4 (table
  .90) clothes. We compare our averages with the paper's `Average` and keep the columns, by
  index, in `TABLE6_COLUMNS`.

Metric keys are the JSON's: "R0", "P@5", "AUC"; None where the paper has no (legible) figure.
"""

from __future__ import annotations

Figure = dict[str, float | None]


def _f(r0: float | None, p5: float | None, auc: float | None) -> Figure:
    return {"R0": r0, "P@5": p5, "AUC": auc}


NONE: Figure = _f(None, None, None)

# Table I (Sec. VI-E): "Average performance of our algorithm using different features on the
# SESO scenario." Columns chance, contact, caging, histogram, all; rows R0, P@5, AUC.
TABLE1: dict[str, Figure] = {
    "chance": _f(29.4, 0.10, 0.54),
    "contact": _f(1.4, 0.87, 0.89),
    "caging": _f(1.9, 0.77, 0.83),
    "histogram": _f(1.3, 0.86, 0.86),
    "all": _f(1.0, 0.95, 0.95),
}

# Table II, bottom: "Listed placing area-wise, averaged over the objects." Row keys are
# (scenario, method) with the paper's rows chance, flat-up, lowest (baselines), SESO, and NENO
# joint, indep., shared.
TABLE2_AREA_COLUMNS = ("rack1", "rack2", "rack3", "flat", "pen holder", "hook", "stemware holder")
TABLE2_AREA: dict[tuple[str, str], dict[str, Figure]] = {
    ("baseline", "chance"): {
        "rack1": _f(3.8, 0.15, 0.53),
        "rack2": _f(5.0, 0.25, 0.49),
        "rack3": _f(4.8, 0.15, 0.48),
        "flat": _f(6.6, 0.08, 0.48),
        "pen holder": _f(128.0, 0.00, 0.50),
        "hook": _f(78.0, 0.00, 0.46),
        "stemware holder": _f(18.0, 0.00, 0.42),
        "average": _f(29.4, 0.10, 0.49),
    },
    ("baseline", "flat-up"): {
        "rack1": _f(1.9, 0.50, 0.67),  # R0 derived.
        "rack2": _f(18.3, 0.05, 0.47),
        "rack3": _f(4.8, 0.20, 0.60),
        "flat": _f(1.0, 0.98, 0.91),
        "pen holder": _f(61.3, 0.05, 0.45),
        "hook": _f(42.0, 0.00, 0.45),
        "stemware holder": _f(65.0, 0.00, 0.58),
        "average": _f(18.6, 0.41, 0.63),
    },
    ("baseline", "lowest"): {
        "rack1": _f(1.0, 0.75, 0.87),  # R0 derived.
        "rack2": _f(22.0, 0.10, 0.70),
        "rack3": _f(22.0, 0.15, 0.80),
        "flat": _f(4.3, 0.23, 0.90),
        "pen holder": _f(60.3, 0.60, 0.85),
        "hook": _f(136.5, 0.00, 0.71),
        "stemware holder": _f(157.0, 0.00, 0.56),
        "average": _f(32.8, 0.30, 0.80),
    },
    ("SESO", "svm"): {
        "rack1": _f(1.0, 1.00, 0.91),  # R0 illegible; P@5 = 1.00 implies R0 = 1.0.
        "rack2": _f(1.3, 0.75, 0.83),
        "rack3": _f(1.0, 1.00, 0.93),
        "flat": _f(1.0, 0.95, 1.00),
        "pen holder": _f(1.0, 1.00, 0.98),
        "hook": _f(1.0, 1.00, 1.00),
        "stemware holder": _f(1.0, 1.00, 1.00),
        "average": _f(1.0, 0.95, 0.95),
    },
    ("NENO", "joint"): {
        "rack1": _f(1.7, 0.60, 0.92),  # R0 derived.
        "rack2": _f(2.5, 0.70, 0.84),
        "rack3": _f(8.8, 0.35, 0.70),
        "flat": _f(2.4, 0.63, 0.86),
        "pen holder": _f(20.5, 0.25, 0.76),
        "hook": _f(34.5, 0.00, 0.69),
        "stemware holder": _f(18.0, 0.00, 0.75),
        "average": _f(8.9, 0.47, 0.81),
    },
    ("NENO", "independent"): {
        "rack1": _f(1.1, 0.70, 0.85),  # R0 derived.
        "rack2": _f(2.0, 0.55, 0.88),
        "rack3": _f(2.5, 0.70, 0.86),
        "flat": _f(1.9, 0.75, 0.89),
        "pen holder": _f(12.3, 0.60, 0.79),
        "hook": _f(29.0, 0.00, 0.79),
        "stemware holder": _f(1.0, 1.00, 0.94),
        "average": _f(5.4, 0.64, 0.86),
    },
    ("NENO", "shared"): {
        "rack1": _f(1.3, 0.75, 0.88),  # R0 derived.
        "rack2": _f(2.0, 0.70, 0.86),
        "rack3": _f(2.3, 0.70, 0.84),
        "flat": _f(1.3, 0.75, 0.92),
        "pen holder": _f(4.0, 0.60, 0.88),
        "hook": _f(3.5, 0.40, 0.92),
        "stemware holder": _f(1.0, 0.80, 0.95),
        "average": _f(2.1, 0.69, 0.89),
    },
}

# Derived (not read) cells: (scenario, method, column, metric).
DERIVED = (
    ("baseline", "flat-up", "rack1", "R0"),
    ("baseline", "lowest", "rack1", "R0"),
    ("NENO", "joint", "rack1", "R0"),
    ("NENO", "independent", "rack1", "R0"),
    ("NENO", "shared", "rack1", "R0"),
)

# Table II, top: "Listed object-wise, averaged over the placing areas." Only the legible cells.
TABLE2_OBJECT_COLUMNS = (
    "plate",
    "mug",
    "martini",
    "bowl",
    "candy cane",
    "disc",
    "spoon",
    "tuning fork",
)
TABLE2_OBJECT: dict[tuple[str, str], dict[str, Figure]] = {
    ("baseline", "chance"): {
        "candy cane": _f(102.7, 0.00, 0.46),
        "disc": _f(32.7, 0.00, 0.46),
        "spoon": _f(101.0, 0.20, 0.52),
        "tuning fork": _f(44.0, 0.00, 0.53),
        "average": _f(29.4, 0.10, 0.49),
    },
    ("baseline", "flat-up"): {
        "candy cane": _f(44.0, 0.33, 0.51),
        "disc": _f(20.0, 0.40, 0.81),
        "spoon": _f(35.0, 0.50, 0.30),
        "tuning fork": _f(None, 0.40, 0.66),
        "average": _f(18.6, 0.41, 0.63),
    },
    ("baseline", "lowest"): {
        "candy cane": _f(51.7, 0.33, 0.83),
        "disc": _f(122.7, 0.00, 0.86),
        "spoon": _f(None, 0.50, 0.83),
        "tuning fork": _f(None, 0.50, 0.76),
        "average": _f(32.8, 0.30, 0.80),
    },
    ("SESO", "svm"): {"average": _f(1.0, 0.95, 0.95)},
    ("NENO", "joint"): {"average": _f(8.9, 0.47, 0.81)},
    ("NENO", "independent"): {"average": _f(5.4, 0.64, 0.86)},
    ("NENO", "shared"): {"average": _f(2.1, 0.69, 0.89)},
}

# Our library's names for the paper's columns.
OBJECT_CATEGORY_TO_PAPER = {
    "plate": "plate",
    "mug": "mug",
    "martini_glass": "martini",
    "bowl": "bowl",
    "candy_cane": "candy cane",
    "disc": "disc",
    "spoon": "spoon",
    "tuning_fork": "tuning fork",
}
# By (area kind, design); the racks' order is our choice (the paper does not describe them).
AREA_TO_PAPER = {
    ("dish_rack", "spikes"): "rack1",
    ("dish_rack", "slots"): "rack2",
    ("dish_rack", "wire"): "rack3",
    ("flat_surface", None): "flat",
    ("pen_holder", None): "pen holder",
    ("hook", None): "hook",
    ("stemware_holder", None): "stemware holder",
}


def PaperAreaColumn(kind: str, design: str) -> str | None:
    """The Table II column of one of our areas (None if the paper has none)."""
    return AREA_TO_PAPER.get((kind, design), AREA_TO_PAPER.get((kind, None)))


# Table V (Sec. VIII-B): "Stability results for three baselines and our algorithm using
# different features (contact, caging, histograms and all combined) with two different kernels
# (linear and quadratic polynomial)." Columns: the four scenes and their average.
TABLE5_COLUMNS = ("dish-racks", "stemware-holder", "closet", "pen-holder")
SCENE_OF_AREA_KIND = {
    "dish_rack": "dish-racks",
    "stemware_holder": "stemware-holder",
    "hanging_rod": "closet",
    "pen_holder": "pen-holder",
}


def _row5(*values: float) -> dict[str, Figure]:
    columns = (*TABLE5_COLUMNS, "average")
    return {c: _f(*values[3 * i : 3 * i + 3]) for i, c in enumerate(columns)}


TABLE5: dict[str, dict[str, Figure]] = {
    # fmt: off
    "chance": _row5(
        1.5, 0.70, 0.50, 2.0, 0.48, 0.50, 2.0, 0.47, 0.50, 2.1, 0.44, 0.50, 1.9, 0.52, 0.50
    ),
    "vertical": _row5(
        1.3, 0.79, 0.74, 2.0, 0.70, 0.77, 2.5, 0.63, 0.71, 1.0, 1.00, 1.00, 1.7, 0.78, 0.80
    ),
    "horizontal": _row5(
        2.1, 0.22, 0.48, 4.3, 0.35, 0.54, 6.0, 0.03, 0.36, 7.2, 0.00, 0.38, 4.9, 0.15, 0.44
    ),
    "lin-contact": _row5(
        1.9, 0.81, 0.80, 2.0, 0.60, 0.71, 1.8, 0.70, 0.79, 1.0, 0.81, 0.91, 1.7, 0.73, 0.80
    ),
    "lin-caging": _row5(
        3.5, 0.60, 0.74, 1.3, 0.94, 0.95, 1.2, 0.93, 0.77, 2.5, 0.70, 0.85, 2.1, 0.79, 0.83
    ),
    "lin-histogram": _row5(
        1.4, 0.93, 0.93, 2.3, 0.70, 0.85, 1.0, 1.00, 0.99, 1.0, 1.00, 1.00, 1.4, 0.91, 0.94
    ),
    "lin-all": _row5(
        1.2, 0.91, 0.91, 2.0, 0.80, 0.86, 1.0, 1.00, 1.00, 1.0, 1.00, 1.00, 1.3, 0.93, 0.94
    ),
    "poly-contact": _row5(
        1.2, 0.95, 0.88, 1.0, 0.80, 0.85, 1.2, 0.93, 0.93, 1.2, 0.91, 0.88, 1.1, 0.90, 0.89
    ),
    "poly-caging": _row5(
        2.1, 0.81, 0.87, 2.0, 0.60, 0.79, 1.0, 0.97, 0.94, 2.2, 0.70, 0.88, 1.8, 0.77, 0.87
    ),
    "poly-histogram": _row5(
        1.2, 0.94, 0.91, 3.0, 0.30, 0.67, 1.0, 1.00, 1.00, 1.0, 1.00, 1.00, 1.6, 0.81, 0.90
    ),
    "poly-all": _row5(
        1.1, 0.95, 0.94, 1.8, 0.60, 0.92, 1.0, 1.00, 1.00, 1.0, 1.00, 1.00, 1.2, 0.89, 0.96
    ),
    # fmt: on
}

# Table VI (Sec. VIII-C): "Semantic results for three baselines and our algorithm using
# different features (BOW, color, curvature, Eigenvalues, Zernike and all combined) with two
# different kernels (linear and quadratic polynomial) on AUC metric." 16 category columns
# (headers illegible; column 4 is clothes) and the average over them.
TABLE6_COLUMNS = tuple(f"category {i}" for i in range(1, 17))
_TABLE6_ROWS = {
    # fmt: off
    "chance": [0.50] * 16 + [0.50],
    "table": [
        0.70,
        0.61,
        0.59,
        0.90,
        0.69,
        0.78,
        0.61,
        1.0,
        0.65,
        0.32,
        0.45,
        0.60,
        0.64,
        0.57,
        0.66,
        0.50,
        0.66,
    ],
    "size": [
        0.68,
        0.67,
        0.67,
        0.80,
        0.81,
        0.80,
        0.66,
        1.0,
        0.83,
        0.46,
        0.52,
        0.90,
        0.70,
        0.60,
        0.82,
        0.51,
        0.72,
    ],
    "lin-bow": [
        0.90,
        1.0,
        0.98,
        0.08,
        0.93,
        0.96,
        0.86,
        1.0,
        0.91,
        0.68,
        0.89,
        0.70,
        0.96,
        0.86,
        0.94,
        0.79,
        0.85,
    ],
    "lin-colour": [
        0.75,
        1.0,
        1.0,
        0.15,
        0.96,
        0.93,
        0.59,
        1.0,
        0.80,
        0.64,
        0.72,
        0.45,
        0.98,
        0.95,
        0.86,
        0.61,
        0.79,
    ],
    "lin-curvature": [
        0.85,
        0.90,
        0.89,
        0.78,
        0.92,
        0.85,
        0.62,
        1.0,
        0.74,
        0.61,
        0.67,
        0.60,
        0.86,
        0.82,
        0.83,
        0.48,
        0.79,
    ],
    "lin-shape": [
        0.67,
        0.93,
        0.93,
        0.40,
        0.93,
        0.95,
        0.53,
        1.0,
        0.87,
        0.43,
        0.47,
        0.90,
        0.89,
        0.89,
        0.96,
        0.53,
        0.79,
    ],
    "lin-zernike": [
        0.86,
        1.0,
        0.91,
        0.20,
        0.86,
        0.89,
        0.73,
        0.80,
        0.83,
        0.79,
        0.74,
        0.65,
        0.80,
        0.82,
        0.84,
        0.59,
        0.77,
    ],
    "lin-all": [
        0.93,
        1.0,
        1.0,
        0.60,
        0.93,
        0.96,
        0.84,
        1.0,
        0.88,
        0.71,
        0.87,
        0.50,
        0.99,
        0.89,
        0.89,
        0.82,
        0.85,
    ],
    "poly-bow": [
        0.86,
        1.0,
        0.89,
        0.47,
        0.90,
        0.97,
        0.90,
        1.0,
        0.89,
        0.82,
        0.87,
        0.75,
        0.96,
        0.85,
        0.87,
        0.82,
        0.87,
    ],
    "poly-all": [
        0.91,
        1.0,
        1.0,
        0.62,
        0.90,
        0.99,
        0.93,
        1.0,
        0.89,
        0.86,
        0.89,
        0.75,
        1.0,
        0.89,
        0.88,
        0.84,
        0.90,
    ],
    # fmt: on
}
# "Eigen" is our `shape` group (the covariance eigenvalues and their ratios); "color", `colour`.
TABLE6: dict[str, dict[str, Figure]] = {
    method: {
        column: _f(None, None, value)
        for column, value in zip((*TABLE6_COLUMNS, "average"), values, strict=True)
    }
    for method, values in _TABLE6_ROWS.items()
}


def Lookup(table: dict, row, column: str) -> Figure:
    """The paper's figure of (row, column), or all-None."""
    return dict(table.get(row, {}).get(column, NONE))


# Table III (Sec. VI-F): "Robotic experiments ... 10 trials each are performed for each
# object-placing area pair." Columns: plate (rack1, rack3, flat), martini (rack1, rack3, flat,
# stemware holder), bowl (rack1, rack3, flat), Average. Only the "with object models" half of
# the OCR is legible; of the "without object models" half, the caption gives the NENO average:
# "a success-rate of 82% (72% when also considering semantically correct orientations) when the
# object has not been seen by the robot before in any form". Keys: our cell names
# ("plate@rack1") and "average"; metrics R0, stable (P_stability, %), preferred (P_pref, %).
TABLE3_CELLS = (
    "plate@rack1",
    "plate@rack3",
    "plate@flat",
    "martini@rack1",
    "martini@rack3",
    "martini@flat",
    "martini@stemware",
    "bowl@rack1",
    "bowl@rack3",
    "bowl@flat",
    "average",
)


def _t3(r0, stable, preferred) -> dict[str, dict]:
    return {
        cell: {"R0": a, "stable": b, "preferred": c}
        for cell, a, b, c in zip(TABLE3_CELLS, r0, stable, preferred, strict=True)
    }


_NO_R0 = [None] * 11
TABLE3: dict[tuple[str, str], dict[str, dict]] = {
    # fmt: off
    ("SESO", "known"): _t3(
        [1.0] * 11,
        [100, 100, 100, 100, 100, 100, 80, 100, 100, 100, 98],
        [100, 100, 100, 100, 100, 100, 80, 100, 100, 100, 98],
    ),
    ("NENO", "known"): _t3(
        [1.8, 2.2, 1.0, 2.4, 1.4, 1.0, 1.2, 3.4, 3.0, 1.8, 1.9],
        [100, 100, 100, 80, 100, 80, 100, 100, 100, 100, 96],
        [100, 100, 100, 60, 100, 80, 100, 80, 100, 100, 92],
    ),
    ("NENO", "raw"): _t3(_NO_R0, [None] * 10 + [82], [None] * 10 + [72]),
    # fmt: on
}


def Table3Figure(model: str, mode: str, cell: str) -> dict:
    """The paper's {R0, stable, preferred} of a Table III cell (all None where illegible)."""
    return dict(
        TABLE3.get((model, mode), {}).get(cell, {"R0": None, "stable": None, "preferred": None})
    )


# Table VII (Sec. VIII-E): "End-to-end test results ... St: % of stable placements, Co: % of
# semantically correct placements, Sc: average score (0 to 5) over areas", by two human raters.
# Scenes office-1 (7 areas, 29 objects), office-2 (4, 29), office-3 (5, 29), apt-1 (13, 51),
# apt-2 (8, 50), then Average. The OCR drops the decimal points of the scores ("24" is 2.4);
# the vertical baseline's apt-2 score reads "3" and is left out (None) as illegible.
TABLE7_SCENES = ("office_1", "office_2", "office_3", "apt_1", "apt_2", "average")
_TABLE7_ROWS = {
    # fmt: off
    "vertical": [36, 60, 2.4, 33, 52, 2.4, 52, 39, 2.8, 38, 41, 1.9, 46, 39, None, 39, 39, 2.4],
    "horizontal": [50, 62, 2.9, 57, 52, 2.7, 69, 60, 3.4, 54, 50, 2.5, 60, 53, 2.7, 57, 58, 2.7],
    "prior": [45, 52, 2.4, 64, 59, 2.8, 69, 60, 3.5, 44, 43, 2.3, 61, 55, 2.7, 55, 53, 2.7],
    "ours": [78, 79, 4.4, 83, 88, 4.9, 90, 81, 4.5, 81, 80, 3.8, 80, 71, 4.2, 83, 82, 4.4],
    # fmt: on
}
TABLE7: dict[str, dict[str, dict]] = {
    method: {
        scene: {"stable": v[3 * i], "correct": v[3 * i + 1], "score": v[3 * i + 2]}
        for i, scene in enumerate(TABLE7_SCENES)
    }
    for method, v in _TABLE7_ROWS.items()
}


def Table7Figure(method: str, scene: str) -> dict:
    """The paper's {stable, correct, score} of a Table VII scene (all None if it has none)."""
    return dict(TABLE7.get(method, {}).get(scene, {"stable": None, "correct": None, "score": None}))
