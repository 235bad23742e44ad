import numpy as np
import pytest

import stewart as st
from stewart.errors import ValidationError
from stewart.platform import LegBody, Platform, RigidBody
from stewart.platform.toml_file import load_platform, platform_from_dict, platform_to_dict, save_platform


def _kwargs(p: Platform) -> dict:
    return dict(base_points=p.base_points, top_points=p.top_points, home_height=p.home_height,
                top=p.top, lower_leg=p.lower_leg, upper_leg=p.upper_leg, force_limit=p.force_limit)


def test_mathworks_numbers_are_specs():
    p = st.presets.mathworks()
    base_angles = np.rad2deg(np.arctan2(p.base_points[:, 1], p.base_points[:, 0]))
    top_angles = np.rad2deg(np.arctan2(p.top_points[:, 1], p.top_points[:, 0]))
    np.testing.assert_allclose(base_angles, [-2.5, 2.5, 117.5, 122.5, -122.5, -117.5], atol=1e-12)
    np.testing.assert_allclose(top_angles, [-50, 50, 70, 170, -170, -70], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(p.base_points, axis=1), 3.0, rtol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(p.top_points, axis=1), 1.0, rtol=1e-15)
    assert p.home_height == 2.0 and p.force_limit == 5e5 and p.gravity == 9.81
    np.testing.assert_allclose(p.home_leg_lengths, 3.1538, atol=5e-5)  # the demo's L0, 4 decimals
    assert p.top.mass == 1216.9
    np.testing.assert_array_equal(np.diag(p.top.inertia), [304.48, 304.48, 608.46])
    assert (p.lower_leg.mass, p.lower_leg.inertia_transverse, p.lower_leg.inertia_axial) == (92.11, 43.02, 0.156)
    assert (p.upper_leg.mass, p.upper_leg.inertia_transverse, p.upper_leg.inertia_axial) == (51.81, 24.17, 0.023)
    assert p.lower_leg.com_distance == p.upper_leg.com_distance == 1.1827
    assert abs(1.1827 - 3 / 8 * p.home_leg_lengths[0]) < 5e-5
    np.testing.assert_array_equal(p.phi, [1216.9, 92.11, 51.81])


def test_liu_6_3_base_hexagon_alternates_b_and_d():
    a, b, d = 1.3, 0.4, 2.2
    p = st.presets.liu_6_3(a, b, d)
    B = p.base_points
    sides = np.linalg.norm(B - np.roll(B, -1, axis=0), axis=1)
    np.testing.assert_allclose(sides, [b, d, b, d, b, d], rtol=1e-14)
    # legs (1,2), (3,4), (5,6) share a top vertex on a circle of radius a/sqrt(3), 120 deg apart
    T = p.top_points
    np.testing.assert_array_equal(T[0], T[1])
    np.testing.assert_array_equal(T[2], T[3])
    np.testing.assert_allclose(np.linalg.norm(T, axis=1), a / np.sqrt(3), rtol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(T[0] - T[2]), a, rtol=1e-14)
    # by symmetry all home legs are equal
    np.testing.assert_allclose(p.home_leg_lengths, p.home_leg_lengths[0], rtol=1e-14)


def test_platform_is_frozen():
    p = st.presets.mathworks()
    with pytest.raises(AttributeError):
        p.home_height = 3.0
    with pytest.raises(ValueError):
        p.base_points[0, 0] = 1.0


