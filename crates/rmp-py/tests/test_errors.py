"""Bad input gets a precise Python exception whose message names the problem,
never a ``PanicException``, for wrong shapes and values as for hostile files."""

import math
import re

import numpy as np
import pytest

import rmp

INERTIAL = (
    '<inertial><origin xyz="0 0 0"/><mass value="{mass}"/>'
    '<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>'
)


def link(name, mass="1.0", ixx="0.1", iyy="0.1", izz="0.1"):
    return f'<link name="{name}">{INERTIAL.format(mass=mass, ixx=ixx, iyy=iyy, izz=izz)}</link>'


def joint(name, parent, child, type_="revolute", axis="0 0 1"):
    limit = '<limit lower="-1" upper="1" effort="10" velocity="1"/>' if type_ != "fixed" else ""
    return (
        f'<joint name="{name}" type="{type_}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="{axis}"/>{limit}</joint>'
    )


def robot(*elements):
    return '<?xml version="1.0"?><robot name="r">' + "".join(elements) + "</robot>"


VALID = robot(link("base"), link("l1"), link("l2"), joint("j1", "base", "l1"), joint("j2", "l1", "l2"))


def test_valid_reference_loads():
    model = rmp.Model.from_urdf_string(VALID)
    assert model.joint_names == ["j1", "j2"]
    assert model.nq == 2
    assert model.total_mass == pytest.approx(3.0, rel=1e-12)


#: (id, URDF text, patterns that the message must all match, case-insensitive)
BAD_URDFS = [
    ("malformed_xml", '<robot name="r"><link name="base">', [r"malformed|xml|pars"]),
    ("not_xml", "this is not a robot", [r"malformed|xml|pars"]),
    ("empty", "", [r"malformed|xml|pars|empty"]),
    ("unknown_joint_type",
     robot(link("base"), link("l1"), joint("j1", "base", "l1", type_="screw")), [r"screw"]),
    ("missing_parent",
     robot(link("base"), link("l1"), joint("j1", "nowhere_link", "l1")), [r"nowhere_link"]),
    ("missing_child",
     robot(link("base"), link("l1"), joint("j1", "base", "l1"), joint("j2", "l1", "ghost_link")),
     [r"ghost_link"]),
    ("cycle",
     robot(link("a"), link("b"), link("c"), joint("j1", "a", "b"), joint("j2", "b", "c"),
           joint("j3", "c", "a")),
     [r"cycle|loop|root"]),
    ("cycle_below_root",
     robot(link("base"), link("a"), link("b"), joint("j0", "base", "a"), joint("j1", "a", "b"),
           joint("j2", "b", "a")),
     [r"cycle|loop|parent|two joints"]),
    ("several_roots", robot(link("base"), link("l1"), link("island_link"), joint("j1", "base", "l1")),
     [r"root"]),
    ("duplicate_link", robot(link("base"), link("l1"), link("l1"), joint("j1", "base", "l1")),
     [r"duplicate", r"l1"]),
    ("duplicate_joint",
     robot(link("base"), link("l1"), link("l2"), joint("jdup", "base", "l1"), joint("jdup", "l1", "l2")),
     [r"duplicate", r"jdup"]),
    ("negative_mass", robot(link("base"), link("neg_link", mass="-1.0"), joint("j1", "base", "neg_link")),
     [r"mass", r"neg_link"]),
    ("nan_mass", robot(link("base"), link("nan_link", mass="NaN"), joint("j1", "base", "nan_link")),
     [r"mass|nan|finite", r"nan_link"]),
    ("inf_mass", robot(link("base"), link("inf_link", mass="inf"), joint("j1", "base", "inf_link")),
     [r"mass|inf|finite", r"inf_link"]),
    ("inertia_not_positive_definite",
     robot(link("base"), link("npd_link", ixx="-0.1"), joint("j1", "base", "npd_link")),
     [r"inertia|definite", r"npd_link"]),
    ("inertia_triangle_inequality",
     robot(link("base"), link("tri_link", ixx="1.0", iyy="0.1", izz="0.1"), joint("j1", "base", "tri_link")),
     [r"triangle", r"tri_link"]),
    ("zero_axis",
     robot(link("base"), link("l1"), joint("zero_axis_joint", "base", "l1", axis="0 0 0")),
     [r"axis", r"zero_axis_joint"]),
    ("nan_origin",
     robot(link("base"), link("l1"),
           '<joint name="nan_joint" type="revolute"><parent link="base"/><child link="l1"/>'
           '<origin xyz="0 NaN 0"/><axis xyz="0 0 1"/>'
           '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'),
     [r"nan|finite", r"nan_joint"]),
]


