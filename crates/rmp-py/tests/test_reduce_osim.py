"""rmp.reduce_log on OpenSim walking trials (gait2392 subject01, tests/data/opensim/),
against OpenSim's own outputs and numpy sums independent of rmp:

- the whole-body CoM of every row against BodyKinematics (`center_of_mass`);
- the centroidal CRB inertia against each body's pose from BodyKinematics
  (mass center and body-fixed XYZ angles) and its inertia from the .osim;
- the centroidal angular momentum k_G against each body's velocities from
  BodyKinematics (mass-center velocity, angular velocity);
- the measured CoP against the force-plate formula, and the kinematic CoP
  against it on the raw IK motion and on RRA's dynamically consistent one.

Outputs are in rmp's Z-up world: OpenSim's ground turned +90 degrees about x,
(x, y, z)_world = (x, -z, y)_OpenSim.
"""

import os

import numpy as np
import pytest

import rmp

DATA = os.path.join(os.path.dirname(__file__), "data", "opensim")
MODEL = os.path.join(DATA, "subject01_simbody_adjusted.osim")
FORWARD_Q = os.path.join(DATA, "subject01_walk1_Kinematics_q.mot")
FORWARD_U = os.path.join(DATA, "subject01_walk1_Kinematics_u.sto")
BODY_POS = os.path.join(DATA, "subject01_walk1_BodyKinematics_pos.sto")
BODY_VEL = os.path.join(DATA, "subject01_walk1_BodyKinematics_vel.sto")
IK = os.path.join(DATA, "subject01_walk1_ik.mot")
RRA = os.path.join(DATA, "subject01_walk1_RRA_Kinematics_q.sto")
GRF = os.path.join(DATA, "subject01_walk1_grf.mot")

# world from OpenSim ground
R_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
COMMITTED_TORSO = "<mass_center>0.0052781399999999997 0.34551037000000001 0.033127570000000002</mass_center>"
# the torso mass center of the IK model (subject01_simbody.osim)
IK_TORSO = "<mass_center>-0.0323916 0.34551037000000001 0</mass_center>"


def read_table(path):
    """Column names and rows of an OpenSim table (header up to `endheader`)."""
    with open(path) as f:
        lines = f.read().splitlines()
    end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    names = lines[end + 1].split()
    rows = np.array([[float(x) for x in line.split()] for line in lines[end + 2 :] if line.strip()])
    return names, rows


def model_with_torso(tmp_path, mass_center, name):
    with open(MODEL) as f:
        text = f.read()
    assert text.count(COMMITTED_TORSO) == 1
    path = tmp_path / name
    path.write_text(text.replace(COMMITTED_TORSO, mass_center))
    return str(path)


def bodies_of(path):
    """Each body's mass and inertia about its mass center (body axes), from the .osim."""
    import xml.etree.ElementTree as ET

    out = {}
    for b in ET.parse(path).getroot().iter("Body"):
        xx, yy, zz, xy, xz, yz = (float(x) for x in b.find("inertia").text.split())
        out[b.get("name")] = (float(b.find("mass").text), np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))
    return out


def body_fixed_xyz(angles_deg):
    """OpenSim's BodyKinematics orientation: body-fixed X-Y-Z angles, R = Rx Ry Rz."""
    a, b, c = np.radians(angles_deg)
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return rx @ ry @ rz


def simulated_torso():
    """The torso mass center of the forward simulation, to 1e-10 m: OpenSim's
    torso point of the first row in rmp's torso frame (as test_osim.py finds it)."""
    import test_osim

    model = rmp.Model.from_osim(MODEL)
    _, translational = test_osim.osim_facts(MODEL)
    _, q_names, q_rows = test_osim.read_table(FORWARD_Q)
    _, k_names, k_rows = test_osim.read_table(BODY_POS)
    q = np.array([q_rows[0, q_names.index(n)] * (1.0 if n in translational else np.pi / 180) for n in model.joint_names])
    kin = {name: k_rows[:, i] for i, name in enumerate(k_names)}
    c = test_osim.simulated_torso_mass_center(model, q[None, :], kin)
    assert np.allclose(c, [0.0065205, 0.3455104, 0.0331414], atol=1e-7)
    return "<mass_center>%.10f %.10f %.10f</mass_center>" % tuple(c)


@pytest.fixture(scope="module")
def forward(tmp_path_factory):
    path = model_with_torso(tmp_path_factory.mktemp("model"), simulated_torso(), "simulated.osim")
    res = rmp.reduce_log(FORWARD_Q, model=path, speeds=FORWARD_U, angles="deg")
    return path, res


