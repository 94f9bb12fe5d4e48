"""spread.csv of the 5-seed run with the no-collapse rows.

The run (`train.toml` here) started before heldout.json carried the `stability` summary (and
seeds5-today's before it carried the queue episode), so their own spread.csv lacks those rows;
this recomputes them with the function the trainer now uses (deconflict.rl.stability.stability
on each seed's log.csv) and writes the table `train --seeds` writes today:

    python spread.py RUN_FOLDER > spread.csv
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

from deconflict.rl.seeds import spread_table
from deconflict.rl.stability import stability

run = Path(sys.argv[1])
reports = {}
for folder in sorted(run.glob("seed-*"), key=lambda p: int(p.name.split("-")[1])):
    report = json.loads((folder / "heldout.json").read_text(encoding="utf-8"))
    report["stability"] = stability(pd.read_csv(folder / "log.csv"))
    reports[int(folder.name.split("-")[1])] = report
spread_table(reports).to_csv(sys.stdout, index=False, float_format="%.6g")
