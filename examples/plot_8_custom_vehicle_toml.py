"""
A vehicle of your own in TOML
=============================

A half car described in a TOML file of the registry's form (``isdref/data/multibody.toml``):
body, axles, a strut per axle with its values and provenance. Loaded, its exact RMS per
output (with the wheelbase delay) and a simulation with PDD at both corners.
"""
from pathlib import Path
from tempfile import TemporaryDirectory

import matplotlib.pyplot as plt

from isdref import vehicle, vehiclelinear, vehiclesim
from isdref.road import Road

TOML = """
[my_van]
kind = "half"
description = "a light van, one side"
ms = 900.0
Iy = 1400.0
a = 1.4
b = 1.6
seat = [0.9, 0.0]

[my_van.axles.front]
mu = 50.0
kt = 230000.0
strut = "k1 | c | (k2 + b)"
values = {k1 = 30000.0, c = 1800.0, k2 = 9000.0, b = 150.0, cmin = 600.0, cmax = 9000.0}

[my_van.axles.rear]
mu = 55.0
kt = 230000.0
strut = "k1 | c"
values = {k1 = 36000.0, c = 2000.0, cmin = 700.0, cmax = 9000.0}
"""
with TemporaryDirectory() as tmp:
    path = Path(tmp) / "my_van.toml"
    path.write_text(TOML)
    van = vehicle.load(str(path))
model = vehicle.build(van)
road = Road(grade="C", speed=20.0)
exact = vehiclelinear.rms(model, model.fixed_dampers(), road)
sim = vehiclesim.evaluate(model, "pdd", road, seeds=[0, 1], duration=20.0, warmup=2.0)
print({k: round(v, 4) for k, v in exact.items() if k.startswith("body_acc")})
print({c: round(v["J1"]["mean"], 4) for c, v in sim["corners"].items()})

fig, ax = plt.subplots(figsize=(6, 3))
corners = list(sim["corners"])
ax.bar([f"{c} fixed (exact)" for c in corners], [exact[f"body_acc_{c}"] for c in corners])
ax.bar([f"{c} PDD" for c in corners], [sim["corners"][c]["J1"]["mean"] for c in corners])
ax.set_ylabel("J1 (m/s$^2$)")
fig.tight_layout()
plt.show()
