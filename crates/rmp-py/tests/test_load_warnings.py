"""``rmp.PhysicsWarning``: non-physical link inertias load as given, with one
Python warning per link; ``strict=True`` refuses them."""

import warnings

import numpy as np
import pytest

import rmp

INERTIA = '<inertia ixx="{}" iyy="{}" izz="{}" ixy="0" ixz="0" iyz="0"/>'


def urdf(b=(0.1, 0.1, 0.1), c=(0.1, 0.1, 0.1)) -> str:
    return f"""<robot name="r">
  <link name="a"><inertial><mass value="1"/>{INERTIA.format(1, 1, 1)}</inertial></link>
  <link name="b"><inertial><origin xyz="0 0 0.5"/><mass value="2"/>{INERTIA.format(*b)}</inertial>
    <visual><geometry><box size="1 1 1"/></geometry><material name="skin"><texture/></material></visual></link>
  <link name="c"><inertial><mass value="3"/>{INERTIA.format(*c)}</inertial></link>
  <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="k" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"""


def test_physics_warning_is_a_user_warning():
    assert issubclass(rmp.PhysicsWarning, UserWarning)
    assert "PhysicsWarning" in rmp.__all__


def test_one_warning_per_non_physical_link_and_the_inertia_used_as_given():
    xml = urdf(b=(1, 1, 3), c=(-0.1, 0.1, 0.1))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = rmp.Model.from_urdf_string(xml)
    assert [w.category for w in caught] == [rmp.PhysicsWarning, rmp.PhysicsWarning]
    texts = [str(w.message) for w in caught]
    assert texts[0] == "link 'b': principal moments 1.000000e0, 1.000000e0, 3.000000e0 violate the triangle inequality"
    assert texts[1].startswith("link 'c': inertia matrix is not positive semi-definite")
    # The warning points at the caller's line, not into rmp.
    assert caught[0].filename == __file__
    # Used as given: at q = 0 the centroidal inertia is the parallel-axis sum
    # of the three links' inertias (CoMs on the z axis at 0, 0.5 and 0).
    masses, zs = np.array([1.0, 2.0, 3.0]), np.array([0.0, 0.5, 0.0])
    com_z = masses @ zs / masses.sum()
    expected = np.diag([1 + 1 - 0.1, 1 + 1 + 0.1, 1 + 3 + 0.1])
    offsets = masses * (zs - com_z) ** 2
    expected += np.diag([offsets.sum(), offsets.sum(), 0.0])
    got = model.crb_inertia(np.zeros(2), np.eye(4), frame="centroidal")[:3, :3]
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_a_clean_robot_warns_nothing():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rmp.Model.from_urdf_string(urdf())
        rmp.Model.from_urdf_string(urdf(), strict=True)


def test_strict_refuses_and_filters_apply(tmp_path):
    xml = urdf(b=(1, 1, 3))
    with pytest.raises(ValueError, match="non-physical inertia: link 'b': principal moments .* triangle inequality"):
        rmp.Model.from_urdf_string(xml, strict=True)
    path = tmp_path / "r.urdf"
    path.write_text(xml)
    with pytest.raises(ValueError, match="link 'b'"):
        rmp.Model.from_urdf(path, strict=True)
    with pytest.warns(rmp.PhysicsWarning, match="link 'b'"):
        rmp.Model.from_urdf(path)
    # warnings.simplefilter("error") turns the warning into an exception.
    with warnings.catch_warnings():
        warnings.simplefilter("error", rmp.PhysicsWarning)
        with pytest.raises(rmp.PhysicsWarning):
            rmp.Model.from_urdf(path)


def test_what_no_computation_can_use_is_still_an_error():
    with pytest.raises(ValueError, match="negative"):
        rmp.Model.from_urdf_string(urdf().replace('<mass value="2"/>', '<mass value="-2"/>'))


