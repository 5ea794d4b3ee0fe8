"""Lower bound on the long-run mean position error of any controller flying a circle in
steady wind under the tilt limit (docs/experiments.md, "Issue 22, the tilt bias beside the
window"): a point mass holding its altitude, linear drag on the air-relative velocity.

A periodic orbit over one lap as a linear program (scipy's HiGHS): position p, velocity v and
acceleration a at N steps (trapezoidal rule), v' = a - k (v - w) with k = drag / mass,
|a_x| <= g tan(tilt) (pitch clipped; altitude held, so the thrust's horizontal part is
g tan(pitch) along x) and |a_y| <= g tan(tilt) / cos(tilt) (roll at the limit with the pitch at
its own). The objective is the mean over the lap of max_k u_k . (p - r), u_k the 64 unit
vectors of a regular polygon, which is at most |p - r|: so the optimum is at most the least
mean Euclidean error any controller could keep over many laps (the average of many laps of
any flight is a periodic orbit no worse, the problem being convex). Attitude dynamics,
latency and noise only add to it.

    .venv/bin/python bench/feasibility_bound.py --wind 6      # the fast circle, 6 m/s
    .venv/bin/python bench/feasibility_bound.py --wind 3
"""
import argparse
import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

ap = argparse.ArgumentParser()
ap.add_argument("--radius", type=float, default=1.0)
ap.add_argument("--speed", type=float, default=2.0)
ap.add_argument("--wind", type=float, default=6.0)
ap.add_argument("--drag", type=float, default=0.2)
ap.add_argument("--mass", type=float, default=0.5)
ap.add_argument("--tilt-deg", type=float, default=25.0)
ap.add_argument("--g", type=float, default=9.80665)
ap.add_argument("--n", type=int, default=400)
ap.add_argument("--sides", type=int, default=64)
a = ap.parse_args()

period = 2 * np.pi * a.radius / a.speed
N = a.n
dt = period / N
w_rad = a.speed / a.radius
t = np.arange(N) * dt
ref = np.stack([a.radius * np.cos(w_rad * t), a.radius * np.sin(w_rad * t)], 1)
k = a.drag / a.mass
wind = np.array([a.wind, 0.0])
tilt = np.radians(a.tilt_deg)
amax = np.array([a.g * np.tan(tilt), a.g * np.tan(tilt) / np.cos(tilt)])

# variables: p (N,2), v (N,2), acc (N,2), s (N)   -> index helpers
P, V, A, S = 0, 2 * N, 4 * N, 6 * N
nv = 7 * N
def pi(i, d): return P + 2 * (i % N) + d
def vi(i, d): return V + 2 * (i % N) + d
def ai(i, d): return A + 2 * (i % N) + d

rows, cols, vals, beq = [], [], [], []
r = 0
for i in range(N):
    for d in range(2):
        # p[i+1] = p[i] + dt v[i]   (trapezoid on v for accuracy)
        rows += [r, r, r, r]; cols += [pi(i + 1, d), pi(i, d), vi(i, d), vi(i + 1, d)]
        vals += [1.0, -1.0, -dt / 2, -dt / 2]; beq.append(0.0); r += 1
        # v[i+1] = v[i] + dt (a[i] - k (v[i] - w))  (trapezoid)
        rows += [r, r, r, r, r]; cols += [vi(i + 1, d), vi(i, d), ai(i, d), ai(i + 1, d), vi(i + 1, d)]
        vals += [1.0, -1.0 + dt * k / 2, -dt / 2, -dt / 2, dt * k / 2]
        beq.append(dt * k * wind[d]); r += 1
Aeq = sp.csr_matrix((vals, (rows, cols)), shape=(r, nv))

angles = 2 * np.pi * np.arange(a.sides) / a.sides
U = np.stack([np.cos(angles), np.sin(angles)], 1)
rows, cols, vals, bub = [], [], [], []
r = 0
for i in range(N):
    for u in U:
        # u . (p_i - ref_i) - s_i <= 0
        rows += [r, r, r]; cols += [pi(i, 0), pi(i, 1), S + i]; vals += [u[0], u[1], -1.0]
        bub.append(u @ ref[i]); r += 1
Aub = sp.csr_matrix((vals, (rows, cols)), shape=(r, nv))
c = np.zeros(nv); c[S:] = 1.0 / N
bounds = [(None, None)] * (4 * N) + [(-amax[j % 2], amax[j % 2]) for j in range(2 * N)] + [(0, None)] * N
res = linprog(c, A_ub=Aub, b_ub=bub, A_eq=Aeq, b_eq=beq, bounds=bounds, method="highs")
if res.status != 0:
    raise SystemExit(f"the linear program did not solve: {res.message}")
x = res.x
p = x[P:V].reshape(N, 2)
err = np.linalg.norm(p - ref, axis=1)
print(f"circle r={a.radius} v={a.speed} wind={a.wind} drag={a.drag} mass={a.mass} tilt={a.tilt_deg}deg "
      f"amax={amax.round(3)}: LP bound {res.fun:.4f} m; that orbit's Euclidean mean error {err.mean():.4f} m, max {err.max():.4f}")