#: Refused only with ``strict=True``; otherwise loaded with a PhysicsWarning
#: (see tests/test_load_warnings.py).
STRICT_ONLY = {"inertia_not_positive_definite", "inertia_triangle_inequality"}


@pytest.mark.parametrize("case", BAD_URDFS, ids=[c[0] for c in BAD_URDFS])
def test_bad_urdf_string(case):
    name, xml, patterns = case
    if name in STRICT_ONLY:
        with pytest.warns(rmp.PhysicsWarning):
            rmp.Model.from_urdf_string(xml)
    with pytest.raises(ValueError) as info:
        rmp.Model.from_urdf_string(xml, strict=name in STRICT_ONLY)
    msg = str(info.value)
    for pattern in patterns:
        assert re.search(pattern, msg, re.IGNORECASE), f"{pattern!r} not in message {msg!r}"


@pytest.mark.parametrize("xml,patterns", [c[1:] for c in BAD_URDFS[3:6]], ids=[c[0] for c in BAD_URDFS[3:6]])
def test_bad_urdf_file(tmp_path, xml, patterns):
    path = tmp_path / "bad.urdf"
    path.write_text(xml)
    with pytest.raises(ValueError) as info:
        rmp.Model.from_urdf(str(path))
    assert re.search(patterns[0], str(info.value), re.IGNORECASE)
    assert str(info.value).count(str(path)) == 1, info.value
    assert isinstance(info.value, rmp.ModelError)


@pytest.mark.parametrize(
    "load",
    [
        lambda: rmp.Model.from_urdf_string("<robot name='r'><link name='a'>"),
        lambda: rmp.Model.from_mjcf_string("<mujoco><worldbody><body name='b'><joint type='hinge' axis='0 0'/>"),
        lambda: rmp.Model.from_osim_string("<OpenSimDocument Version='40000'><Model name='m'><BodySet>"),
    ],
    ids=["urdf", "mjcf", "osim"],
)
def test_a_malformed_robot_file_is_a_model_error_in_every_format(load):
    with pytest.raises(rmp.ModelError, match="malformed"):
        load()


def test_missing_file(tmp_path):
    missing = tmp_path / "no_such_robot.urdf"
    with pytest.raises(FileNotFoundError, match="no_such_robot.urdf"):
        rmp.Model.from_urdf(str(missing))


def test_from_urdf_accepts_pathlike(tmp_path):
    path = tmp_path / "ok.urdf"
    path.write_text(VALID)
    assert rmp.Model.from_urdf(path).nq == 2


def test_fixed_base_flag():
    assert rmp.Model.from_urdf_string(VALID, floating_base=False).nq == 2


# ---------------------------------------------------------------------------
# bad arguments of the algorithms
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def model():
    return rmp.Model.humanoid()


def nonrigid(kind):
    base = np.eye(4)
    if kind == "scaled":
        base[:3, :3] *= 1.1
    elif kind == "sheared":
        base[0, 1] = 0.2
    elif kind == "reflection":
        base[2, 2] = -1.0
    elif kind == "bottom_row":
        base[3, :] = [0.0, 0.0, 1.0, 1.0]
    return base


def calls(model, q, base):
    """Every model method that takes ``(q, base)``."""
    return [
        lambda: model.com(q, base),
        lambda: model.crb_inertia(q, base),
        lambda: model.crb_inertia(q, base, frame="centroidal"),
        lambda: model.frame_pose(model.link_names[-1], q, base),
        lambda: model.com_jacobian(q, base),
        lambda: model.centroidal_momentum_matrix(q, base),
        lambda: model.equimomental_ellipsoid(q, base),
    ]


