"""Bad input raises pidlab.SceneError naming the file, the key, the value and the allowed
range, before any work; a good scene with the same keys loads (the test can tell)."""

import pytest

import pidlab


def test_bad_override_names_the_key(root):
    path = root / "scenes" / "quickstart.toml"
    with pytest.raises(pidlab.SceneError) as e:
        pidlab.Scene.load(path, set={"particles.count": -5})
    msg = str(e.value)
    assert "quickstart.toml" in msg and "particles.count" in msg and "-5" in msg
    keys = [i["key"] for i in e.value.issues]
    assert "particles.count" in keys
    issue = e.value.issues[keys.index("particles.count")]
    assert issue["overridden_by"] == "particles.count=-5"
    assert issue["allowed"]
    # The same key with an allowed value loads.
    assert pidlab.Scene.load(path, set={"particles.count": 50}).check()["particles"] == 50


def test_bad_file_gives_line_and_column(tmp_path, root):
    text = (root / "scenes" / "quickstart.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("count = 200", "count = -200", 1))
    with pytest.raises(pidlab.SceneError) as e:
        pidlab.Scene.load(bad)
    issue = next(i for i in e.value.issues if i["key"] == "particles.count")
    line = next(n for n, l in enumerate(bad.read_text().splitlines(), 1) if "count = -200" in l)
    assert issue["line"] == line and issue["column"] >= 1
    assert f"bad.toml:{line}:" in str(e.value)
    assert isinstance(e.value, pidlab.PidlabError)


def test_a_value_python_cannot_say_in_toml_is_refused():
    with pytest.raises(TypeError, match="particles.count"):
        pidlab.Scene.load("scenes/quickstart.toml", set={"particles.count": object()})


def test_missing_file_is_a_scene_error(tmp_path):
    with pytest.raises(pidlab.SceneError, match="nothing.toml"):
        pidlab.Scene.load(tmp_path / "nothing.toml")


def test_typed_variants_are_validated_again(root):
    s = pidlab.Scene.load(root / "scenes" / "quickstart.toml")
    assert s.with_seed(s.seed + 1).hash != s.hash
    with pytest.raises(pidlab.SceneError, match="duration_s"):
        s.with_duration_s(-1.0)
