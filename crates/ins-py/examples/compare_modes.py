"""Reproduce the thesis' comparison of processing modes (Table 7.1, chapter 7)
on one recording, and save matplotlib figures.

    pip install ./crates/ins-py matplotlib
    python crates/ins-py/examples/compare_modes.py ../shared/data/xio_long_walk.csv --out-dir out
    python crates/ins-py/examples/compare_modes.py REC --model models/default.npz

Modes compared: ``uog`` (gyro only), ``sillystatus`` (attitude from the
accelerometer when still) and ``zupt`` (SillyStatus with zero-velocity updates),
and the thesis' ANN modes ``ann`` and ``ann-sillystatus`` when a trained network
is there: ``--model PATH`` (default ``models/default.npz`` of the repository;
``ins_py.train`` or ``ins-cli train`` make one). Without a model file the script
says so and skips them.

Figures written to ``--out-dir``:
  modes_trajectory.png  horizontal path (E, N) of every mode, and zoomed without uog
  modes_state.png       |gyro|, SillyStatus decision, |v| and (with a model) the network output over time
  modes_error.png       distance from the start point over time (the recordings
                        are closed loops: they end where they started)
Printed: final position, 2-D path length and closed-loop error per mode.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import ins_py

MODES = ["uog", "sillystatus", "zupt"]
ANN_MODES = ["ann", "ann-sillystatus"]
REPO = Path(__file__).resolve().parents[3]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("recording", type=Path, nargs="?",
                   default=REPO / "data" / "xio_short_walk_excerpt.csv")
    p.add_argument("--config", type=Path, help="TOML configuration (ins-cli --config)")
    p.add_argument("--align", help="body alignment, e.g. PXNYNZ for a z-down sensor")
    p.add_argument("--model", type=Path, default=REPO / "models" / "default.npz",
                   help="TDNN model file for the ANN modes (default: models/default.npz)")
    p.add_argument("--out-dir", type=Path, default=Path("out"))
    args = p.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    base = ins_py.Config.load(args.config) if args.config else ins_py.Config()
    if args.align:
        base["alignment.body"] = args.align
    rec = ins_py.read(args.recording, config=base)
    model = None
    if args.model.is_file():
        model = ins_py.TdnnModel.load(args.model)
        print(f"ANN modes with {args.model}: {model}")
    else:
        print(f"no model file {args.model} (pass --model PATH): skipping the ANN modes {', '.join(ANN_MODES)}")
    modes = MODES + (ANN_MODES if model else [])
    runs = {mode: ins_py.replay(rec, base, mode=mode, model=model) for mode in modes}
    args.out_dir.mkdir(parents=True, exist_ok=True)

    print(f"{args.recording}: {len(rec)} samples, {rec.time[-1] - rec.time[0]:.1f} s")
    print(f"{'mode':<16} {'final E':>9} {'final N':>9} {'path 2D':>9} {'loop err':>9} {'% path':>7} {'still':>6}")
    for mode, tr in runs.items():
        pos = tr.position
        step = np.diff(pos[:, :2], axis=0)
        path = float(np.hypot(step[:, 0], step[:, 1]).sum())
        err = float(np.hypot(*(pos[-1, :2] - pos[0, :2])))
        pct = 100 * err / path if path > 0 else 0.0
        print(f"{mode:<16} {pos[-1, 0]:9.3f} {pos[-1, 1]:9.3f} {path:9.2f} {err:9.3f} {pct:7.2f} {tr.still.mean():6.1%}")

    fig, axes = plt.subplots(1, 2, figsize=(13, 6.5))
    for ax, shown, title in ((axes[0], modes, "all modes"), (axes[1], modes[1:], "without uog (zoomed)")):
        for mode in shown:
            ax.plot(runs[mode].position[:, 0], runs[mode].position[:, 1], label=mode, color=f"C{modes.index(mode)}")
        ax.plot(0, 0, "ko", label="start")
        ax.set(xlabel="East (m)", ylabel="North (m)", title=f"{args.recording.name}: {title}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend()
        ax.grid(True)
    fig.savefig(args.out_dir / "modes_trajectory.png", dpi=120, bbox_inches="tight")

    zupt = runs["zupt"]
    t = zupt.time - zupt.time[0]
    fig, axes = plt.subplots(4 if model else 3, 1, figsize=(10, 8 if model else 6), sharex=True)
    axes[0].plot(t, np.abs(zupt.gyroscope).max(axis=1), lw=0.6)
    axes[0].set(ylabel="max |gyro| (deg/s)")
    axes[1].plot(t, zupt.silly_still, lw=0.6, drawstyle="steps-post")
    axes[1].set(ylabel="SillyStatus still")
    axes[2].plot(t, np.linalg.norm(zupt.velocity, axis=1), lw=0.6)
    axes[2].set(ylabel="|v| zupt (m/s)")
    if model:
        ann = runs["ann-sillystatus"]
        axes[3].plot(t, ann.nn_raw, lw=0.5, label="raw")
        axes[3].plot(t, ann.nn_filtered, lw=0.8, label="filtered (KF for NN)")
        axes[3].axhline(base["ann.boundary"], color="k", lw=0.6, ls="--", label="NN status boundary")
        axes[3].set(ylabel="network output")
        axes[3].legend(loc="upper right", fontsize="small")
    axes[-1].set(xlabel="time (s)")
    for a in axes:
        a.grid(True)
    fig.savefig(args.out_dir / "modes_state.png", dpi=120, bbox_inches="tight")

    fig, ax = plt.subplots(figsize=(10, 4))
    for mode, tr in runs.items():
        ax.semilogy(tr.time - tr.time[0], np.linalg.norm(tr.position - tr.position[0], axis=1) + 1e-3, label=mode)
    ax.set(xlabel="time (s)", ylabel="distance from start (m)", title="Drift by mode")
    ax.legend()
    ax.grid(True, which="both")
    fig.savefig(args.out_dir / "modes_error.png", dpi=120, bbox_inches="tight")
    print(f"figures in {args.out_dir}/: modes_trajectory.png, modes_state.png, modes_error.png")


if __name__ == "__main__":
    main()
