"""The paper's two arms: DOF, forward kinematics against the published DH models, reach, limits."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from scipy.optimize import minimize

from station.arm_specs import ARMS, VIPER_S850, WAM7
from station.denavit_hartenberg import forward_kinematics
from station.generators.robot_models import MODELS_DIR, generated_models
from station.parsing import MakeParser


def _load_arm(name: str):
    plant, _ = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.0)
    (model,) = MakeParser(plant).AddModels(url=f"package://drake_place/models/{name}.sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", model))
    plant.Finalize()
    return plant, model, plant.CreateDefaultContext()


def _visp_viper_fMe(q: np.ndarray) -> np.ndarray:
    """ViSP's closed-form `vpViper::get_fMe` for the Viper 850 (a1, a2, a3, d1, d4, d6 from
    `vpViper850`), transcribed independently of our DH table."""
    a1, a2, a3, d1, d4, d6 = 0.075, 0.365, 0.090, 0.335, 0.405, 0.080
    q1, q2, q3, q4, q5, q6 = q
    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
    c4, s4, c5, s5 = np.cos(q4), np.sin(q4), np.cos(q5), np.sin(q5)
    c6, s6 = np.cos(q6), np.sin(q6)
    c23, s23 = np.cos(q2 + q3), np.sin(q2 + q3)
    M = np.eye(4)
    M[0, 0] = c1 * (c23 * (c4 * c5 * c6 - s4 * s6) - s23 * s5 * c6) - s1 * (s4 * c5 * c6 + c4 * s6)
    M[1, 0] = -s1 * (c23 * (-c4 * c5 * c6 + s4 * s6) + s23 * s5 * c6) + c1 * (
        s4 * c5 * c6 + c4 * s6
    )
    M[2, 0] = s23 * (s4 * s6 - c4 * c5 * c6) - c23 * s5 * c6
    M[0, 1] = -c1 * (c23 * (c4 * c5 * s6 + s4 * c6) - s23 * s5 * s6) + s1 * (s4 * c5 * s6 - c4 * c6)
    M[1, 1] = -s1 * (c23 * (c4 * c5 * s6 + s4 * c6) - s23 * s5 * s6) - c1 * (s4 * c5 * s6 - c4 * c6)
    M[2, 1] = s23 * (c4 * c5 * s6 + s4 * c6) + c23 * s5 * s6
    M[0, 2] = c1 * (c23 * c4 * s5 + s23 * c5) - s1 * s4 * s5
    M[1, 2] = s1 * (c23 * c4 * s5 + s23 * c5) + c1 * s4 * s5
    M[2, 2] = -s23 * c4 * s5 + c23 * c5
    r = c23 * (c4 * s5 * d6 - a3) + s23 * (c5 * d6 + d4) + a1 + a2 * c2
    M[0, 3] = c1 * r - s1 * s4 * s5 * d6
    M[1, 3] = s1 * r + c1 * s4 * s5 * d6
    M[2, 3] = s23 * (a3 - c4 * s5 * d6) + c23 * (c5 * d6 + d4) - a2 * s2 + d1
    return M


def _known_configurations(spec, count=6, seed=0):
    rng = np.random.default_rng(seed)
    q = [np.zeros(spec.num_joints), np.asarray(spec.home_rad)]
    q += list(rng.uniform(spec.lower_rad, spec.upper_rad, size=(count, spec.num_joints)))
    return q


@pytest.mark.parametrize("name, dof", [("viper_s850", 6), ("wam7", 7)])
def test_arm_has_published_dof_and_actuators(name, dof):
    plant, model, _ = _load_arm(name)
    assert plant.num_positions(model) == dof
    assert plant.num_actuated_dofs(model) == dof


@pytest.mark.parametrize("name", ["viper_s850", "wam7"])
def test_drake_fk_matches_dh_model_within_1mm(name):
    spec = ARMS[name]
    plant, model, context = _load_arm(name)
    flange = plant.GetFrameByName("flange", model)
    for q in _known_configurations(spec):
        plant.SetPositions(context, model, q)
        X_drake = flange.CalcPoseInWorld(context).GetAsMatrix4()
        X_dh = np.eye(4)
        X_dh[2, 3] = spec.base_height_m
        X_dh = X_dh @ forward_kinematics(list(spec.dh), q)[-1]
        assert np.linalg.norm(X_drake[:3, 3] - X_dh[:3, 3]) < 1e-3
        assert np.abs(X_drake[:3, :3] - X_dh[:3, :3]).max() < 1e-6


def test_viper_dh_table_reproduces_visp_closed_form():
    for q in _known_configurations(VIPER_S850, count=20, seed=3):
        X_dh = forward_kinematics(list(VIPER_S850.dh), q)[-1]
        np.testing.assert_allclose(X_dh, _visp_viper_fMe(q), atol=1e-9)


def test_wam_zero_configuration_points_straight_up():
    # Barrett's manual: in the zero position the 7-DOF WAM stands upright, the tool flange
    # 0.55 + 0.30 + 0.06 m above the shoulder (the elbow offsets cancel).
    X = forward_kinematics(list(WAM7.dh), np.zeros(7))[-1]
    np.testing.assert_allclose(X[:3, 3], [0.0, 0.0, 0.91], atol=1e-9)


def _max_reach(spec, seed=0) -> float:
    """Largest distance (m) over the joint limits from the reach reference point to the measured
    frame, sampled then refined by local optimisation, using Drake's model."""
    plant, model, context = _load_arm(spec.name)
    target = plant.GetFrameByName(f"link{spec.reach_reference_joint}", model)
    shoulder = plant.GetFrameByName("dh0", model)
    planar = spec.name == "viper_s850"  # Adept quotes the horizontal radius from the J1 axis.

    def reach(q):
        plant.SetPositions(context, model, np.clip(q, spec.lower_rad, spec.upper_rad))
        p = target.CalcPose(context, shoulder).translation()
        return float(np.hypot(p[0], p[1]) if planar else np.linalg.norm(p))

    rng = np.random.default_rng(seed)
    samples = rng.uniform(spec.lower_rad, spec.upper_rad, size=(3000, spec.num_joints))
    best = max(samples, key=reach)
    result = minimize(lambda q: -reach(q), best, method="Nelder-Mead", options={"maxiter": 4000})
    return max(reach(best), -result.fun)


