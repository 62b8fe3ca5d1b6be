"""
Optimizing a network
====================

Exact H2 design of a user's strut: minimize the stationary RMS body acceleration over the
springs, the damper and the inerter, under the paper's constraints (working space and
tire load, eq. 23), with adjoint gradients of the Lyapunov solution. The body
acceleration's frequency response before and after. On the paper's car and road the
optimum takes the inerter branch's spring to its floor: the branch adds nothing here,
which is what the topology search finds for S1-S4 as well.
"""
import matplotlib.pyplot as plt
import numpy as np

import isdref
from isdref import linear

strut = "k1 | c | (k2 + b)"
start = {"k1": 22000.0, "c": 1000.0, "k2": 8000.0, "b": 200.0}
res = isdref.optimize_h2(strut, ["k1", "c", "k2", "b"], values=start, constraints="paper")
print(", ".join(f"{k} = {res.params[k]:.5g}" for k in res.free))
print(f"J1 {res.J1:.4f} m/s^2, feasible: {res.feasible}, active: {res.active_constraints}")

f = np.geomspace(0.3, 30, 300)
fig, ax = plt.subplots(figsize=(6, 3.2))
for label, vals in (("start", start), ("optimum", {k: res.params[k] for k in res.free})):
    car = isdref.quarter_car(strut, vals)
    ax.loglog(f, linear.body_acceleration_gain(car, car.c, f), label=label)
ax.set_xlabel("frequency (Hz)")
ax.set_ylabel("|z_s'' / z_r| (1/s$^2$)")
ax.legend()
fig.tight_layout()
plt.show()
