"""tdnn.rs: TdnnModel (load, predict against the Rust fixtures, save, bad files)
and train (a tiny network learns still vs moving; reports; bad inputs)."""

import io
import json
import pickle
import subprocess
import threading
import time

import numpy as np
import pytest

import ins_py
from conftest import EXCERPT as EXCERPT_PATH
from conftest import REPO
from conftest import TDNN_FIXTURES, labelled

FIXTURES = ["matlab", "small", "narx", "softmax"]
TOL = 1e-5  # the Rust fixture tests' tolerance (f32 kernel vs float64 numpy)
TINY = dict(delays=list(range(6)), hidden=4, epochs=30, batch_size=32, learning_rate=1e-2)


def fixture(name):
    io_ = np.load(TDNN_FIXTURES / f"{name}_io.npz")
    return ins_py.TdnnModel.load(TDNN_FIXTURES / f"{name}.npz"), io_["inputs"], io_["expected"]


def arrays(name):
    with np.load(TDNN_FIXTURES / f"{name}.npz") as z:
        return {k: z[k] for k in z.files}


# --- TdnnModel -------------------------------------------------------------


@pytest.mark.parametrize("name", FIXTURES)
def test_predict_equals_the_committed_expected_outputs(name):
    model, x, want = fixture(name)
    y = model.predict(x)
    assert y.shape == want.shape == (x.shape[0], model.outputs) and y.dtype == np.float64
    np.testing.assert_allclose(y, want, rtol=0, atol=TOL)


def test_properties_of_the_thesis_layout_fixture():
    m = ins_py.TdnnModel.load(TDNN_FIXTURES / "matlab.npz")
    assert m.channels == ["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z"]
    assert (m.sample_rate_hz, m.outputs, m.hidden, m.taps) == (86.0, 1, 15, 41)
    assert m.delays == list(range(41)) and m.score_index == 0
    assert m.name == "TDNN_fixture_matlab"
    assert repr(m).startswith('TdnnModel(name="TDNN_fixture_matlab", channels=6, taps=41, hidden=15')
    soft = ins_py.TdnnModel.load(str(TDNN_FIXTURES / "softmax.npz"))  # str paths too
    assert soft.channels == ["gyr_norm", "acc_norm", "acc_dev", "gyr_absmax"] and soft.outputs == 2


def test_predict_reads_any_layout_and_empty_input():
    model, x, want = fixture("small")
    f = np.asfortranarray(x)
    np.testing.assert_array_equal(model.predict(f), model.predict(x))
    strided = np.repeat(x, 2, axis=0)[::2]
    assert not strided.flags.c_contiguous
    np.testing.assert_array_equal(model.predict(strided), model.predict(x))
    assert model.predict(np.zeros((0, 6))).shape == (0, 3)


def test_predict_rejects_bad_inputs_with_input_error():
    model, x, _ = fixture("matlab")
    with pytest.raises(ins_py.InputError, match=r"X: expected shape \(N, 6\), got \[.*, 5\]"):
        model.predict(x[:, :5])
    with pytest.raises(ins_py.InputError, match="the model's 6 channels, X's columns in order: " + ", ".join(model.channels)):
        model.predict(x[:, :5])
    default = ins_py.TdnnModel.load(REPO / "models" / "default.npz")
    with pytest.raises(ins_py.InputError, match="gyr_norm, acc_norm, gyr_absmax, acc_dev$"):
        default.predict(x)
    with pytest.raises(ins_py.InputError, match="X: expected dtype float64"):
        model.predict(x.astype(np.float32))
    with pytest.raises(ins_py.InputError, match="X: expected a numpy array"):
        model.predict(x.tolist())
    bad = x.copy()
    bad[7, 2] = np.inf
    with pytest.raises(ins_py.InputError, match="X: row 7 holds a non-finite value"):
        model.predict(bad)


