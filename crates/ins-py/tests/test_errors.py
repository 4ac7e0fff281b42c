"""errors.rs: the exception hierarchy and which core error maps where."""

import numpy as np
import pytest

import ins_py


def test_hierarchy():
    for cls in (ins_py.ConfigError, ins_py.ReadError, ins_py.EngineError, ins_py.ModelError, ins_py.InputError):
        assert issubclass(cls, ins_py.InsError)
        assert cls.__module__ == "ins_py"
        assert cls.__doc__
    assert issubclass(ins_py.InsError, Exception)
    assert issubclass(ins_py.MissingFileError, ins_py.ReadError)
    assert issubclass(ins_py.MissingFileError, FileNotFoundError)


def test_missing_file_is_a_file_not_found_error_naming_the_path(tmp_path):
    path = tmp_path / "missing.csv"
    with pytest.raises(FileNotFoundError) as info:
        ins_py.read(path)
    assert isinstance(info.value, ins_py.ReadError)
    assert str(info.value) == f"{path}: No such file or directory (os error 2)"
    assert info.value.errno == 2


def test_unreadable_recording_carries_the_reader_message(tmp_path):
    path = tmp_path / "garbage.txt"
    path.write_text("hello world\nthis is not imu data\n")
    with pytest.raises(ins_py.ReadError, match=r"garbage\.txt: cannot detect the input format") as info:
        ins_py.read(path)
    assert not isinstance(info.value, FileNotFoundError)


def test_ann_mode_without_model_is_a_model_error():
    with pytest.raises(ins_py.ModelError, match="mode `ann` needs a network model"):
        ins_py.Engine(ins_py.Config(mode="ann"))


def test_invalid_configuration_is_a_config_error():
    with pytest.raises(ins_py.ConfigError, match="calibration.field_gate"):
        ins_py.Config(calibration={"field_gate": 2.0})


def test_bad_input_is_an_input_error():
    with pytest.raises(ins_py.InputError, match="gyroscope"):
        ins_py.Engine().process(time=np.zeros(3), gyroscope=np.zeros((3, 2)), accelerometer=np.zeros((3, 3)))
