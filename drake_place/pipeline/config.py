"""`PipelineConfig`: every setting of a run, one typed dataclass, loaded from YAML.

Like the station's `Scenario`, it is read with Drake's `yaml_load_typed`, so a file names only
what it changes, and unknown keys are errors:

    solver: exact
    top_k: 20
    seed: 3
    verification: {keep: 5, stability: false}
    motion: {grasp_offset_m: 0.005}
    scorer: {location_spacing_m: 0.05}

`drake-place run|demo|solve|experiment` take `--config FILE` and `--config-text '{...}'` (inline
YAML applied on top of the file); their own flags (`--seed`, `--solver`, ...) are applied last.
`BuildPipeline`, `RunScenario`, `PlanScenario` and the experiments take it whole.

The nested configs (ScorerConfig, VerificationConfig, MotionSettings) live in modules without
`from __future__ import annotations`: `yaml_load_typed` reads each field's type as it is, and a
string annotation is not a type.
"""

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from drake_place.errors import UserError
from drake_place.scoring.placement_scorer import ScorerConfig
from drake_place.scoring.placement_verification import VerificationConfig
from station.control.controller import MotionSettings


@dataclass
class PipelineConfig:
    """How the pipeline perceives, scores, plans and moves. Lengths in m, times in s."""

    # The placement program's solver: "lp" (LP relaxation + rounding, the paper's), "exact"
    # (HiGHS) or "bnb" (Drake's branch and bound).
    solver: str = "lp"
    # Candidates kept per (object, base) pair for the program; None: all.
    top_k: int | None = 10
    # Leave objects out of the plan when no base is left for them (else the program fails).
    allow_unplaced: bool = True
    # One seed for the sensor noise, the candidate sampling, the verifier and the motion.
    seed: int = 0
    # Sensor noise: None keeps the scenario's `sensor_noise.enabled`.
    noise: bool | None = None
    # The paper's known-model mode: objects registered (ICP) to their models, areas replaced by
    # theirs, hanging placements sampled.
    known_models: bool = False
    # Kinects around each object's start pose (the paper's robot scanned the objects).
    scan_views: int = 3
    # Next-best placements each pick-and-place task may fall back on.
    alternatives: int = 3
    # Voxel (m) object clouds are down-sampled to before scoring (the training clouds' 5 mm).
    object_voxel_m: float = 0.005
    # The scorer's sampling settings; None: the defaults, limited to a fixed-base arm's reach.
    scorer: ScorerConfig | None = None
    # The PlacementVerifier's settings; None: no verification (the scorer's candidates go to
    # the planner unchecked).
    verification: VerificationConfig | None = field(default_factory=VerificationConfig)
    # The pick-and-place controller's timings, speeds and margins.
    motion: MotionSettings = field(default_factory=MotionSettings)
    # Local processes scoring the objects (`solve`), or a dask scheduler (tcp://HOST:PORT).
    workers: int = 1
    scheduler: str | None = None
    # Running: the time the objects get to settle after the arm is done, and each task's limit.
    settle_s: float = 2.0
    max_time_per_task_s: float = 60.0

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise UserError(f"solver: {self.solver!r}: expected one of {', '.join(SOLVERS)}")
        if self.top_k is not None and self.top_k < 1:
            raise UserError(f"top_k: {self.top_k}: expected at least 1 (or null: all)")
        if self.workers < 1:
            raise UserError(f"workers: {self.workers}: expected at least 1")
        for name in ("scan_views", "alternatives"):
            if getattr(self, name) < 0:
                raise UserError(f"{name}: {getattr(self, name)}: expected 0 or more")
        for name in ("object_voxel_m", "settle_s", "max_time_per_task_s"):
            if not getattr(self, name) > 0:
                raise UserError(f"{name}: {getattr(self, name)}: expected a positive number")


SOLVERS = ("lp", "exact", "bnb")


def LoadPipelineConfig(
    filename: Path | None = None,
    config_text: str = "{}",
    defaults: PipelineConfig | None = None,
) -> PipelineConfig:
    """`defaults` (else PipelineConfig()), updated by the YAML file `filename` and then by the
    inline YAML `config_text`. Raises UserError naming the file or the text and what was
    wrong."""
    config = defaults or PipelineConfig()
    sources = []
    if filename is not None:
        path = Path(filename)
        if not path.is_file():
            raise UserError(f"--config {path}: no such file")
        sources.append((f"--config {path}", path.read_text()))
    if config_text and config_text.strip() not in ("", "{}"):
        sources.append(("--config-text", config_text))
    for where, text in sources:
        try:
            config = yaml_load_typed(schema=PipelineConfig, data=text, defaults=config)
        except UserError as e:
            raise UserError(f"{where}: {e}") from e
        except Exception as e:  # pydrake's yaml raises RuntimeError / ValueError / TypeError.
            message = " ".join(str(e).split())[:300]
            raise UserError(f"{where}: not a PipelineConfig: {message}") from e
        try:  # yaml_load_typed sets fields one by one: check them as the constructors do.
            config = _Checked(config)
        except (UserError, ValueError) as e:
            raise UserError(f"{where}: {e}") from e
    return config


def _Checked(config: PipelineConfig) -> PipelineConfig:
    """`config` constructed anew, so that every `__post_init__` check runs."""
    scorer = None if config.scorer is None else dataclasses.replace(config.scorer)
    return dataclasses.replace(config, scorer=scorer)


def DumpPipelineConfig(config: PipelineConfig) -> str:
    """`config` as YAML text (`LoadPipelineConfig` reads it back to an equal config)."""
    return yaml_dump_typed(config)


def ConfigWithFlags(config: PipelineConfig, **flags) -> PipelineConfig:
    """`config` with the command-line flags that were given (those not None) applied."""
    given = {k: v for k, v in flags.items() if v is not None}
    return dataclasses.replace(config, **given) if given else config
