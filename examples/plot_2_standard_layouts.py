"""
The Smith & Wang standard layouts
=================================

The inerter literature's layouts (Smith & Wang 2004, Lazar et al. 2014 for the TID) are
registry entries with their quarter car (ms 250 kg, mu 35 kg, kt 150 kN/m) and literature
defaults. Their exact J1 on road-velocity white noise, before and after re-tuning the
damper and the inerter (exact H2 design).
"""
import matplotlib.pyplot as plt

import isdref

road = isdref.Road(kind="white-velocity", speed=25.0, gq=5e-5)
names = isdref.registry.names("literature")
before, after = [], []
for name in names:
    lay = isdref.layout(name)
    before.append(isdref.linear_rms(name, road=road).J1)
    free = [e for e in lay.elements if e[0] in "cb"]
    after.append(isdref.optimize_h2(name, free, road=road).J1)
    print(f"{name:18s} {lay.expression:32s} J1 {before[-1]:.4f} -> {after[-1]:.4f} m/s^2")

fig, ax = plt.subplots(figsize=(7, 3.2))
x = range(len(names))
ax.bar([i - 0.2 for i in x], before, 0.4, label="literature values")
ax.bar([i + 0.2 for i in x], after, 0.4, label="dampers and inerters re-tuned (exact)")
ax.set_xticks(list(x), names, rotation=20)
ax.set_ylabel("J1 (m/s$^2$)")
ax.legend()
fig.tight_layout()
plt.show()