#: b's <inertial> as CAD tools and hand edits leave them: urdfdom stops at the
#: first missing or non-numeric value and keeps the link.
INCOMPLETE = {
    "no_mass": '<inertial><origin xyz="0 0 0.5"/>' + INERTIA.format(1, 1, 1) + "</inertial>",
    "mass_not_a_number": '<inertial><mass value="abc"/>' + INERTIA.format(1, 1, 1) + "</inertial>",
    "no_inertia": '<inertial><origin xyz="0.1 0 0.5"/><mass value="2"/></inertial>',
    "inertia_without_izz": '<inertial><origin xyz="0 0.2 0.5"/><mass value="2"/>'
                           '<inertia ixx="1" iyy="1" ixy="0" ixz="0" iyz="0"/></inertial>',
}


@pytest.mark.parametrize("name", INCOMPLETE)
def test_an_incomplete_inertial_is_read_as_pinocchio_reads_it(name):
    from oracle import assert_close, pin, pin_inertia_to_ours

    xml = urdf()
    start = xml.index('<link name="b">') + len('<link name="b">')
    end = xml.index("</inertial>", start) + len("</inertial>")
    xml = xml[:start] + INCOMPLETE[name] + xml[end:]
    with pytest.warns(rmp.PhysicsWarning, match="link 'b': its <inertial> has"):
        model = rmp.Model.from_urdf_string(xml)
    with pytest.raises(ValueError, match="link 'b'"):
        rmp.Model.from_urdf_string(xml, strict=True)
    pm = pin.buildModelFromXML(xml, pin.JointModelFreeFlyer())
    pd = pm.createData()
    assert_close(model.total_mass, pin.computeTotalMass(pm), what="total mass")
    q, base = np.array([0.3, -0.4]), np.eye(4)
    pq = pin.neutral(pm)
    pq[7:] = q  # both revolute joints, in the same order
    assert list(pm.names)[2:] == model.joint_names
    assert_close(model.com(q, base), pin.centerOfMass(pm, pd, pq), what="CoM")
    pin.ccrba(pm, pd, pq, np.zeros(pm.nv))
    assert_close(model.crb_inertia(q, base, frame="centroidal"), pin_inertia_to_ours(pd.Ig.matrix()),
                 what="centroidal inertia")


def test_a_floating_joint_from_a_massless_world_is_the_floating_base():
    """``world --floating--> a``: Pinocchio nests a second free-flyer; with the
    outer one at the identity and the inner one putting ``a`` at ``T0``, both
    give the same CoM and centroidal inertia."""
    from oracle import assert_close, pin, pin_inertia_to_ours, random_base

    origin = pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3), np.array([1.0, 2.0, 3.0]))
    floating = ('<link name="world"/><joint name="float" type="floating">'
                '<origin xyz="1 2 3" rpy="0.1 -0.2 0.3"/><parent link="world"/><child link="a"/></joint>')
    xml = urdf(b=(0.1, 0.2, 0.25)).replace("</robot>", floating + "</robot>")
    model = rmp.Model.from_urdf_string(xml)
    assert model.joint_names == ["j", "k"]
    pm = pin.buildModelFromXML(xml, pin.JointModelFreeFlyer())
    pd = pm.createData()
    rng = np.random.default_rng(7)
    for _ in range(3):
        q, base = rng.uniform(-1, 1, size=2), random_base(rng)
        inner = origin.inverse() * pin.SE3(base[:3, :3], base[:3, 3])
        pq = np.concatenate([pin.SE3ToXYZQUAT(pin.SE3.Identity()), pin.SE3ToXYZQUAT(inner),
                             [q[model.joint_names.index(n)] for n in list(pm.names)[3:]]])
        assert_close(model.com(q, base), pin.centerOfMass(pm, pd, pq), what="CoM")
        pin.ccrba(pm, pd, pq, np.zeros(pm.nv))
        assert_close(model.crb_inertia(q, base, frame="centroidal"), pin_inertia_to_ours(pd.Ig.matrix()),
                     what="centroidal inertia")
