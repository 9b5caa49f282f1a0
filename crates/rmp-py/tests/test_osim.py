"""rmp.Model.from_osim against OpenSim's own outputs (tests/data/opensim/).

OpenSim's forward simulation of gait2392 walking (subject01, opensim-models'
Pipelines/Gait2392_Simbody) wrote its coordinates (`Kinematics_q.mot`) and the
BodyKinematics analysis of the same states (`BodyKinematics_pos.sto`: every
body's mass center and the whole-body `center_of_mass`, ground frame). rmp
loads the model, applies every row's coordinates, and must find the same
points: the knees' spline-coupled translations, the offset frames and the
joint axes all enter them.
"""

import math
import os
import pickle
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import rmp

DATA = os.path.join(os.path.dirname(__file__), "data", "opensim")
MODEL = os.path.join(DATA, "subject01_simbody_adjusted.osim")
MOTION = os.path.join(DATA, "subject01_walk1_Kinematics_q.mot")
BODY_KINEMATICS = os.path.join(DATA, "subject01_walk1_BodyKinematics_pos.sto")
TOL = 1e-6  # m; OpenSim printed the positions to 1e-8 m


def read_table(path):
    """An OpenSim .mot/.sto table: header lines up to `endheader`, then the
    column names and rows of numbers (tab or space separated). Returns
    (header lines, column names, rows as an array)."""
    with open(path) as f:
        lines = f.read().splitlines()
    end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    names = lines[end + 1].split()
    rows = np.array([[float(x) for x in line.split()] for line in lines[end + 2 :] if line.strip()])
    assert rows.shape[1] == len(names)
    return lines[:end], names, rows


def osim_facts(path):
    """From the .osim XML itself: each body's mass center and mass, and the
    coordinates that are lengths (the others are angles)."""
    root = ET.parse(path).getroot()
    bodies = {}
    for b in root.iter("Body"):
        bodies[b.get("name")] = (
            float(b.find("mass").text),
            np.array([float(x) for x in b.find("mass_center").text.split()]),
        )
    # OpenSim's motion type: a coordinate of a rotation axis is an angle (the
    # knee angle also drives the knee's translations, through splines).
    on_axes = {"rotation": set(), "translation": set()}
    for axis in root.iter("TransformAxis"):
        kind = "rotation" if axis.get("name").startswith("rotation") else "translation"
        on_axes[kind].update((axis.find("coordinates").text or "").split())
    return bodies, on_axes["translation"] - on_axes["rotation"]


@pytest.fixture(scope="module")
def trial():
    model = rmp.Model.from_osim(MODEL)
    bodies, translational = osim_facts(MODEL)
    header, q_names, q_rows = read_table(MOTION)
    # A SIMM motion file (no inDegrees line): angles in degrees.
    assert not any(line.lower().startswith("indegrees=yes") or line.lower().startswith("indegrees=no") for line in header)
    _, k_names, k_rows = read_table(BODY_KINEMATICS)
    assert len(q_rows) == len(k_rows) == 175
    assert np.allclose(q_rows[:, 0], k_rows[:, 0], atol=1e-12)
    qs = np.empty((len(q_rows), model.nq))
    for j, name in enumerate(model.joint_names):
        column = q_rows[:, q_names.index(name)]
        qs[:, j] = column if name in translational else np.radians(column)
    kin = {name: k_rows[:, i] for i, name in enumerate(k_names)}
    return model, bodies, qs, kin


def test_the_model_has_the_files_coordinates_bodies_and_mass(trial):
    model, bodies, qs, _ = trial
    _, q_names, _ = read_table(MOTION)
    # OpenSim's coordinate order (the transform order: pelvis_tilt first);
    # this older file lists the pelvis translations first.
    assert model.joint_names[:7] == ["pelvis_tilt", "pelvis_list", "pelvis_rotation", "pelvis_tx", "pelvis_ty", "pelvis_tz", "hip_flexion_r"]
    assert sorted(model.joint_names) == sorted(q_names[1:])
    assert not model.floating_base
    assert math.isclose(model.total_mass, sum(m for m, _ in bodies.values()), rel_tol=1e-12)
    assert np.allclose(model.gravity, [0.0, -9.80665, 0.0], atol=1e-12)
    for name in bodies:
        assert name in model.frame_names


def body_point(model, name, point, q):
    pose = model.frame_pose(name, q, np.eye(4))
    return pose[:3, :3] @ point + pose[:3, 3]


def opensim_point(kin, name):
    return np.stack([kin[f"{name}_X"], kin[f"{name}_Y"], kin[f"{name}_Z"]], axis=1)


def test_every_body_mass_center_matches_opensim_at_every_row(trial):
    model, bodies, qs, kin = trial
    worst = 0.0
    for name, (_, mass_center) in bodies.items():
        if name == "torso":
            continue  # see the next test
        got = np.stack([body_point(model, name, mass_center, q) for q in qs])
        err = np.abs(got - opensim_point(kin, name)).max()
        worst = max(worst, err)
        assert err < TOL, f"{name}: {err}"
    print(f"\n{len(bodies) - 1} bodies' mass centers vs OpenSim, {len(qs)} rows: max |error| = {worst:.2e} m")


