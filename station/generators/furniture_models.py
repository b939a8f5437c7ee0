"""Furniture that is part of a scene but not a placing area: the ground, a pedestal for a fixed arm.

`python -m station.generators.furniture_models` rewrites the files under
`station/models/furniture/`.
Lengths in m.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from station.generators import sdf

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"


def _static_link(name: str, geometries: list[tuple[str, np.ndarray, str, sdf.Rgba]]) -> str:
    """A link for a welded area: geometry only, a nominal inertia (it never moves)."""
    rigid = sdf.proximity_properties()
    body = "".join(
        sdf.visual_and_collision(n, X, g, c, proximity=rigid) for n, X, g, c in geometries
    )
    inertia = sdf.Inertia(10.0, np.zeros(3), np.eye(3))
    return sdf.link(name, None, inertia, body)


def pedestal_sdf(name: str, size: tuple[float, float, float]) -> str:
    """A pedestal a fixed arm stands on; its top (frame `top`) is `size[2]` above the floor."""
    parts = [("block", sdf.translation([0, 0, size[2] / 2]), sdf.box(size), (0.3, 0.3, 0.32, 1.0))]
    body = _static_link("base", parts)
    body += sdf.frame("top", "base", sdf.translation([0, 0, size[2]]))
    return sdf.model(name, body, f"Pedestal {size} m (furniture, not a placing area).")


def ground_sdf(name: str, size: float) -> str:
    """The room's ground: a large slab whose top is at z = 0 (furniture, not a placing area)."""
    parts = [
        ("slab", sdf.translation([0, 0, -0.05]), sdf.box((size, size, 0.1)), (0.7, 0.7, 0.68, 1.0))
    ]
    return sdf.model(name, _static_link("base", parts), f"Ground, {size} m square.")


def plate_stand_sdf(name: str, slots: int = 2, gap: float = 0.034, length: float = 0.16) -> str:
    """A counter-top plate stand: a base board with `slots` gaps `gap` wide between low ridges
    (8 mm thick, 40 mm tall) running along y; a plate stands in a gap on its edge, its faces
    towards +-x, leaning on a ridge (furniture, not a placing area). Frame `base` at the board's
    underside centre; the gaps are centred on x = (k - (slots - 1) / 2) * (gap + 0.008)."""
    board_t, ridge_t, ridge_h = 0.012, 0.008, 0.04
    pitch = gap + ridge_t
    width = slots * pitch + ridge_t
    colour = (0.55, 0.42, 0.3, 1.0)
    parts = [
        ("board", sdf.translation([0, 0, board_t / 2]), sdf.box((width, length, board_t)), colour)
    ]
    for k in range(slots + 1):
        x = (k - slots / 2) * pitch
        parts.append(
            (
                f"ridge{k}",
                sdf.translation([x, 0, board_t + ridge_h / 2]),
                sdf.box((ridge_t, length, ridge_h)),
                colour,
            )
        )
    body = _static_link("base", parts)
    body += sdf.frame("surface", "base", sdf.translation([0, 0, board_t]))
    return sdf.model(
        name, body, f"Plate stand, {slots} slots {gap} m wide (furniture, not a placing area)."
    )


def generated_models() -> dict[str, str]:
    """Returns {path relative to station/models: SDFormat text} of the furniture."""
    return {
        "furniture/pedestal.sdf": pedestal_sdf("pedestal", (0.35, 0.35, 0.75)),
        "furniture/ground.sdf": ground_sdf("ground", 12.0),
        "furniture/plate_stand.sdf": plate_stand_sdf("plate_stand", slots=3),
    }


def write_furniture_models(out_dir: Path = MODELS_DIR) -> list[Path]:
    written = []
    for relative, text in generated_models().items():
        path = out_dir / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        written.append(path)
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=MODELS_DIR)
    for path in write_furniture_models(parser.parse_args().out):
        print(path)


if __name__ == "__main__":
    main()
