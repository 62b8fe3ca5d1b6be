"""
A full car over a bump, with a rendered frame
=============================================

The paper's quarter car at every corner of a full car (``wang2024_full``), S4 and PDD at
every corner, over a 5 cm half-cosine bump at 20 m/s: the compiled path's time series, and
a frame of the same car drawn by MuJoCo's offscreen renderer.
"""
import os
from pathlib import Path
from tempfile import TemporaryDirectory

from isdref import inspect_mjcf

inspect_mjcf.prepare_gl()           # MuJoCo's offscreen renderer (OSMesa), before mujoco loads

import matplotlib.pyplot as plt     # noqa: E402
import numpy as np                  # noqa: E402

from isdref import vehicle, vehiclemjcf, vehiclesim  # noqa: E402
from isdref.road import Road        # noqa: E402

model = vehicle.build(vehiclemjcf.example("wang2024_full", "S4"))
dt, n = 1e-3, 2500
su = vehiclesim.setup(model, "pdd", 20.0, dt)
paths = vehiclesim.road_paths(model, Road(speed=20.0), n, dt, 0, kind="bump", height=0.05)
y = vehiclesim.simulate(su, paths).outputs()
names = model.output_names()
t = np.arange(y.shape[1]) * dt
print("peak |body acc| per corner:",
      {c: round(float(np.abs(y[names.index(f'body_acc_{c}')]).max()), 3)
       for c in ("FL", "FR", "RL", "RR")}, "m/s^2")

with TemporaryDirectory() as tmp:
    xml = Path(tmp) / "full_s4.xml"
    xml.write_text(vehiclemjcf.generate(vehiclemjcf.example("wang2024_full", "S4"), dt=dt))
    png = Path(tmp) / "frame.png"
    inspect_mjcf.render(xml, png)
    frame = plt.imread(png)

fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.2), gridspec_kw={"width_ratios": [3, 2]})
for c in ("FL", "RL"):
    a.plot(t, y[names.index(f"body_acc_{c}")], label=f"body above {c}")
a.set_xlabel("t (s)")
a.set_ylabel("m/s$^2$")
a.legend()
b.imshow(frame)
b.set_axis_off()
b.set_title(f"MuJoCo ({os.environ.get('MUJOCO_GL', 'default')} renderer)")
fig.tight_layout()
plt.show()
