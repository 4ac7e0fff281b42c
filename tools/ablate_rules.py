#!/usr/bin/env python3
"""The ablation of the default's rules in docs/notes/2026-12-25-rules.md: the
default with one rule turned off at a time (a TOML overlay), scored on the
40 pyshoe VICON trials (mean ARMSE-2D / 3D, and how many of 5 folds of whole
trials, seeded shuffle seed 18, get worse) and the two x-io loops (2D / 3D).

Most of these settings became fixed values on 2026-12-25 and a configuration
file can no longer set them, so the table is reproduced with the ins-cli of
the commit it was measured on:

    git worktree add /tmp/ins-8ba2aee 8ba2aee
    (cd /tmp/ins-8ba2aee && cargo build -p ins-cli)
    BIN=/tmp/ins-8ba2aee/target/debug/ins-cli python3 tools/ablate_rules.py

(DATA defaults to ../shared/data; OUT, the folder for the overlays and the
JSON results, to a temporary folder.)
"""
import json, os, random, subprocess, sys, tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.environ.get("BIN", os.path.join(ROOT, "target", "debug", "ins-cli"))
D = os.environ.get("DATA", os.path.join(ROOT, "..", "shared", "data"))
OUT = os.environ.get("OUT") or tempfile.mkdtemp(prefix="ablate-")

# name | TOML overlay (\n for a new line)
VARIANTS = r"""
fallback_min_still_0|[detector]\nfallback_min_still_s = 0.0
run_impact_off|[detector]\nrun_impact_g = 0.0
run_stance_off|[detector]\nrun_stance_statistic = 0.0
run_still_gyro_off|[detector]\nrun_still_gyro_dps = 0.0
run_contact_off|[detector]\nrun_contact_s = 0.0
run_replay_acc_off|[detector]\nrun_replay_acc_g = 0.0
run_impact_swing_off|[detector]\nrun_impact_swing_dps = 0.0
auto_replay_off|[detector]\nauto_replay_s = 0.0
auto_replay_lever_0|[detector]\nauto_replay_lever_m = 0.0
auto_replay_run_off|[detector]\nauto_replay_run_s = 0.0
auto_replay_on_run_off|[detector]\nauto_replay_on_run = false
auto_replay_run_window_off|[detector]\nauto_replay_run_window = false
auto_replay_min_still_0|[detector]\nauto_replay_min_still_s = 0.0
zupt_statistic_ref_off|[eskf]\nzupt_statistic_ref = 0.0
gyro_lowpass_all|[eskf]\ngyro_lowpass = "all"
slow_gait_off|[eskf]\nslow_gait_speed_mps = 0.0
slow_gait_min_still_0|[eskf]\nslow_gait_min_still_s = 0.0
slow_gait_ss_only_off|[eskf]\nslow_gait_sillystatus_only = false
still_tilt_off|[eskf]\nstill_tilt_max_deg = 0.0
zaru_yaw_quiet_0|[eskf.filter]\nzaru_yaw_quiet_s = 0.0
heading_bias_off|[eskf.filter]\nheading_bias_sigma = 0.0
soft_off|[calibration]\nsoft = false
startup_bias_any|[calibration]\nstartup_gyro_bias = "any-window"
mag_kf_off|[filters.mag_kf]\nenabled = false
lookahead_0|[detector]\nlookahead = 0
pyshoe_noise|[eskf.filter]\nacc_noise = 0.035\ngyr_noise = 6e-4
pyshoe_noise_ref3e4|[eskf]\nzupt_statistic_ref = 3e4\n[eskf.filter]\nacc_noise = 0.035\ngyr_noise = 6e-4
pyshoe_noise_ref0|[eskf]\nzupt_statistic_ref = 0.0\n[eskf.filter]\nacc_noise = 0.035\ngyr_noise = 6e-4
zaru_yaw_quiet_dps_off|[eskf.filter]\nzaru_yaw_quiet_dps = 1000.0
init_default_half|[eskf.filter]\ninit_tilt_sigma = 0.01
"""


def run(overlay, name):
    cfg = os.path.join(OUT, f"{name}.toml")
    with open(cfg, "w") as f:
        f.write(overlay)
    pj, xj = os.path.join(OUT, f"{name}.py.json"), os.path.join(OUT, f"{name}.x.json")
    subprocess.run([BIN, "eval", f"{D}/pyshoe_vicon", "--config", cfg, "--json", pj], check=True, capture_output=True)
    subprocess.run([BIN, "eval", f"{D}/xio_short_walk.csv", f"{D}/xio_long_walk.csv", "--config", cfg, "--json", xj],
                   check=True, capture_output=True)
    with open(pj) as f:
        p = json.load(f)
    with open(xj) as f:
        x = json.load(f)
    per = {r["name"]: (r["armse"]["armse_2d_m"], r["armse"]["armse_3d_m"]) for r in p["results"]}
    loops = {r["name"]: (r["loop_"]["loop_error_2d_m"], r["loop_"]["loop_error_3d_m"]) for r in x["results"]}
    return per, loops


def main():
    variants = [l.split("|", 1) for l in VARIANTS.strip().splitlines() if l.strip() and not l.startswith("#")]
    base, bl = run("", "base")
    names = sorted(base)
    order = names[:]
    random.Random(18).shuffle(order)
    folds = [order[i::5] for i in range(5)]

    def m(per, k=0, sub=None):
        s = sub or names
        return sum(per[n][k] for n in s) / len(s)

    def loops(lp):
        return (f"{lp['xio_short_walk'][0]:.3f}/{lp['xio_short_walk'][1]:.3f}  "
                f"{lp['xio_long_walk'][0]:.3f}/{lp['xio_long_walk'][1]:.3f}")

    print(f"{'variant':40s} py2D    py3D   d2D     folds   xs2D/3D       xl2D/3D")
    print(f"{'base':40s} {m(base):.4f} {m(base, 1):.4f}                 {loops(bl)}", flush=True)
    for name, ov in variants:
        try:
            per, lp = run(ov.replace("\\n", "\n"), name.strip())
        except subprocess.CalledProcessError as e:
            print(name, "FAILED", e.stderr.decode()[-300:], file=sys.stderr)
            continue
        worse = sum(1 for f in folds if m(per, 0, f) > m(base, 0, f) + 1e-9)
        better = sum(1 for n in names if per[n][0] < base[n][0] - 1e-4)
        worse_t = sum(1 for n in names if per[n][0] > base[n][0] + 1e-4)
        print(f"{name.strip():40s} {m(per):.4f} {m(per, 1):.4f} {m(per) - m(base):+.4f}  {worse}/5 worse "
              f"(trials {worse_t} worse, {better} better)  {loops(lp)}", flush=True)


if __name__ == "__main__":
    main()