@pytest.mark.parametrize("name", ["viper_s850", "wam7"])
def test_reach_is_within_5_percent_of_published(name):
    spec = ARMS[name]
    reach = _max_reach(spec)
    assert abs(reach - spec.published_reach_m) / spec.published_reach_m < 0.05, reach


@pytest.mark.parametrize("name", ["viper_s850", "wam7"])
def test_joint_limits_and_inertias_are_the_published_ones(name):
    spec = ARMS[name]
    plant, model, _ = _load_arm(name)
    np.testing.assert_allclose(plant.GetPositionLowerLimits(), spec.lower_rad, atol=1e-8)
    np.testing.assert_allclose(plant.GetPositionUpperLimits(), spec.upper_rad, atol=1e-8)
    np.testing.assert_allclose(plant.GetVelocityUpperLimits(), spec.velocity_rad_per_s, atol=1e-8)
    np.testing.assert_allclose(plant.GetEffortUpperLimits(), spec.effort_Nm, atol=1e-8)
    context = plant.CreateDefaultContext()
    masses = [
        plant.GetBodyByName(f"link{i + 1}", model).get_mass(context) for i in range(len(spec.dh))
    ]
    np.testing.assert_allclose(masses, spec.link_mass_kg)
    for i in range(len(spec.dh)):
        body = plant.GetBodyByName(f"link{i + 1}", model)
        M = body.CalcSpatialInertiaInBodyFrame(context)
        assert M.IsPhysicallyValid()
        assert plant.GetCollisionGeometriesForBody(body), f"link{i + 1} has no collision"
        assert plant.GetVisualGeometriesForBody(body), f"link{i + 1} has no visual"
        assert np.all(np.linalg.eigvalsh(M.CalcRotationalInertia().CopyToFullMatrix3()) > 0)


@pytest.mark.parametrize(
    "file, positions, actuators",
    [("parallel_gripper.sdf", 2, 2), ("barrett_hand.sdf", 6, 6), ("omni_base.sdf", 3, 3)],
)
def test_hands_and_base_have_their_joints(file, positions, actuators):
    plant = MultibodyPlant(0.0)
    (model,) = MakeParser(plant).AddModels(url=f"package://drake_place/models/{file}")
    root = "odom" if file == "omni_base.sdf" else "palm"
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(root, model))
    plant.Finalize()
    assert plant.num_positions(model) == positions
    assert plant.num_actuated_dofs(model) == actuators


def test_parallel_gripper_opens_at_least_10_cm():
    plant = MultibodyPlant(0.0)
    (model,) = MakeParser(plant).AddModels(url="package://drake_place/models/parallel_gripper.sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("palm", model))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, plant.GetPositionUpperLimits())
    left = plant.GetBodyByName("left_finger", model).EvalPoseInWorld(context).translation()
    right = plant.GetBodyByName("right_finger", model).EvalPoseInWorld(context).translation()
    assert left[1] - right[1] >= 0.10


def test_committed_models_match_their_generators():
    from station.generators.furniture_models import generated_models as furniture_models

    for relative, text in {**generated_models(), **furniture_models()}.items():
        committed = (MODELS_DIR / relative).read_text()
        assert committed == text, (
            f"{relative} is stale: run python -m station.generators.robot_models"
        )
