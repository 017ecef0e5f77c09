"""Robot profiles: the ERS-7's is the generated model, names resolve, and each kind of bad profile is refused
with a message naming the file and what is wrong."""

from pathlib import Path

import pytest

from sim_field import ProfileError, build_world, ers7, load_profile, robot_names
from sim_field.profile import BUILTIN_DIR

ERS7_TOML = (BUILTIN_DIR / "ers7.toml").read_text()


def test_the_ers7_model_file_is_what_its_generator_writes():
    assert ers7.MJCF_PATH.read_text() == ers7.robot_mjcf()
    assert load_profile("ers7").mjcf == ers7.MJCF_PATH


def test_names_resolve_built_in_then_search_path_then_paths(tmp_path, monkeypatch):
    (tmp_path / "mine.toml").write_text(_ers7_variant("[gait]", "[gait]"))
    assert "mine" not in robot_names()
    monkeypatch.setenv("GAITEVO_ROBOTS", str(tmp_path))
    assert robot_names()[:2] == ("ers7", "mine")
    assert load_profile("mine").name == "mine"
    assert load_profile(str(tmp_path / "mine.toml")).path == tmp_path / "mine.toml"
    with pytest.raises(ProfileError, match=r"unknown robot 'aibo'.*known: ers7, mine"):
        load_profile("aibo")


def _ers7_variant(old: str, new: str) -> str:
    assert old in ERS7_TOML
    text = ERS7_TOML.replace(old, new)
    return text.replace('mjcf = "ers7.xml"', f'mjcf = "{BUILTIN_DIR / "ers7.xml"}"')


def _write(tmp_path: Path, text: str, name: str = "robot") -> str:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return str(path)


def test_a_profile_is_named_by_its_file(tmp_path):
    with pytest.raises(ProfileError, match=r"its file name \(the robot's name\) must be 1-64 characters"):
        load_profile(
            _write(tmp_path, ERS7_TOML.replace('"ers7.xml"', f'"{BUILTIN_DIR / "ers7.xml"}"'), "my robot")
        )


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("[standing]", "[standing", "is not valid TOML"),
        ('mjcf = "ers7.xml"', 'mjcf = "nowhere.xml"', "its MJCF file '.*nowhere.xml' does not exist"),
        ('actuator = "position"', 'actuator = "hydraulic"', "actuator must be one of position, motor"),
        ("[legs.rh]", "[legs.rr]", r"\[legs\] must have exactly lf, rf, lh, rh"),
        ('"rh_j2", "rh_j3"]', '"rh_j2"]', "legs.rh.joints must list three joint names"),
        ("front_x_m = 0.02", "front_x_m = 'forward'", "standing.front_x_m must be a finite number"),
        ('mjcf = "ers7.xml"', 'name = "mine"\nmjcf = "ers7.xml"', "unknown key 'name'"),
        ("[gait]", "[gaits]", "unknown key 'gaits'"),
    ],
)
def test_malformed_profiles_are_refused(tmp_path, old, new, message):
    path = _write(tmp_path, _ers7_variant(old, new))
    with pytest.raises(ProfileError, match=f"robot profile '{path}'.*{message}"):
        load_profile(path)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            '"lf_j1", "lf_j2"',
            '"lf_hip", "lf_j2"',
            "legs.lf.joints names joint 'lf_hip'.*joints: head_pan",
        ),
        ('foot_geom = "rh_foot"', 'foot_geom = "rh_paw"', "legs.rh.foot_geom names geom 'rh_paw'.*rh_foot"),
        (
            'foot_geom = "rh_foot"',
            'foot_site = "rh_paw"',
            "foot_site names site 'rh_paw'.*its sites: none",
        ),
        ('imu_body = "torso"', 'imu_body = "chest"', "imu_body names body 'chest'.*its bodies: head"),
        ('camera = "head_camera"', 'camera = "eye"', "camera names camera 'eye'.*head_camera"),
        ('actuator = "position"', 'actuator = "motor"\n[motor]\nkp = 1\nkd = 0', "not a motor actuator"),
        ('"lf_j1", "lf_j2", "lf_j3"', '"lf_j3", "lf_j2", "lf_j1"', "must follow each other from the body"),
        ('foot_geom = "lf_foot"', 'foot_geom = "lf_lower"', "foot_geom 'lf_lower' is not a sphere"),
        ('imu_body = "torso"', 'imu_body = "head"', "must be the robot's free-floating root body"),
    ],
)
def test_profiles_naming_what_the_model_lacks_are_refused(tmp_path, old, new, message):
    path = _write(tmp_path, _ers7_variant(old, new))
    with pytest.raises(ProfileError, match=f"robot profile '{path}'.*{message}"):
        build_world(path, field=False)


def test_a_name_two_profile_files_share_is_refused_as_ambiguous(tmp_path, monkeypatch):
    """A name travels alone in messages: a user's ers7.toml beside the built-in one cannot silently lose
    (or win) against it; every agent must resolve a name to one robot."""
    import shutil

    from sim_field.profile import BUILTIN_DIR, profile_path

    shutil.copy(BUILTIN_DIR / "ers7.toml", tmp_path / "ers7.toml")
    monkeypatch.setenv("GAITEVO_ROBOTS", str(tmp_path))
    with pytest.raises(ProfileError, match=r"robot name 'ers7' is ambiguous: .*ers7.toml and .*ers7.toml"):
        profile_path("ers7")
    assert profile_path(str(tmp_path / "ers7.toml")) == (tmp_path / "ers7.toml").resolve()  # a path is one