@pytest.mark.parametrize("change, field", [
    (lambda k: k.update(top=RigidBody(-1.0, np.eye(3))), "top.mass"),
    (lambda k: k.update(top=RigidBody(1000.0, np.diag([1.0, 1.0, -1.0]))), "top.inertia"),
    (lambda k: k.update(top=RigidBody(1000.0, np.diag([1.0, 1.0, 5.0]))), "top.inertia"),
    (lambda k: k.update(top=RigidBody(1000.0, [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])), "top.inertia"),
    (lambda k: k.update(lower_leg=LegBody(-3.0, 1.0, 0.1, 1.0, name="lower_leg")), "lower_leg.mass"),
    (lambda k: k.update(upper_leg=LegBody(3.0, 1.0, 0.1, float("nan"), name="upper_leg")), "upper_leg.com_distance"),
    (lambda k: k.update(home_height=0.0), "home_height"),
    (lambda k: k.update(force_limit=-5.0), "force_limit"),
    (lambda k: k.update(base_points=np.zeros((6, 3))), "base_points"),
    (lambda k: k.update(base_points=np.column_stack([np.linspace(-1, 1, 6), np.zeros(6), np.zeros(6)])), "base_points"),
    (lambda k: k.update(top_points=np.zeros((5, 3))), "top_points"),
    (lambda k: k.update(top_points=np.where(np.eye(6, 3) > 0, np.inf, k["top_points"])), "top_points"),
    (lambda k: k.update(stroke=(3.5, 4.0)), "stroke"),
    (lambda k: k.update(stroke=(3.0, 2.0)), "stroke"),
])
def test_invalid_values_are_refused_naming_the_field(change, field):
    kwargs = _kwargs(st.presets.mathworks())
    with pytest.raises(ValidationError) as info:
        change(kwargs)
        Platform(**kwargs)
    assert info.value.field == field
    assert field in str(info.value)


def test_duplicate_leg_is_refused():
    kwargs = _kwargs(st.presets.mathworks())
    base, top = kwargs["base_points"].copy(), kwargs["top_points"].copy()
    base[1], top[1] = base[0], top[0]
    kwargs.update(base_points=base, top_points=top)
    with pytest.raises(ValidationError, match="legs 1 and 2"):
        Platform(**kwargs)


def test_platform_singular_at_home_is_refused():
    # Top points equal to the base points scaled onto the same circle with every leg vertical:
    # a pure rotation about z then leaves all leg lengths unchanged to first order (twist singularity).
    kwargs = _kwargs(st.presets.mathworks())
    kwargs.update(top_points=kwargs["base_points"].copy())
    with pytest.raises(ValidationError, match="singular at home"):
        Platform(**kwargs)


def test_toml_round_trip_is_exact(tmp_path, platform):
    path = tmp_path / "plant.toml"
    save_platform(platform, path)
    back = load_platform(path)
    np.testing.assert_array_equal(back.base_points, platform.base_points)
    np.testing.assert_array_equal(back.top_points, platform.top_points)
    np.testing.assert_array_equal(back.top.inertia, platform.top.inertia)
    assert platform_to_dict(back) == platform_to_dict(platform)


def test_toml_unknown_key_suggests_the_right_one(tmp_path):
    data = platform_to_dict(st.presets.mathworks())
    data["lower_leg"]["com_distnce"] = data["lower_leg"].pop("com_distance")
    with pytest.raises(ValidationError) as info:
        platform_from_dict(data, source="plant.toml")
    msg = str(info.value)
    assert "plant.toml" in msg and "lower_leg.com_distnce" in msg and "com_distance" in msg


def test_toml_physics_errors_name_file_and_key(tmp_path):
    data = platform_to_dict(st.presets.mathworks())
    data["top"]["mass"] = -10.0
    path = tmp_path / "bad.toml"
    import tomli_w
    path.write_text(tomli_w.dumps(data))
    with pytest.raises(ValidationError) as info:
        load_platform(path)
    assert info.value.field == "top.mass" and str(path) in str(info.value)


def test_toml_wrong_length_is_refused():
    data = platform_to_dict(st.presets.mathworks())
    data["base_points"] = data["base_points"][:5]
    with pytest.raises(ValidationError, match="base_points"):
        platform_from_dict(data)


def test_with_masses_changes_only_masses():
    p = st.presets.mathworks()
    q = p.with_masses(m_top=1500.0)
    assert q.top.mass == 1500.0 and q.lower_leg.mass == p.lower_leg.mass
    np.testing.assert_array_equal(q.top.inertia, p.top.inertia)