def test_com_matches_body_kinematics_at_every_row(forward, tmp_path):
    _, res = forward
    names, rows = read_table(BODY_POS)
    want = rows[:, [names.index(f"center_of_mass_{a}") for a in "XYZ"]] @ R_WORLD.T
    assert res.com.shape == want.shape == (175, 3)
    err = np.abs(res.com - want).max()
    assert err < 1e-6, err
    assert res.frame == "world"
    assert np.isnan(res.measured_cop).all() and np.isnan(res.measured_force).all()
    # the committed model's torso differs from the simulation's: the CoM moves by
    # m_torso / M times the torso's shift, which the committed model shows
    committed = rmp.reduce_log(FORWARD_Q, model=MODEL, speeds=FORWARD_U, angles="deg")
    shift = np.abs(committed.com - want).max()
    print(f"\nCoM vs BodyKinematics, 175 rows: max error {err:.1e} m (committed torso: {shift:.1e} m)")
    assert 1e-4 < shift < 1e-3


def test_crb_inertia_from_body_poses_and_the_osim_inertias(forward):
    path, res = forward
    bodies = bodies_of(path)
    names, rows = read_table(BODY_POS)
    mass = sum(m for m, _ in bodies.values())
    worst = 0.0
    for k, row in enumerate(rows):
        col = lambda n: row[names.index(n)]  # noqa: E731
        c = {b: np.array([col(f"{b}_X"), col(f"{b}_Y"), col(f"{b}_Z")]) for b in bodies}
        com = sum(m * c[b] for b, (m, _) in bodies.items()) / mass
        inertia = np.zeros((3, 3))
        for b, (m, i_body) in bodies.items():
            r = body_fixed_xyz([col(f"{b}_Ox"), col(f"{b}_Oy"), col(f"{b}_Oz")])
            d = c[b] - com
            inertia += r @ i_body @ r.T + m * (d @ d * np.eye(3) - np.outer(d, d))
        want = R_WORLD @ inertia @ R_WORLD.T
        worst = max(worst, np.abs(res.inertia[k] - want).max())
    print(f"\ncentroidal CRB inertia vs the bodies' poses, 175 rows: max error {worst:.1e} kg m^2")
    assert worst < 1e-6


def test_angular_momentum_from_body_velocities(forward):
    path, res = forward
    bodies = bodies_of(path)
    pos_names, pos = read_table(BODY_POS)
    vel_names, vel = read_table(BODY_VEL)
    assert np.allclose(vel[:, 0], pos[: len(vel), 0], atol=1e-9)
    mass = sum(m for m, _ in bodies.values())
    worst = 0.0
    for k in range(len(vel)):
        p = lambda n: pos[k, pos_names.index(n)]  # noqa: E731
        v = lambda n: vel[k, vel_names.index(n)]  # noqa: E731
        c = {b: np.array([p(f"{b}_X"), p(f"{b}_Y"), p(f"{b}_Z")]) for b in bodies}
        cd = {b: np.array([v(f"{b}_X"), v(f"{b}_Y"), v(f"{b}_Z")]) for b in bodies}
        com = sum(m * c[b] for b, (m, _) in bodies.items()) / mass
        com_d = sum(m * cd[b] for b, (m, _) in bodies.items()) / mass
        k_g = np.zeros(3)
        for b, (m, i_body) in bodies.items():
            r = body_fixed_xyz([p(f"{b}_Ox"), p(f"{b}_Oy"), p(f"{b}_Oz")])
            # angular velocity in the ground frame, degrees per second
            omega = np.radians([v(f"{b}_Ox"), v(f"{b}_Oy"), v(f"{b}_Oz")])
            k_g += r @ i_body @ r.T @ omega + m * np.cross(c[b] - com, cd[b] - com_d)
        worst = max(worst, np.abs(res.angular_momentum[k] - R_WORLD @ k_g).max())
    print(f"\nk_G vs the bodies' velocities, {len(vel)} rows: max error {worst:.1e} N m s")
    assert worst < 1e-5


def force_plate_cop(grf_names, row, plane_y):
    """The force-plate formula on the plates' plane y (every point on it)."""
    col = lambda n: row[grf_names.index(n)]  # noqa: E731
    fy = px = pz = 0.0
    for plate in ("", "1_"):
        f = col(f"{plate}ground_force_vy")
        assert col(f"{plate}ground_force_py") == plane_y
        fy += f
        px += f * col(f"{plate}ground_force_px") + col(f"{plate}ground_torque_z")
        pz += f * col(f"{plate}ground_force_pz") - col(f"{plate}ground_torque_x")
    return np.array([px / fy, -pz / fy, plane_y]), fy


