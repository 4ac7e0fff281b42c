#!/usr/bin/env python3
"""Check tools/export_tdnn.m + tools/mat_to_npz.py end to end with GNU Octave.

    python tools/check_export_tdnn.py

Octave has no timedelaynet, so this builds a stand-in `net` struct with the fields
export_tdnn.m reads (net.IW{1,1}, net.b, net.LW{2,1}, net.inputWeights{1,1}.delays,
net.inputs{1}.processFcns/processSettings with removeconstantrows and mapminmax
settings as MATLAB stores them: 1-based keep/remove, column vectors, ...) from the
committed MATLAB-layout fixture, runs export_tdnn, converts the .mat, and checks
that every array equals the fixture's. Exits 0 with a notice when octave is absent.
"""
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import scipy.io

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import mat_to_npz  # noqa: E402

FIXTURE = os.path.join(HERE, "..", "crates", "ins-core", "tests", "fixtures", "tdnn", "matlab.npz")

OCTAVE = r"""
load('net_parts.mat');
rc.keep = double(keep1); rc.remove = double(remove1); rc.value = const_value; rc.xrows = 6; rc.yrows = numel(keep1);
mm.xmin = xmin(:); mm.xmax = xmax(:); mm.ymin = -1; mm.ymax = 1;
om.xmin = oxmin; om.xmax = oxmax; om.ymin = -1; om.ymax = 1;
in1.size = 6; in1.processFcns = {'removeconstantrows', 'mapminmax'}; in1.processSettings = {rc, mm};
out2.size = 1; out2.processFcns = {'removeconstantrows', 'mapminmax'};
orc.keep = 1; orc.remove = zeros(1, 0); orc.value = zeros(0, 1);
out2.processSettings = {orc, om};
net.name = 'TDNN_fixture_matlab';
net.numLayers = 2; net.numInputs = 1;
net.inputConnect = [1; 0]; net.layerConnect = [0 0; 1 0]; net.outputConnect = [0 1];
net.inputs = {in1}; net.outputs = {[], out2};
net.inputWeights = cell(2, 1); net.inputWeights{1, 1}.delays = 0:40;
net.IW = cell(2, 1); net.IW{1, 1} = IW;
net.LW = cell(2, 2); net.LW{2, 1} = LW;
net.b = {b1; b2};
l1.transferFcn = 'tansig'; l2.transferFcn = 'purelin'; net.layers = {l1; l2};
addpath(tools_dir);
export_tdnn(net, 'exported.mat', {'gyr_x','gyr_y','gyr_z','acc_x','acc_y','acc_z'}, 86);
"""


def main():
    octave = shutil.which("octave-cli") or shutil.which("octave")
    if octave is None:
        print("octave not installed: export_tdnn.m not checked")
        return 0
    with np.load(FIXTURE) as z:
        f = {k: z[k] for k in z.files}
    keep1 = f["in_keep"] + 1
    remove1 = np.setdiff1d(np.arange(1, 7), keep1)
    parts = {
        "keep1": keep1.reshape(1, -1).astype(float),
        "remove1": remove1.reshape(1, -1).astype(float),
        "const_value": np.full((len(remove1), 1), 0.25),
        "xmin": f["in_xmin"].reshape(-1, 1),
        "xmax": f["in_xmax"].reshape(-1, 1),
        "oxmin": f["out_xmin"].reshape(-1, 1),
        "oxmax": f["out_xmax"].reshape(-1, 1),
        "IW": f["IW"],
        "LW": f["LW"],
        "b1": f["b1"].reshape(-1, 1),
        "b2": f["b2"].reshape(-1, 1),
        "tools_dir": HERE,
    }
    with tempfile.TemporaryDirectory() as d:
        scipy.io.savemat(os.path.join(d, "net_parts.mat"), parts)
        r = subprocess.run([octave, "--no-gui", "--quiet", "--eval", OCTAVE], cwd=d, capture_output=True, text=True)
        if r.returncode != 0:
            print(r.stdout, r.stderr)
            return 1
        got = mat_to_npz.convert(scipy.io.loadmat(os.path.join(d, "exported.mat")))
    bad = []
    for k in sorted(set(f) | set(got)):
        if k not in f or k not in got:
            bad.append(f"{k}: only in {'export' if k in got else 'fixture'}")
        elif f[k].shape != got[k].shape or not np.array_equal(f[k], got[k]):
            bad.append(f"{k}: fixture {f[k].shape} {f[k].dtype} vs export {got[k].shape} {got[k].dtype}")
    if bad:
        print("\n".join(bad))
        return 1
    print(f"export_tdnn.m + mat_to_npz.py reproduce {os.path.basename(FIXTURE)}: {len(f)} arrays equal")
    return 0


if __name__ == "__main__":
    sys.exit(main())
