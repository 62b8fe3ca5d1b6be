"""
Inspecting a hand-written MJCF file
===================================

``isdref inspect`` reconstructs the network an MJCF model implements from its elements
alone and compares it, element by element and by its frequency response at every damper
setting, with the network it declares. Here the committed S3 model is edited by hand:
its damper limited to 2000 N s/m (PDD needs 9817) and one spring changed.
"""
from pathlib import Path
from tempfile import TemporaryDirectory

import matplotlib.pyplot as plt

from isdref import inspect_mjcf, mjcf

text = mjcf.generate("S3")
edited = (text.replace('ctrlrange="0 1000000"', 'ctrlrange="0 2000"')
          .replace('name="k3" stiffness="2122.0"', 'name="k3" stiffness="2500.0"'))
with TemporaryDirectory() as tmp:
    for label, xml in (("as generated", text), ("edited by hand", edited)):
        path = Path(tmp) / "s3.xml"
        path.write_text(xml)
        res = inspect_mjcf.inspect(path)
        print(f"{label}: implements {res['structure']}: {res['implements']}")
        for cause in res["causes"]:
            print("   -", cause)

rows = res["comparison"]
fig, ax = plt.subplots(figsize=(6, 3))
ax.bar([r["parameter"] for r in rows],
       [r["reconstructed"] / r["in_file"] if r["in_file"] else 1.0 for r in rows])
ax.axhline(1.0, color="k", lw=0.8)
ax.set_ylabel("reconstructed / declared")
fig.tight_layout()
plt.show()
