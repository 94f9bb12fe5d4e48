"""The greedy advisory of every kept model at the lone departures' first-decision inputs
(``../../PREREGISTERED-departure.md``).

    python greedy.py INPUTS.csv OUT.csv RUN_DIR [RUN_DIR ...]

INPUTS.csv is ``inputs.py``'s. Each RUN_DIR holds ``evaluated/update-*.pt``; RUN_DIR's name
(``ema30k-s1``) names the run. One row per (run, kept model, input): the model's row of
``log.csv`` (the file's number), the input's route and cruise speed, the three advisories'
probabilities with no intruder, and the greedy advisory.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from deconflict.rl.model import load_model
from deconflict.rl.observations import INTRUDER_FEATURES, OWN_FEATURES


def main() -> None:
    inputs = pd.read_csv(sys.argv[1]).dropna(subset=[f"own_{n}" for n in OWN_FEATURES])
    out = Path(sys.argv[2])
    own = torch.tensor(inputs[[f"own_{n}" for n in OWN_FEATURES]].to_numpy(np.float32))
    intruders = torch.zeros((len(own), 1, len(INTRUDER_FEATURES)))
    mask = torch.zeros((len(own), 1), dtype=torch.bool)
    rows = []
    for run in (Path(r) for r in sys.argv[3:]):
        for path in sorted((run / "evaluated").glob("update-*.pt")):
            net, _, _ = load_model(path)
            net.eval()
            with torch.no_grad():
                p = torch.softmax(net.logits(own, intruders, mask), -1).numpy()
            row = int(path.stem.split("-")[1])
            for k, (route, kt) in enumerate(zip(inputs["route"], inputs["cruise_kt"], strict=True)):
                rows.append({
                    "run": run.name, "update": row, "route": route, "cruise_kt": int(kt),
                    "p_slow": p[k, 0], "p_hold": p[k, 1], "p_up": p[k, 2],
                    "greedy": int(p[k].argmax()),
                })
    pd.DataFrame(rows).to_csv(out, index=False, float_format="%.6g")


if __name__ == "__main__":
    torch.set_num_threads(1)
    main()