def test_save_load_bytes_and_pickle_round_trip(tmp_path):
    model, x, _ = fixture("narx")
    path = tmp_path / "copy.npz"
    model.save(path)
    back = ins_py.TdnnModel.load(path)
    assert back == model and back != fixture("small")[0]
    np.testing.assert_array_equal(back.predict(x), model.predict(x))
    assert set(np.load(path).files) >= {"IW", "b1", "LW", "b2", "sample_rate_hz"}, "numpy reads it"
    assert ins_py.TdnnModel.from_bytes(model.to_bytes()) == model
    assert pickle.loads(pickle.dumps(model)) == model
    with pytest.raises(OSError, match="cannot write model"):
        model.save(tmp_path / "no" / "such" / "dir.npz")


def _write(tmp_path, arrs, name="bad.npz"):
    path = tmp_path / name
    np.savez(path, **arrs)
    return path


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda a: a.update(IW=a["IW"][:, :-1]), r"IW: expected shape \(15, 205\), found \(15, 204\)"),
        (lambda a: a.pop("b1"), "b1: required array missing"),
        (lambda a: a.update(IWW=a["IW"]), r"IWW(\.npy)?: unknown array"),
        (lambda a: a["LW"].__setitem__((0, 3), np.nan), "LW: non-finite value"),
        (lambda a: a.update(transfer1=np.array("relu")), "transfer1: unknown transfer function `relu`"),
        (lambda a: a.update(channels=np.array(["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "speed"])),
         "channels: unknown channel `speed`"),
    ],
)
def test_bad_model_files_raise_model_error_naming_the_array(tmp_path, change, message):
    a = arrays("matlab")
    change(a)
    path = _write(tmp_path, a)
    with pytest.raises(ins_py.ModelError, match=message) as e:
        ins_py.TdnnModel.load(path)
    assert str(e.value).startswith(str(path))
    assert isinstance(e.value, ins_py.InsError)


def test_not_a_model_file(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip archive")
    with pytest.raises(ins_py.ModelError, match="not a readable .npz archive"):
        ins_py.TdnnModel.load(junk)
    with pytest.raises(ins_py.ModelError, match="^bytes: not a readable"):
        ins_py.TdnnModel.from_bytes(b"")
    with pytest.raises(ins_py.MissingFileError, match="cannot read model") as e:
        ins_py.TdnnModel.load(tmp_path / "absent.npz")
    assert isinstance(e.value, FileNotFoundError)


def test_predict_releases_the_gil():
    model, x, _ = fixture("matlab")
    big = np.tile(x, (400, 1))  # ~10^6 samples
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=tick)
    t.start()
    try:
        time.sleep(0.01)
        start = time.perf_counter()
        model.predict(big)
        end = time.perf_counter()
    finally:
        stop.set()
        t.join()
    during = [s for s in ticks if start < s < end]
    assert end - start < 0.02 or len(during) >= 3, f"{len(during)} ticks in {end - start:.3f} s"


# --- train -----------------------------------------------------------------


def test_tiny_network_learns_still_versus_moving():
    x, t = labelled(1200, seed=3)
    start = time.perf_counter()
    model, rep = ins_py.train([(x, t)], **TINY)
    assert time.perf_counter() - start < 10
    assert isinstance(model, ins_py.TdnnModel)
    assert (model.hidden, model.taps, model.delays, model.outputs) == (4, 6, list(range(6)), 1)
    assert model.channels == ["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z"] and model.sample_rate_hz == 86
    assert rep["stop"] == "epochs" and rep["epochs"] == 30 and 1 <= rep["best_epoch"] <= 30
    total = sum(rep[s]["samples"] for s in ("train", "validation", "test"))
    assert total == 1200 - 5, "samples with a full delay line"
    assert abs(rep["train"]["samples"] / total - 0.7) < 0.01
    assert rep["test"]["mse"] < 0.2
    c = np.array(rep["test"]["confusion"])
    assert c.sum() == rep["test"]["samples"] and np.trace(c) / c.sum() > 0.9
    h = rep["history"]
    assert h["train_mse"].shape == h["validation_mse"].shape == (30,)
    assert h["validation_mse"].argmin() + 1 == rep["best_epoch"]
    # on new data of the same kind the trained model separates the states
    x2, t2 = labelled(600, seed=9)
    y = model.predict(x2)[:, 0]
    assert ((y > 0) == (t2 > 0))[10:].mean() > 0.9


def test_training_is_seeded_and_divisions_are_honoured():
    x, t = labelled(500, seed=4)
    a, ra = ins_py.train([(x, t)], **{**TINY, "epochs": 3}, division="block", seed=7)
    b, rb = ins_py.train([{"inputs": x, "targets": t[:, None]}], **{**TINY, "epochs": 3}, division="block", seed=7)
    assert a == b and ra["test"] == rb["test"], "same seed, (N,) or (N, 1) targets: same model"
    c, _ = ins_py.train([(x, t)], **{**TINY, "epochs": 3}, division="block", seed=8)
    assert c != a
    x2, t2 = labelled(300, seed=5)
    _, r = ins_py.train([(x, t), (x2, t2)], **{**TINY, "epochs": 2}, division={"validation": [1]})
    assert (r["train"]["samples"], r["validation"]["samples"], r["test"]["samples"]) == (495, 295, 0)
    assert np.isnan(r["test"]["mse"])


def test_progress_callback_and_cancel():
    x, t = labelled(400, seed=6)
    seen = []
    _, rep = ins_py.train([(x, t)], **TINY, progress=lambda p: seen.append(p) or p["epoch"] < 3)
    assert rep["stop"] == "cancelled" and rep["epochs"] == 3 and len(seen) == 3
    assert set(seen[0]) == {"epoch", "epochs", "train_mse", "validation_mse", "validation_fails"}
    assert seen[0]["epochs"] == 30
    _, rep = ins_py.train([(x, t)], **{**TINY, "epochs": 2}, progress=lambda p: None)
    assert rep["stop"] == "epochs", "None continues"

    def boom(p):
        raise ValueError("stop here")

    with pytest.raises(ValueError, match="stop here"):
        ins_py.train([(x, t)], **TINY, progress=boom)


def test_trained_model_saves_and_loads(tmp_path):
    x, t = labelled(400, seed=6)
    model, _ = ins_py.train([(x, t)], **{**TINY, "epochs": 2}, name="tiny", hidden_transfer="logsig",
                            output_transfer="tansig")
    model.save(tmp_path / "tiny.npz")
    back = ins_py.TdnnModel.load(tmp_path / "tiny.npz")
    assert back == model and back.name == "tiny"
    np.testing.assert_array_equal(back.predict(x), model.predict(x))


def test_bad_training_data_raises_input_error():
    x, t = labelled(300, seed=1)
    with pytest.raises(ins_py.InputError, match=r"recordings\[0\]: .*the labels are missing"):
        ins_py.train([x])
    with pytest.raises(ins_py.InputError, match=r"recordings\[1\]: .*labels are missing"):
        ins_py.train([(x, t), {"inputs": x}])
    with pytest.raises(ins_py.InputError, match=r"recordings\[0\]: targets: expected shape \(300,\), got \[299\]"):
        ins_py.train([(x, t[:-1])])
    with pytest.raises(ins_py.InputError, match=r"recordings\[0\]: inputs: expected shape \(N, 6\), got \[300, 5\]"):
        ins_py.train([(x[:, :5], t)])
    with pytest.raises(ins_py.InputError, match=r"recordings\[0\]: targets: expected dtype float64"):
        ins_py.train([(x, t > 0)])
    nan = x.copy()
    nan[12, 4] = np.nan
    with pytest.raises(ins_py.InputError, match=r"recordings\[0\]: inputs: row 12 holds a non-finite value"):
        ins_py.train([(nan, t)])
    tn = t.copy()
    tn[3] = np.nan
    with pytest.raises(ins_py.InputError, match=r"recordings\[0\]: targets: row 3"):
        ins_py.train([(x, tn)])
    with pytest.raises(ins_py.InputError, match="no recordings"):
        ins_py.train([])
    with pytest.raises(ins_py.InputError, match="longer than the delay line"):
        ins_py.train([(x[:30], np.tile([-1.0, 1.0], 15))])
    with pytest.raises(ins_py.InputError, match="recordings: expected a list"):
        ins_py.train(3)


def test_bad_training_settings_raise_config_error():
    x, t = labelled(300, seed=1)
    with pytest.raises(ins_py.ConfigError, match="unknown channel `speed`"):
        ins_py.train([(x, t)], channels=["speed"])
    with pytest.raises(ins_py.ConfigError, match="hidden_transfer: unknown transfer function"):
        ins_py.train([(x, t)], hidden_transfer="relu")
    with pytest.raises(ins_py.ConfigError, match="division: unknown division"):
        ins_py.train([(x, t)], division="kfold")
    with pytest.raises(ins_py.ConfigError, match="division: unknown key"):
        ins_py.train([(x, t)], division={"valid": [0]})
    with pytest.raises(ins_py.ConfigError, match="no hidden neurons"):
        ins_py.train([(x, t)], **{**TINY, "hidden": 0, "epochs": 1})


def test_train_releases_the_gil():
    x, t = labelled(2000, seed=2)
    done = []
    th = threading.Thread(target=lambda: done.append(ins_py.train([(x, t)], **{**TINY, "epochs": 20})))
    th.start()
    n = 0
    while th.is_alive():
        n += 1
        time.sleep(0.001)
    th.join()
    assert done and n >= 3, f"the main thread ran {n} times while training"


def test_model_from_a_buffer():
    model, x, _ = fixture("softmax")
    buf = io.BytesIO(model.to_bytes())
    assert ins_py.TdnnModel.from_bytes(buf.getvalue()).predict(x).shape == (len(x), 2)


# --- training_data: the inputs of ins-cli train ----------------------------


def test_training_data_from_a_recording():
    sim = ins_py.simulate("discontinuous", seed=2)
    x, t = ins_py.training_data(sim)
    assert x.shape[1] == 6 and x.dtype == np.float64 and t.shape == (x.shape[0],)
    assert abs(x.shape[0] - len(sim)) < 0.05 * len(sim), "86 Hz lines at the model's 86 Hz"
    assert set(np.unique(t)) == {-1.0, 1.0}
    assert abs((t > 0).mean() - sim.button.mean()) < 0.02, "labels from the button (pressed = moving)"
    x2, t2 = ins_py.training_data(sim, sim.truth_still, channels=["gyr_norm", "acc_norm"], rate_hz=43.0)
    assert x2.shape[1] == 2 and abs(x2.shape[0] - len(sim) / 2) < 0.05 * len(sim)
    np.testing.assert_allclose(x2[:, 1].mean(), 1.0, atol=0.02)
    model, rep = ins_py.train([(x, t)], **{**TINY, "epochs": 5})
    assert np.trace(np.array(rep["test"]["confusion"])) / rep["test"]["samples"] > 0.8
    with pytest.raises(ins_py.InputError, match="no button column"):
        ins_py.training_data(ins_py.read(EXCERPT_PATH))
    with pytest.raises(ins_py.InputError, match=r"still: expected shape"):
        ins_py.training_data(sim, sim.truth_still[:-1])


def test_training_equals_ins_cli_train(ins_cli, tmp_path):
    log = tmp_path / "walk.log"
    subprocess.run([str(ins_cli), "simulate", "discontinuous", "--seed", "4", "--duration", "25", "-o", str(log), "-q"],
                   check=True)
    cli_model, report = tmp_path / "cli.npz", tmp_path / "report.json"
    subprocess.run([str(ins_cli), "train", str(log), "-o", str(cli_model), "--report", str(report), "--delays", "0:5",
                    "--hidden", "4", "--epochs", "4", "--seed", "2", "--division", "block",
                    "--moving-weight", "3"], check=True, capture_output=True)
    x, t = ins_py.training_data(ins_py.read(log))
    model, rep = ins_py.train([(x, t)], delays=list(range(6)), hidden=4, epochs=4, seed=2, division="block",
                              moving_weight=3.0)
    assert model == ins_py.TdnnModel.load(cli_model)
    cli = json.loads(report.read_text())
    assert (rep["epochs"], rep["best_epoch"], rep["stop"]) == (cli["epochs"], cli["best_epoch"], cli["stop"])
    for split in cli["splits"]:
        assert rep[split["split"]]["confusion"] == split["confusion"]
        np.testing.assert_allclose(rep[split["split"]]["mse"], split["mse"], rtol=1e-12)