def cop_distance(res):
    both = ~np.isnan(res.measured_cop[:, 0]) & ~np.isnan(res.cop[:, 0])
    d = np.linalg.norm(res.cop[both] - res.measured_cop[both], axis=1)
    return np.sqrt(np.mean(d**2)), d.max(), both.sum()


def test_kinematic_cop_against_the_force_plates(tmp_path):
    """The force plates' CoP is the force-plate formula's wherever a plate row
    falls on a sample; the kinematic CoP of RRA's dynamically consistent
    motion is within 3 cm RMS of it (2.7 cm measured), far closer than the
    raw IK motion's (60 Hz, unfiltered: its second differences are noisy)."""
    rra = rmp.reduce_log(RRA, model=MODEL, grf=GRF, angles="deg", ground_height=-0.0075)
    assert not any("2 pi" in w for w in rra.warnings), rra.warnings
    names, rows = read_table(GRF)
    checked = 0
    for k, t in enumerate(rra.stamp * 1e-9):
        hit = np.flatnonzero(np.abs(rows[:, 0] - t) < 1e-9)
        if hit.size:
            want, fy = force_plate_cop(names, rows[hit[0]], -0.0075)
            assert np.abs(rra.measured_cop[k] - want).max() < 1e-9
            assert abs(rra.measured_force[k, 2] - fy) < 1e-9
            checked += 1
    assert checked >= 25
    rms, worst, n = cop_distance(rra)
    assert n == len(rra.stamp) == 300
    ik_model = model_with_torso(tmp_path, IK_TORSO, "subject01_simbody.osim")
    ik = rmp.reduce_log(IK, model=ik_model, grf=GRF, ground_height=-0.0075)
    ik_rms, ik_worst, ik_n = cop_distance(ik)
    print(
        f"\nkinematic vs force-plate CoP: RRA {rms * 100:.2f} cm RMS, {worst * 100:.2f} cm max ({n} samples); "
        f"raw IK {ik_rms * 100:.2f} cm RMS, {ik_worst * 100:.2f} cm max ({ik_n} samples)"
    )
    assert rms < 0.03 and worst < 0.08
    assert ik_rms > 3 * rms
    # the total vertical reaction averages to the body weight over whole strides
    weight = rra.mass[0] * 9.80665
    assert abs(np.mean(rra.measured_force[:, 2]) - weight) < 0.05 * weight


def test_angles_warnings_and_errors(tmp_path):
    # RRA's table says inDegrees=no but holds degrees: a warning names it
    res = rmp.reduce_log(RRA, model=MODEL)
    assert any("inDegrees=no" in w and "2 pi" in w for w in res.warnings), res.warnings
    with pytest.raises(rmp.InputError, match="'deg' or 'rad'"):
        rmp.reduce_log(RRA, model=MODEL, angles="grad")
    with pytest.raises(rmp.InputError, match="not both"):
        rmp.reduce_log(RRA, model=MODEL, urdf=MODEL)
    with pytest.raises(FileNotFoundError, match="force plates"):
        rmp.reduce_log(RRA, model=MODEL, grf=tmp_path / "none.mot")
    bad = tmp_path / "bad.mot"
    with open(IK) as f:
        bad.write_text(f.read().replace("endheader", "end"))
    with pytest.raises(rmp.LogError, match=r"bad\.mot:\d+: no 'endheader'"):
        rmp.reduce_log(bad, model=MODEL)
    out = tmp_path / "out.parquet"
    with pytest.raises(rmp.LogError):
        rmp.reduce_to_file(bad, out, model=MODEL)
    assert not out.exists()


def test_to_file_and_back(tmp_path):
    out = tmp_path / "rra.parquet"
    res = rmp.reduce_to_file(RRA, out, model=MODEL, grf=GRF, angles="deg")
    assert res["info"]["samples"] == 300
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(out)
    mem = rmp.reduce_log(RRA, model=MODEL, grf=GRF, angles="deg")
    np.testing.assert_array_equal(table.column("measured_cop_x").to_numpy(), mem.measured_cop[:, 0])
    np.testing.assert_array_equal(table.column("com_z").to_numpy(), mem.com[:, 2])