def simulated_torso_mass_center(model, qs, kin):
    """OpenSim's torso point of the first row, in rmp's torso frame."""
    pose = model.frame_pose("torso", qs[0], np.eye(4))
    return pose[:3, :3].T @ (opensim_point(kin, "torso")[0] - pose[:3, 3])


def test_the_torso_frame_matches_opensim_whose_simulation_had_another_torso_mass_center(trial):
    """The forward simulation ran with the torso mass center of an earlier RRA
    adjustment, (0.00652, 0.34551, 0.03314) m, not the committed model's
    (0.00528, 0.34551, 0.03313): OpenSim's torso point is that one fixed point
    of rmp's torso frame at every row."""
    model, bodies, qs, kin = trial
    c = simulated_torso_mass_center(model, qs, kin)
    assert np.allclose(c, [0.0065205, 0.3455104, 0.0331414], atol=1e-7)
    assert np.abs(c - bodies["torso"][1]).max() > 1e-3
    got = np.stack([body_point(model, "torso", c, q) for q in qs])
    err = np.abs(got - opensim_point(kin, "torso")).max()
    print(f"\ntorso point vs OpenSim, {len(qs)} rows: max |error| = {err:.2e} m")
    assert err < TOL


def test_whole_body_com_matches_opensim_at_every_row(trial):
    model, bodies, qs, kin = trial
    want = opensim_point(kin, "center_of_mass")
    # OpenSim's CoM is its bodies' mass centers weighted by the file's masses ...
    mass = sum(m for m, _ in bodies.values())
    weighted = sum(m * opensim_point(kin, name) for name, (m, _) in bodies.items()) / mass
    assert np.abs(weighted - want).max() < TOL
    # ... so with the simulated torso mass center, rmp's CoM is OpenSim's at every row.
    c = simulated_torso_mass_center(model, qs, kin)
    with open(MODEL) as f:
        text = f.read()
    start = text.index("<mass_center>", text.index('<Body name="torso"'))
    end = text.index("</mass_center>", start)
    simulated = rmp.Model.from_osim_string(text[:start] + "<mass_center>%.10f %.10f %.10f" % tuple(c) + text[end:])
    got = np.stack([simulated.com(q, np.eye(4)) for q in qs])
    err = np.abs(got - want).max()
    # With the committed model the CoM moves by the torso's shift, m_torso / M R_torso (c_file - c).
    m_torso, c_file = bodies["torso"]
    shift = np.stack([model.frame_pose("torso", q, np.eye(4))[:3, :3] @ (c_file - c) * m_torso / mass for q in qs])
    committed = np.stack([model.com(q, np.eye(4)) for q in qs])
    err_committed = np.abs(committed - want - shift).max()
    print(
        f"\nwhole-body CoM vs OpenSim BodyKinematics, {len(qs)} rows: max |error| = {err:.2e} m "
        f"(committed torso: CoM off by {np.abs(committed - want).max():.2e} m, all of it the torso's shift to {err_committed:.2e} m)"
    )
    assert err < TOL
    assert err_committed < TOL


def test_a_string_and_a_pickle_give_the_same_model(trial):
    model, _, qs, _ = trial
    with open(MODEL) as f:
        again = rmp.Model.from_osim_string(f.read())
    copy = pickle.loads(pickle.dumps(model))
    for other in (again, copy):
        assert other.joint_names == model.joint_names
        assert np.array_equal(other.com(qs[7], np.eye(4)), model.com(qs[7], np.eye(4)))


def test_bad_files_raise_errors_that_name_the_problem(tmp_path):
    with pytest.raises(FileNotFoundError):
        rmp.Model.from_osim(tmp_path / "missing.osim")
    with open(MODEL) as f:
        text = f.read()
    cases = [
        (text.replace('Version="40000"', 'Version="30000"'), "OpenSim 3.x document"),
        (text.replace("<SimmSpline>", "<StepFunction>", 1).replace("</SimmSpline>", "</StepFunction>", 1), "StepFunction"),
        (re.sub(r"<mass>[^<]*", "<mass>nan", text, count=1), "not a finite number"),
        (text.replace("<CustomJoint name=\"back\"", "<EllipsoidJoint name=\"back\"").replace("</CustomJoint>\n\t\t\t</objects>", "</EllipsoidJoint>\n\t\t\t</objects>"), "EllipsoidJoint"),
        ("<OpenSimDocument Version=\"40000\"><Model>", "malformed OpenSim model"),
    ]
    for xml, needle in cases:
        with pytest.raises(rmp.ModelError, match=needle):
            rmp.Model.from_osim_string(xml)


def test_the_cop_under_y_up_gravity_lies_on_the_ground_plane(trial):
    model, _, qs, _ = trial
    dt = 0.0025  # the trial's rows 2 on are 2.5 ms apart
    q0, q1, q2 = qs[10], qs[11], qs[12]
    qd, qdd = (q2 - q0) / (2 * dt), (q2 - 2 * q1 + q0) / dt**2
    zero = np.zeros(6)
    cop, force, _ = model.center_of_pressure(q1, np.eye(4), qd, zero, qdd, zero, gravity=model.gravity, normal=[0, 1, 0])
    assert abs(cop[1]) < 1e-12
    # f_r = M (r_G'' - g) is mostly the weight, upwards.
    assert force[1] > 0.5 * model.total_mass * 9.80665
