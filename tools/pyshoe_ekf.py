#!/usr/bin/env python3
"""pyshoe's zero-velocity-aided EKF (Wagstaff, Peretroukhin, Kelly 2020), re-implemented
in numpy as a reference for `ins-cli eval --still-from COLUMN` (docs/navigation.md,
"Where the gap to pyshoe lies").

9 error states (position, velocity, attitude; no biases), z-down navigation frame,
g = 9.8029 m/s^2, fixed dt = 1/200 s, process noise 0.5 m/s^2 and 0.5 deg/s per sample
(G holds dt), ZUPT sigma 0.01 m/s, roll and pitch from the mean of the first 20 samples,
heading 0, no gyro bias removed. The detector is a truth column (e.g. `Still shoe`, pyshoe's
own labels tuned per trial) or `shoe:GAMMA` (a SHOE statistic on non-overlapping windows
of 5 as pyshoe's code was remembered, not checked against it; no figure in the docs uses it). Scored as `ins-cli eval` scores (pyshoe's ARMSE-2D, heading aligned at the
first sample 0.8 m from the start, truth X, Y read as North, East).

Usage: pyshoe_ekf.py DIR COLUMN|shoe:GAMMA [TRIAL ...]
  e.g. pyshoe_ekf.py ../shared/data/pyshoe_vicon "Still shoe"   (mean 0.059 m, as published)
"""
import sys, json, glob, os
import numpy as np

def load(stem):
    imu = np.genfromtxt(stem + "_imu.csv", delimiter=",", skip_header=1)
    with open(stem + "_truth.csv") as f:
        hdr = [h.strip() for h in f.readline().strip().split(",")]
    tr = np.genfromtxt(stem + "_truth.csv", delimiter=",", skip_header=1)
    t = {h: tr[:, i] for i, h in enumerate(hdr)}
    return imu, t

def skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])

def shoe(acc, gyr, W=5, g=9.8029, sig_a=0.01, sig_w=0.1*np.pi/180, sliding=False):
    """pyshoe SHOE: non-overlapping windows of W; variances as given (inv = 1/var)."""
    n = len(acc)
    T = np.zeros(n)
    inv_a = 1.0 / sig_a
    inv_w = 1.0 / sig_w
    for k in range(0, n - W + 1, W):
        a = acc[k:k + W]; w = gyr[k:k + W]
        m = a.mean(0); m = g * m / np.linalg.norm(m)
        T[k:k + W] = (inv_w * (w * w).sum() + inv_a * ((a - m) ** 2).sum()) / W
    if n % W:
        T[n - n % W:] = T[n - n % W - 1]
    return T

def rot_from_euler(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cp*cy, sr*sp*cy - cr*sy, cr*sp*cy + sr*sy],
                     [cp*sy, sr*sp*sy + cr*cy, cr*sp*sy - sr*cy],
                     [-sp, sr*cp, cr*cp]])

def expm_so3(phi):
    a = np.linalg.norm(phi)
    if a < 1e-12:
        return np.eye(3) + skew(phi)
    k = skew(phi / a)
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k

def ekf(acc, gyr, zv, dt=1/200., sa=0.5, sg=0.5*np.pi/180, sv=0.01, g=9.8029, ninit=20):
    """acc m/s^2, gyr rad/s, body frame of the sensor (z down at rest: acc z ~ -g? see below).
    Navigation frame z-down (NED-like): gravity vector (0,0,g), specific force at rest (0,0,-g)."""
    n = len(acc)
    a0 = acc[:ninit].mean(0)
    roll = np.arctan2(-a0[1], -a0[2])
    pitch = np.arctan2(a0[0], np.sqrt(a0[1]**2 + a0[2]**2))
    R = rot_from_euler(roll, pitch, 0.0)
    p = np.zeros(3); v = np.zeros(3)
    P = np.zeros((9, 9))
    Q = np.diag([sa**2]*3 + [sg**2]*3)
    H = np.zeros((3, 9)); H[:, 3:6] = np.eye(3)
    Rm = np.eye(3) * sv**2
    gv = np.array([0, 0, g])
    out = np.zeros((n, 3))
    for k in range(1, n):
        R = R @ expm_so3(gyr[k] * dt)
        f = R @ acc[k]
        an = f + gv
        p = p + v*dt + 0.5*an*dt*dt
        v = v + an*dt
        F = np.eye(9); F[0:3, 3:6] = dt*np.eye(3); F[3:6, 6:9] = -dt*skew(f)
        G = np.zeros((9, 6)); G[3:6, 0:3] = dt*R; G[6:9, 3:6] = -dt*R
        P = F @ P @ F.T + G @ Q @ G.T
        P = (P + P.T)/2
        if zv[k]:
            S = H @ P @ H.T + Rm
            K = P @ H.T @ np.linalg.inv(S)
            dx = K @ (-v)
            p = p + dx[0:3]; v = v + dx[3:6]
            R = (np.eye(3) + skew(dx[6:9])) @ R
            u, _, vt = np.linalg.svd(R); R = u @ vt
            P = (np.eye(9) - K @ H) @ P
            P = (P + P.T)/2
        out[k] = p
    return out

def armse2d(est, gt):
    """pyshoe align_plots + ARMSE; est (x,y) in the estimate's nav frame, gt (X,Y) truth."""
    est = est - est[0]; gt = gt - gt[0]
    d = np.hypot(est[1:, 0], est[1:, 1])
    hit = np.nonzero(d >= 0.8)[0]
    ind = hit[0] if len(hit) else min(300, len(est)-1)
    ang = np.arctan2(gt[ind, 1], gt[ind, 0]) - np.arctan2(est[ind, 1], est[ind, 0])
    c, s = np.cos(ang), np.sin(ang)
    x = c*est[:, 0] - s*est[:, 1] - gt[:, 0]
    y = s*est[:, 0] + c*est[:, 1] - gt[:, 1]
    return float(np.mean(np.sqrt((x*x + y*y)/2)))

if __name__ == "__main__":
    d = sys.argv[1]; col = sys.argv[2]  # column name or 'shoe:GAMMA'
    names = sys.argv[3:] or sorted(os.path.basename(f)[:-8] for f in glob.glob(d + "/*_imu.csv"))
    pub = json.load(open(d + "/pyshoe_published_errors.json"))
    res = {}
    for nm in names:
        imu, t = load(d + "/" + nm)
        gyr = np.radians(imu[:, 1:4]); acc = imu[:, 4:7] * 9.80665
        if col.startswith("shoe:"):
            zv = shoe(acc, gyr) < float(col[5:])
        else:
            zv = t[col] > 0.5
        est = ekf(acc, gyr, zv)
        # nav frame x,y = North, East as the truth X,Y (NEU)
        e = armse2d(est[:, :2], np.stack([t["X (m)"], t["Y (m)"]], 1))
        res[nm] = e
        print(f"{nm} {e:.3f} pub_shoe {pub[nm]['pyshoe_armse2d_tuned']['shoe']:.3f}", flush=True)
    print("mean", np.mean(list(res.values())))
