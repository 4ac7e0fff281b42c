"""config.rs: Config mirrors the TOML configuration (thesis defaults)."""

import copy

import pytest

import ins_py


def test_defaults_are_the_thesis_values():
    c = ins_py.Config()
    assert c.mode == "eskf"
    assert c["detector.handheld"] == {"acc_limit_g": 0.01, "gyro_limit_dps": 2.0, "still_limit": 4}
    assert c["calibration.startup_s"] == 2.0
    assert c["calibration.declination_deg"] == 4.21
    assert c["ann.boundary"] == -0.99
    assert c == ins_py.Config.from_toml(c.to_toml())


def test_overrides_merge_into_sections():
    c = ins_py.Config(mode="uog", detector={"profile": "foot"})
    assert c.mode == "uog"
    assert c["detector.profile"] == "foot"
    assert c["detector.lookahead"] == 4, "fields a dict leaves out keep their values"
    c.update(strapdown={"gravity_mps2": 9.81})
    assert c["strapdown.gravity_mps2"] == 9.81


def test_dotted_keys_get_set_reset():
    c = ins_py.Config()
    c["detector.foot.acc_limit_g"] = 0.06
    assert c["detector.foot.acc_limit_g"] == 0.06
    c["calibration"] = {"acc_min": [-1.0, -1.0, -1.0], "acc_max": [1, 1, 1]}
    assert c["calibration.acc_max"] == [1.0, 1.0, 1.0]
    assert "calibration.acc_min" in c
    del c["calibration"]
    assert "calibration.acc_min" not in c
    assert c.get("calibration.acc_min", "unset") == "unset"
    c.mode = "sillystatus"
    c["mode"] = None
    assert c.mode == "eskf"
    with pytest.raises(KeyError):
        c["detector.nope"]


def test_to_dict_and_copies():
    c = ins_py.Config(mode="uog")
    d = c.to_dict()
    assert d["mode"] == "uog"
    assert set(d) >= {"mode", "units", "alignment", "calibration", "detector", "ann", "filters", "attitude", "strapdown"}
    k = c.copy()
    k.mode = "zupt"
    assert c.mode == "uog"
    assert copy.deepcopy(c) == c
    assert c != k


def test_errors_name_the_field():
    c = ins_py.Config()
    with pytest.raises(ins_py.ConfigError, match="acc_limt"):
        c["detector.acc_limt"] = 0.1
    with pytest.raises(ins_py.ConfigError, match="detector.lookahead"):
        c["detector.lookahead"] = "four"
    with pytest.raises(ins_py.ConfigError, match="unknown mode|unknown variant"):
        c.mode = "fast"
    with pytest.raises(ins_py.ConfigError, match="alignment.body"):
        ins_py.Config(alignment={"body": "PXPYNZ"})
    with pytest.raises(ins_py.ConfigError, match="unsupported configuration value"):
        c["mode"] = object()
    assert c == ins_py.Config(), "a failed change leaves the configuration as it was"


def test_load_from_file(tmp_path):
    p = tmp_path / "my.toml"
    p.write_text('mode = "uog"\n[detector]\nprofile = "handheld"\n')
    c = ins_py.Config.load(p, strapdown={"gravity_mps2": 9.81})
    assert (c.mode, c["detector.profile"], c["strapdown.gravity_mps2"]) == ("uog", "handheld", 9.81)
    p.write_text("[detector]\nacc_limt = 1\n")
    with pytest.raises(ins_py.ConfigError, match=r"(?s)my\.toml: .*acc_limt"):
        ins_py.Config.load(p)
    with pytest.raises(ins_py.MissingFileError, match="nope.toml"):
        ins_py.Config.load(tmp_path / "nope.toml")


def test_repo_configs_load():
    from conftest import REPO

    for path in sorted((REPO / "configs").glob("*.toml")):
        if path.name.endswith("-space.toml"):  # a search space of `ins-cli eval --folds`
            continue
        ins_py.Config.load(path)