@pytest.mark.parametrize("length", [0, 3, 1000])
def test_wrong_q_length(model, length):
    q = np.zeros(length)
    for call in calls(model, q, np.eye(4)) + [lambda: model.mechanical_connection(q)]:
        with pytest.raises(ValueError, match=re.escape(f"({length},)")) as info:
            call()
        assert re.search(rf"q.*shape.*\({model.nq},\)", str(info.value)), str(info.value)


def test_q_wrong_ndim(model):
    q = np.zeros((model.nq, 1))
    with pytest.raises(ValueError, match=r"q.*shape"):
        model.com(q, np.eye(4))
    with pytest.raises(ValueError, match=r"q.*shape"):
        model.com(0.0, np.eye(4))


@pytest.mark.parametrize("shape", [(3, 3), (4,), (16,), (4, 4, 1), (3, 4)])
def test_wrong_base_shape(model, shape):
    base = np.zeros(shape)
    for call in calls(model, np.zeros(model.nq), base):
        with pytest.raises(ValueError, match=r"base.*\(4, 4\)"):
            call()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_q(model, bad):
    q = np.zeros(model.nq)
    q[model.nq // 2] = bad
    for call in calls(model, q, np.eye(4)) + [lambda: model.mechanical_connection(q)]:
        with pytest.raises(ValueError, match=r"q.*(finite|nan|inf)") as info:
            call()
        assert "PanicException" not in type(info.value).__name__


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_base(model, bad):
    base = np.eye(4)
    base[1, 3] = bad
    for call in calls(model, np.zeros(model.nq), base):
        with pytest.raises(ValueError, match=r"base.*(finite|nan|inf)"):
            call()


@pytest.mark.parametrize("kind", ["scaled", "sheared", "reflection", "bottom_row"])
def test_non_rigid_base(model, kind):
    for call in calls(model, np.zeros(model.nq), nonrigid(kind)):
        with pytest.raises(ValueError, match=r"base.*(rigid|rotation|orthonormal|homogeneous|bottom)"):
            call()


def test_non_numeric_inputs(model):
    with pytest.raises((ValueError, TypeError)):
        model.com("not a vector", np.eye(4))
    with pytest.raises((ValueError, TypeError)):
        model.com(np.zeros(model.nq), "identity")
    with pytest.raises((ValueError, TypeError)):
        model.com(np.zeros(model.nq, dtype=complex), np.eye(4))


def test_unknown_frame_names_it(model):
    with pytest.raises(ValueError, match="no_such_link"):
        model.frame_pose("no_such_link", np.zeros(model.nq), np.eye(4))


@pytest.mark.parametrize("frame", ["WORLD", "centroid", "", "local"])
def test_unknown_inertia_frame(model, frame):
    with pytest.raises(ValueError, match=r"frame"):
        model.crb_inertia(np.zeros(model.nq), np.eye(4), frame=frame)


def test_errors_are_not_panics(model):
    """Hammer every entry point with garbage: only ValueError/TypeError come out."""
    garbage = [None, [], [[1, 2], [3]], np.full(model.nq, np.nan), np.zeros((4, 4)), object()]
    for q in garbage:
        for base in [np.eye(4), None, np.zeros((4, 4)), [[1]]]:
            for call in calls(model, q, base):
                try:
                    call()
                except (ValueError, TypeError):
                    continue
                except BaseException as exc:  # PanicException derives from BaseException
                    pytest.fail(f"{type(exc).__name__}: {exc}")
                pytest.fail(f"no error for q={q!r}, base={base!r}")


# ---------------------------------------------------------------------------
# hostile inputs: a clear error or a correct result, never a crash,
# hang or huge allocation
# ---------------------------------------------------------------------------
def chain_urdf(n):
    parts = [link("l0")]
    for i in range(1, n + 1):
        parts.append(link(f"l{i}", mass="0.01", ixx="1e-5", iyy="1e-5", izz="1e-5"))
        parts.append(joint(f"j{i}", f"l{i - 1}", f"l{i}", axis="0 1 0" if i % 2 else "1 0 0"))
    return robot(*parts)


def test_long_chain_20000_links():
    model = rmp.Model.from_urdf_string(chain_urdf(20000))
    assert model.nq == 20000
    q = np.full(model.nq, 0.001)
    c = model.com(q, np.eye(4))
    assert np.all(np.isfinite(c))
    assert np.all(np.isfinite(model.crb_inertia(q, np.eye(4), frame="centroidal")))
    pose = model.frame_pose("l20000", q, np.eye(4))
    assert np.all(np.isfinite(pose))


def test_entity_expansion_bomb():
    bomb = ('<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol">'
            + "".join(f'<!ENTITY lol{i} "{("&lol" + (str(i - 1) if i > 1 else "") + ";") * 10}">' for i in range(1, 10))
            + ']><robot name="&lol9;"><link name="a"/></robot>')
    with pytest.raises(ValueError, match="(?i)entity|doctype|malformed"):
        rmp.Model.from_urdf_string(bomb)


def test_huge_attribute():
    xml = robot(f'<link name="{"x" * 5_000_000}"/>')
    try:
        model = rmp.Model.from_urdf_string(xml)
    except ValueError:
        return  # refused with a message: fine
    assert model.nq == 0


def test_deep_nesting():
    xml = '<robot name="r"><link name="a">' + "<visual>" * 5000 + "</visual>" * 5000 + "</link></robot>"
    with pytest.raises(ValueError):
        rmp.Model.from_urdf_string(xml)


@pytest.mark.parametrize("field,value", [
    ("xyz", "0 inf 0"), ("rpy", "nan 0 0"), ("mass", "1e400"), ("axis", "0 0 nan"), ("lower", "nan"),
])
def test_non_finite_urdf_numbers(field, value):
    inertial = INERTIAL.format(mass=value if field == "mass" else "1.0", ixx="0.1", iyy="0.1", izz="0.1")
    origin = f'<origin xyz="{value if field == "xyz" else "0 0 0.1"}" rpy="{value if field == "rpy" else "0 0 0"}"/>'
    axis = value if field == "axis" else "0 0 1"
    lower = value if field == "lower" else "-1"
    xml = robot(link("base"), f'<link name="bad_link">{inertial}</link>',
                f'<joint name="bad_joint" type="revolute"><parent link="base"/><child link="bad_link"/>{origin}'
                f'<axis xyz="{axis}"/><limit lower="{lower}" upper="1" effort="1" velocity="1"/></joint>')
    with pytest.raises(ValueError, match="bad_link|bad_joint"):
        rmp.Model.from_urdf_string(xml)


def test_not_a_string():
    with pytest.raises(TypeError):
        rmp.Model.from_urdf_string(b"<robot/>")
    with pytest.raises((TypeError, ValueError)):
        rmp.Model.from_urdf(None)


def test_special_and_huge_files(tmp_path):
    import os

    if os.path.exists("/dev/zero"):
        with pytest.raises(ValueError, match="regular file"):
            rmp.Model.from_urdf("/dev/zero")
    with pytest.raises(IsADirectoryError):
        rmp.Model.from_urdf(tmp_path)
    huge = tmp_path / "huge.urdf"
    with open(huge, "wb") as f:
        f.truncate(17 << 20)  # sparse: 17 MiB of zeros
    with pytest.raises(ValueError, match="MiB"):
        rmp.Model.from_urdf(huge)
    latin = tmp_path / "latin1.urdf"
    latin.write_bytes(VALID.replace('name="r"', 'name="r\xe9"').encode("latin-1"))
    with pytest.raises(ValueError, match="UTF-8"):
        rmp.Model.from_urdf(latin)


def test_pickle_round_trip(tmp_path):
    import pickle

    path = tmp_path / "ok.urdf"
    path.write_text(VALID)
    for model in (rmp.Model.humanoid(), rmp.Model.from_urdf(path), rmp.Model.from_urdf_string(VALID, floating_base=False)):
        again = pickle.loads(pickle.dumps(model))
        assert again.joint_names == model.joint_names and again.floating_base == model.floating_base
        q = np.linspace(-0.2, 0.2, model.nq)
        assert np.array_equal(again.crb_inertia(q, np.eye(4)), model.crb_inertia(q, np.eye(4)))
