"""
Reading a report's results with pandas
======================================

``results.json`` holds every number the report shows. A smoke-profile report (a check of
the machinery whose statistics mean nothing; ``--profile quick`` or ``full`` for real
ones) is written to a temporary folder, then Table 2 and the claims are read as
DataFrames. Point ``ISDREF_REPORT`` at a report folder to read your own.
"""
import json
import os
from pathlib import Path
from tempfile import TemporaryDirectory

import matplotlib.pyplot as plt
import pandas as pd

import isdref

with TemporaryDirectory() as tmp:
    folder = Path(os.environ.get("ISDREF_REPORT") or isdref.write_report(Path(tmp) / "r",
                                                                           "smoke"))
    results = json.loads((folder / "results.json").read_text())

t2 = pd.DataFrame({name: results["table2"][name]["computed"]
                   for name in ("S0", "S1", "S2", "S3", "S4")}).T
t2["J1 paper"] = [results["table2"][n]["paper"]["J1"] for n in t2.index]
claims = pd.DataFrame(results["claims"]).set_index("claim")[["verdict", "text"]]
print(t2.round(4))
print(claims)

ax = t2[["J1", "J1 paper"]].plot.bar(figsize=(6, 3.2), rot=0)
ax.set_ylabel("J1 (m/s$^2$)")
ax.set_title(f"Table 2, {results['table2']['analysis']['config']['seeds']} seed(s)")
plt.tight_layout()
plt.show()
